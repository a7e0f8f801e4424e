"""An API over a fresh SQLite store, the inline executor (no-op jobs) and a stub catalog."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from service_support import StubCatalog, bearer

from api.app import create_app
from shared.config import Limits, Settings
from shared.store import Store


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(
        data_dir=tmp_path,
        database_url=f"sqlite:///{tmp_path / 'api.db'}",
        executor="inline",
        job_kind="noop",
        poll_s=0.01,
        limits=Limits(max_grid=64, max_steps=1000, max_running_tasks=3),
    )


@pytest.fixture
def store(settings: Settings) -> Store:
    return Store.from_settings(settings)


@pytest.fixture
def client(settings: Settings, store: Store) -> Iterator[TestClient]:
    app = create_app(settings, store=store, executor="inline", catalog=StubCatalog())
    with TestClient(app) as c:
        yield c


@pytest.fixture
def ana(store: Store) -> dict[str, str]:
    return bearer(store, "ana")


@pytest.fixture
def bob(store: Store) -> dict[str, str]:
    return bearer(store, "bob")
