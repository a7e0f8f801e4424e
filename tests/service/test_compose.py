"""docker-compose.yml runs the pool as separate machines would: no disk shared by the API and
the workers, and workers that start without a library folder."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from shared.config import Settings

COMPOSE = Path(__file__).resolve().parents[2] / "docker-compose.yml"


def _volumes(service: dict[str, object]) -> set[str]:
    mounts = service.get("volumes") or []
    assert isinstance(mounts, list)
    return {str(m).split(":")[0] for m in mounts}


def test_the_api_and_the_workers_share_no_volume(monkeypatch: pytest.MonkeyPatch) -> None:
    services = yaml.safe_load(COMPOSE.read_text())["services"]
    api = _volumes(services["api"])
    workers = {n: s for n, s in services.items() if "worker" in str(s.get("command", ""))}
    assert workers, "no worker service"
    for name, service in workers.items():
        assert not (_volumes(service) & api), f"{name} shares a volume with the api"
        env = service["environment"]
        monkeypatch.setenv("SAMARA_LIBRARY_DIRS", env["SAMARA_LIBRARY_DIRS"])
        dirs = Settings().library_dirs  # as the worker reads its environment
        assert dirs == [], f"{name} starts with library folders {dirs}"
