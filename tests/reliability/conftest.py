"""The fault, load and hostile-input suite (``make reliability``); see docs/reliability.md.

Tests marked ``reliability`` run only under ``make reliability``; the ones marked
``reliability_smoke`` (one worker kill, one restart, the pickle refusal, auth) also run in
the default suite.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from reliability_api import LIMITS, ThreeSeeds
from service_support import bearer_fixture, inline_api_client, inline_api_settings

from shared.config import Settings
from shared.store import Store


@pytest.fixture
def api_settings(tmp_path: Path) -> Settings:
    return inline_api_settings(tmp_path, limits=LIMITS, max_body_bytes=20_000)


@pytest.fixture
def api_store(api_settings: Settings) -> Store:
    return Store.from_settings(api_settings)


@pytest.fixture
def client(api_settings: Settings, api_store: Store) -> Iterator[TestClient]:
    """The API in-process over SQLite, the inline executor and the stub catalog (seeds a, b, c)."""
    with inline_api_client(
        api_settings, api_store, ThreeSeeds(), raise_server_exceptions=False
    ) as c:
        yield c


ana = bearer_fixture("ana", store_fixture="api_store")
bob = bearer_fixture("bob", store_fixture="api_store")
