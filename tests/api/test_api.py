"""The REST API: auth, owner isolation, tasks, samples, one-off simulations, system routes."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from service_support import StubOptimizers, evaluation_body, task_body

from services.coordinator import Coordinator
from shared.config import Settings
from shared.store import Store

API = "/api/v1"


def _drive(client: TestClient, store: Store, settings: Settings, task_id: str) -> Any:
    services = client.app.state.services  # type: ignore[attr-defined]
    coordinator = Coordinator(store, services.executor, settings, optimizers=StubOptimizers())
    return coordinator.run_task(task_id, timeout_s=30)


def _create(client: TestClient, headers: dict[str, str], **overrides: Any) -> str:
    answer = client.post(f"{API}/tasks", json=task_body(**overrides), headers=headers)
    assert answer.status_code == 201, answer.text
    assert answer.json()["status"] == "pending"
    return str(answer.json()["task_id"])


def test_every_write_and_read_needs_a_valid_token(client: TestClient, ana: dict[str, str]) -> None:
    assert client.post(f"{API}/tasks", json=task_body()).status_code == 401
    assert client.get(f"{API}/tasks").status_code == 401
    bad = {"Authorization": "Bearer smr_000000000000_" + "x" * 43}
    answer = client.post(f"{API}/tasks", json=task_body(), headers=bad)
    assert answer.status_code == 401 and "token" in answer.json()["detail"]
    assert client.get(f"{API}/tasks", headers={"Authorization": "Basic abc"}).status_code == 401
    assert client.get(f"{API}/tasks", headers=ana).json()["total"] == 0
    assert client.get(f"{API}/libraries").status_code == 200  # public


def test_owners_cannot_see_or_touch_each_others_tasks(
    client: TestClient, ana: dict[str, str], bob: dict[str, str]
) -> None:
    task_id = _create(client, ana)
    assert client.get(f"{API}/tasks/{task_id}", headers=ana).status_code == 200
    for method, path in [
        ("GET", f"/tasks/{task_id}"),
        ("GET", f"/tasks/{task_id}/samples"),
        ("GET", f"/tasks/{task_id}/history"),
        ("POST", f"/tasks/{task_id}/cancel"),
        ("POST", f"/tasks/{task_id}/pause"),
    ]:
        answer = client.request(method, f"{API}{path}", headers=bob)
        assert answer.status_code == 404, (method, path, answer.text)
    assert client.get(f"{API}/tasks", headers=bob).json()["total"] == 0
    assert client.get(f"{API}/tasks/{task_id}", headers=ana).json()["status"] == "pending"


def test_task_lifecycle_samples_history_and_best(
    client: TestClient, store: Store, settings: Settings, ana: dict[str, str]
) -> None:
    task_id = _create(client, ana)
    assert _drive(client, store, settings, task_id).status == "done"
    task = client.get(f"{API}/tasks/{task_id}", headers=ana).json()
    assert (task["status"], task["iteration"], task["progress"]) == ("done", 2, 1.0)
    assert task["best_loss"] is not None and task["samples"] == {"done": 6}
    page = client.get(f"{API}/tasks/{task_id}/samples?limit=4&offset=0", headers=ana).json()
    assert page["total"] == 6 and len(page["items"]) == 4
    one = client.get(f"{API}/tasks/{task_id}/samples?iteration=1&status=done", headers=ana).json()
    assert one["total"] == 3 and {s["iteration"] for s in one["items"]} == {1}
    history = client.get(f"{API}/tasks/{task_id}/history", headers=ana).json()["iterations"]
    assert [h["iteration"] for h in history] == [0, 1]
    assert all(h["center_loss"] is not None and len(h["probe_losses"]) == 2 for h in history)
    flight = client.get(f"{API}/tasks/{task_id}/best/trajectory", headers=ana).json()
    assert flight["sample_id"] == task["best_sample_id"] and flight["trajectory"]["position"]
    sid = one["items"][0]["id"]
    assert (
        client.get(f"{API}/tasks/{task_id}/samples/{sid}/trajectory", headers=ana).status_code
        == 200
    )
    assert client.post(f"{API}/tasks/{task_id}/cancel", headers=ana).status_code == 409


def test_pause_resume_cancel(client: TestClient, ana: dict[str, str]) -> None:
    task_id = _create(client, ana)
    assert client.post(f"{API}/tasks/{task_id}/pause", headers=ana).json()["status"] == "paused"
    assert client.post(f"{API}/tasks/{task_id}/pause", headers=ana).status_code == 409
    assert client.post(f"{API}/tasks/{task_id}/resume", headers=ana).json()["status"] == "running"
    assert client.post(f"{API}/tasks/{task_id}/cancel", headers=ana).json()["status"] == "cancelled"
    assert client.post(f"{API}/tasks/{task_id}/explode", headers=ana).status_code == 422


BAD_TASKS = [
    ({"bases": ["a", "zz"]}, "unknown seed keys: zz"),
    ({"kind": "levitate"}, "kind"),
    ({"simulation": {"grid": 100, "steps": 50}}, "grid 100 exceeds the limit 64"),
    ({"simulation": {"grid": 16, "steps": 5000}}, "steps 5000 exceed the limit 1000"),
    ({"initial_weights": {"a": -1.0, "b": 0.5}}, "barycentric weights must be >= 0"),
    ({"library": "../../etc"}, "library"),
    ({"optimizer": {"kind": "random", "iterations": 5000}}, "iterations"),
    ({"bogus": 1}, "bogus"),
]


@pytest.mark.parametrize(("change", "message"), BAD_TASKS)
def test_bad_task_specs_are_refused_with_a_message(
    client: TestClient, ana: dict[str, str], change: dict[str, Any], message: str
) -> None:
    answer = client.post(f"{API}/tasks", json=task_body(**change), headers=ana)
    assert 400 <= answer.status_code < 500, answer.text
    assert message in answer.text
    assert client.get(f"{API}/tasks", headers=ana).json()["total"] == 0


def test_non_finite_huge_and_malformed_bodies_are_4xx(
    client: TestClient, ana: dict[str, str], settings: Settings
) -> None:
    raw = '{"name":"t","kind":"spin","bases":["a","b"],"initial_weights":{"a":NaN,"b":0.5}}'
    answer = client.post(
        f"{API}/tasks", content=raw, headers={**ana, "Content-Type": "application/json"}
    )
    assert answer.status_code == 422 and "finite" in answer.text
    answer = client.post(
        f"{API}/tasks", content="{not json", headers={**ana, "Content-Type": "application/json"}
    )
    assert answer.status_code == 422
    huge = "x" * (settings.max_body_bytes + 1)
    assert client.post(f"{API}/tasks", content=huge, headers=ana).status_code == 413
    assert client.get(f"{API}/tasks/nope", headers=ana).status_code == 404
    assert client.get(f"{API}/tasks?limit=100000", headers=ana).status_code == 422
    assert client.get(f"{API}/tasks", headers=ana).json()["total"] == 0
    queues = client.get(f"{API}/queues", headers=ana).json()
    assert queues["samples"] == {} and queues["queues"]["inline"]["queued"] == 0  # nothing enqueued


def test_per_owner_limit_on_unfinished_tasks(
    client: TestClient, ana: dict[str, str], bob: dict[str, str]
) -> None:
    for _ in range(3):
        _create(client, ana)
    answer = client.post(f"{API}/tasks", json=task_body(), headers=ana)
    assert answer.status_code == 409 and "limit" in answer.json()["detail"]
    _create(client, bob)  # others are not affected


def test_one_off_simulation_job(
    client: TestClient, ana: dict[str, str], bob: dict[str, str]
) -> None:
    body = {
        "weights": {"weights": {"a": 0.5, "b": 0.5}, "mode": "barycentric"},
        "simulation": {"grid": 16, "steps": 20},
        "loss": {"kind": "descent"},
    }
    created = client.post(f"{API}/simulations", json=body, headers=ana)
    assert created.status_code == 201, created.text
    sim_id = created.json()["id"]
    assert created.json()["status"] == "queued"
    client.app.state.services.executor.pump()  # type: ignore[attr-defined]
    done = client.get(f"{API}/simulations/{sim_id}", headers=ana).json()
    assert done["status"] == "done" and done["loss"] is not None
    flight = client.get(f"{API}/simulations/{sim_id}/trajectory", headers=ana).json()
    assert len(flight["trajectory"]["t"]) > 1
    assert client.get(f"{API}/simulations/{sim_id}", headers=bob).status_code == 404
    bad = {**body, "simulation": {"grid": 16, "steps": 999999}}
    assert client.post(f"{API}/simulations", json=bad, headers=ana).status_code == 422
    for name in ("..", "../builtin", ".hidden"):  # the tasks' own library-name rule
        refused = client.post(f"{API}/simulations", json={**body, "library": name}, headers=ana)
        assert refused.status_code == 422 and "library" in refused.json()["detail"]


def test_system_routes(client: TestClient, ana: dict[str, str]) -> None:
    assert client.get("/healthz").json()["status"] == "ok"
    assert client.get(f"{API}/workers", headers=ana).json() == []
    client.post(f"{API}/tasks", json=task_body(), headers=ana)
    metrics = client.get("/metrics").text
    assert 'samara_tasks{status="pending"} 1.0' in metrics
    assert "samara_http_requests_total" in metrics
    assert client.get("/docs").status_code == 200
    schema = client.get("/openapi.json").json()
    assert f"{API}/tasks" in schema["paths"]
    assert client.get(f"{API}/libraries").json()[0]["name"] == "builtin"
    # The stub catalog has no shapes: asking for one is a clear 503, not a crash.
    preview = {"weights": {"weights": {"a": 1.0}, "mode": "barycentric"}}
    answer = client.post(f"{API}/shapes/preview", json=preview, headers=ana)
    assert answer.status_code == 503 and "no shapes" in answer.json()["detail"]


EVALUATION = evaluation_body()


def test_a_final_task_keeps_the_evaluation_a_study_reports(
    client: TestClient, store: Store, settings: Settings, ana: dict[str, str], bob: dict[str, str]
) -> None:
    task_id = _create(client, ana)
    route = f"{API}/tasks/{task_id}/evaluation"
    assert client.put(route, json=EVALUATION, headers=ana).status_code == 409  # still running
    assert _drive(client, store, settings, task_id).status == "done"
    assert client.get(f"{API}/tasks/{task_id}", headers=ana).json()["evaluation"] is None
    assert client.put(route, json=EVALUATION, headers=bob).status_code == 404
    answer = client.put(route, json=EVALUATION, headers=ana)
    assert answer.status_code == 200, answer.text
    shown = client.get(f"{API}/tasks/{task_id}", headers=ana).json()["evaluation"]
    assert shown["comparison"]["verdict"] == "better"
    assert [d["label"] for d in shown["designs"]] == ["start", "base:a", "optimised"]
    bad = {**EVALUATION, "comparison": {**EVALUATION["comparison"], "verdict": "great"}}
    answer = client.put(route, json=bad, headers=ana)
    assert answer.status_code == 422 and "verdict" in answer.text
    nan = {**EVALUATION, "designs": [{**EVALUATION["designs"][0], "mean": "NaN"}]}
    assert client.put(route, json=nan, headers=ana).status_code == 422
    # the refused bodies left the kept evaluation as it was
    shown = client.get(f"{API}/tasks/{task_id}", headers=ana).json()["evaluation"]
    assert shown["comparison"]["verdict"] == "better"
