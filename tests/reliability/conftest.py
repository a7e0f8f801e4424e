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
from service_support import bearer

from api.app import create_app
from shared.config import Settings
from shared.store import Store


@pytest.fixture
def api_settings(tmp_path: Path) -> Settings:
    return Settings(
        data_dir=tmp_path,
        database_url=f"sqlite:///{tmp_path / 'api.db'}",
        executor="inline",
        job_kind="noop",
        poll_s=0.01,
        limits=LIMITS,
        max_body_bytes=20_000,
    )


@pytest.fixture
def api_store(api_settings: Settings) -> Store:
    return Store.from_settings(api_settings)


@pytest.fixture
def client(api_settings: Settings, api_store: Store) -> Iterator[TestClient]:
    """The API in-process over SQLite, the inline executor and the stub catalog (seeds a, b, c)."""
    app = create_app(api_settings, store=api_store, executor="inline", catalog=ThreeSeeds())
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@pytest.fixture
def ana(api_store: Store) -> dict[str, str]:
    return bearer(api_store, "ana")


@pytest.fixture
def bob(api_store: Store) -> dict[str, str]:
    return bearer(api_store, "bob")
