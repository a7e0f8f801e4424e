"""Tokens, authorisation, owner isolation, custom losses, per-owner limits."""

from __future__ import annotations

import hashlib
import re
from typing import Any

import pytest
from fastapi.testclient import TestClient
from reliability_api import LIMITS
from service_support import task_body

import shared.store.tokens as token_module
from shared.store import Store, tokens
from shared.store.models import ApiTokenRow

API = "/api/v1"
PUBLIC = {"/healthz", "/metrics", f"{API}/libraries", f"{API}/healthz"}
"""Routes that answer without a token: nothing private is behind them."""


def _routes(client: TestClient) -> list[tuple[str, str]]:
    """(method, path) of every route in the OpenAPI schema, path parameters filled with a dummy id."""
    out = []
    for template, operations in client.app.openapi()["paths"].items():  # type: ignore[attr-defined]
        path = re.sub(
            r"\{(\w+)\}", lambda m: {"fmt": "ply", "action": "cancel"}.get(m[1], "x1"), template
        )
        out += [(m.upper(), path) for m in sorted(operations)]
    return out


@pytest.mark.reliability_smoke
def test_tokens_are_stored_as_digests_and_compared_in_constant_time(
    api_store: Store, monkeypatch: pytest.MonkeyPatch
) -> None:
    with api_store.session() as s:
        token = tokens.create_token(s, "ana")
    with api_store.reader() as s:
        rows = s.query(ApiTokenRow).all()
    secret_part = token.split("_", 2)[2]  # smr_<id>_<secret>
    assert len(rows) == 1 and rows[0].owner == "ana"
    stored = " ".join(str(v) for v in vars(rows[0]).values())
    assert secret_part not in stored and token not in stored
    assert rows[0].digest in {hashlib.sha256(t.encode()).hexdigest() for t in (token, secret_part)}
    compared: list[int] = []
    real = token_module.hmac.compare_digest

    def spy(a: Any, b: Any) -> bool:
        compared.append(1)
        return real(a, b)

    monkeypatch.setattr(token_module.hmac, "compare_digest", spy)
    with api_store.session() as s:
        assert tokens.verify_token(s, token) == "ana"
    forged = token[:-4] + ("aaaa" if not token.endswith("aaaa") else "bbbb")
    unknown_id = "smr_000000000000_" + secret_part
    for bad in (forged, unknown_id):
        with api_store.session() as s, pytest.raises(Exception, match="token"):
            tokens.verify_token(s, bad)
    assert len(compared) == 3  # the good, the forged and the unknown id all took the same path


@pytest.mark.reliability_smoke
def test_every_private_route_refuses_a_missing_or_bad_token(client: TestClient) -> None:
    routes = [(m, p) for m, p in _routes(client) if p not in PUBLIC]
    writes = [r for r in routes if r[0] != "GET"]
    assert len(writes) >= 4  # tasks create and actions, previews, simulations
    for auth in ({}, {"Authorization": "Bearer smr_nope_nope"}, {"Authorization": "Token x"}):
        for method, path in routes:
            answer = client.request(method, path, headers=auth, json={})
            assert answer.status_code == 401, (method, path, auth, answer.status_code)


def _resources(client: TestClient, headers: dict[str, str]) -> tuple[str, str]:
    made = client.post(f"{API}/tasks", json=task_body(), headers=headers)
    sim = client.post(
        f"{API}/simulations",
        json={
            "weights": {"weights": {"a": 0.5, "b": 0.5}, "mode": "barycentric"},
            "simulation": {"grid": 16, "steps": 20},
            "loss": {"kind": "descent"},
        },
        headers=headers,
    )
    assert made.status_code == 201 and sim.status_code == 201, (made.text, sim.text)
    return made.json()["task_id"], sim.json()["id"]


@pytest.mark.reliability_smoke
def test_owners_are_isolated_both_ways(
    client: TestClient, ana: dict[str, str], bob: dict[str, str]
) -> None:
    mine = {"ana": _resources(client, ana), "bob": _resources(client, bob)}
    for me, other, headers in (("ana", "bob", ana), ("bob", "ana", bob)):
        their_task, their_sim = mine[other]
        for method, template in _routes(client):
            # a library by content is the pool's, not an owner's: its digest names the same
            # bytes for every token (tests/api/test_libraries_by_content.py)
            if "x1" not in template or template.startswith(f"{API}/libraries/"):
                continue
            path = template.replace("x1", their_sim if "/simulations/" in template else their_task)
            answer = client.request(method, path, headers=headers, json={})
            assert answer.status_code == 404, (me, method, path, answer.status_code)
        listed = client.get(f"{API}/tasks", headers=headers).json()
        assert [t["id"] for t in listed["items"]] == [mine[me][0]]
        assert client.get(f"{API}/tasks/{mine[me][0]}", headers=headers).status_code == 200
    # and nothing the other did changed them
    assert client.get(f"{API}/tasks/{mine['ana'][0]}", headers=ana).json()["status"] == "pending"


@pytest.mark.reliability
@pytest.mark.parametrize(
    "term",
    [
        "__import__('os').system('touch /tmp/samara-pwned')",
        "lambda: 1",
        "os.system",
        "spin; import os",
        "{{7*7}}",
        "../../etc/passwd",
    ],
)
def test_custom_loss_terms_are_names_not_code(
    client: TestClient, ana: dict[str, str], term: str
) -> None:
    body = task_body(kind="custom", loss_terms=[{"term": term, "coefficient": 1.0}])
    answer = client.post(f"{API}/tasks", json=body, headers=ana)
    assert answer.status_code == 422, answer.text
    assert client.get(f"{API}/tasks", headers=ana).json()["total"] == 0


@pytest.mark.reliability
def test_per_owner_limit_on_running_tasks_and_on_job_cost(
    client: TestClient, ana: dict[str, str], bob: dict[str, str]
) -> None:
    for _ in range(LIMITS.max_running_tasks):
        assert client.post(f"{API}/tasks", json=task_body(), headers=ana).status_code == 201
    over = client.post(f"{API}/tasks", json=task_body(), headers=ana)
    assert over.status_code == 409 and "limit" in over.text
    assert client.post(f"{API}/tasks", json=task_body(), headers=bob).status_code == 201
    # grid and steps each within their limits, their product (grid³ × steps) past max_cost
    costly = {"grid": 64, "steps": 1000}
    assert LIMITS.max_cost < 64**3 * 1000
    answer = client.post(f"{API}/tasks", json=task_body(simulation=costly), headers=bob)
    assert answer.status_code == 422 and "cost" in answer.text, answer.text
    sim = {
        "weights": {"weights": {"a": 0.5, "b": 0.5}, "mode": "barycentric"},
        "simulation": costly,
        "loss": {"kind": "descent"},
    }
    answer = client.post(f"{API}/simulations", json=sim, headers=bob)
    assert answer.status_code == 422 and "cost" in answer.text, answer.text
