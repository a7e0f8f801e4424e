"""An API over a fresh SQLite store, the inline executor (no-op jobs) and a stub catalog."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from service_support import StubCatalog, bearer_fixture, inline_api_client, inline_api_settings

from shared.config import Limits, Settings
from shared.store import Store


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return inline_api_settings(
        tmp_path, limits=Limits(max_grid=64, max_steps=1000, max_running_tasks=3)
    )


@pytest.fixture
def store(settings: Settings) -> Store:
    return Store.from_settings(settings)


@pytest.fixture
def client(settings: Settings, store: Store) -> Iterator[TestClient]:
    with inline_api_client(settings, store, StubCatalog()) as c:
        yield c


ana = bearer_fixture("ana")
bob = bearer_fixture("bob")
