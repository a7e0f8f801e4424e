"""A request body is where a spec enters: the names the registries hold (task kinds, mass
models) are checked in the same one validation as the form, so that every refused field of
a body is named in one 422, a registry's refusal like any other."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient
from service_support import task_body

API = "/api/v1"

KINDS = "descent, spin, distance, boomerang, custom"
MASS_MODELS = "shell, paper, natural, prototype"


def test_an_unknown_kind_and_mass_model_are_named_beside_each_other(
    client: TestClient, ana: dict[str, str]
) -> None:
    body = task_body(kind="glide", simulation={"grid": 16, "steps": 50, "mass_model": "lead"})
    answer = client.post(f"{API}/tasks", json=body, headers=ana)
    kind = f"Value error, unknown task kind 'glide'; known kinds: {KINDS}"
    mass = f"Value error, unknown mass model 'lead'; known: {MASS_MODELS}"
    assert answer.status_code == 422
    assert answer.json() == {
        "detail": f"kind: {kind}; simulation.mass_model: {mass}",
        "errors": [
            {"loc": ["body", "kind"], "msg": kind},
            {"loc": ["body", "simulation", "mass_model"], "msg": mass},
        ],
    }
    assert client.get(f"{API}/tasks", headers=ana).json()["total"] == 0


def test_a_one_off_simulation_names_its_form_and_its_names_together(
    client: TestClient, ana: dict[str, str]
) -> None:
    body: dict[str, Any] = {
        "library": "builtin",
        "weights": {"weights": {"a": 1.0}},
        "loss": {"kind": "glide"},
        "simulation": {"mass_model": "lead", "grid": 3},
    }
    answer = client.post(f"{API}/simulations", json=body, headers=ana)
    assert answer.status_code == 422
    assert [e["loc"] for e in answer.json()["errors"]] == [
        ["body", "simulation", "grid"],
        ["body", "simulation", "mass_model"],
        ["body", "loss", "kind"],
    ]
