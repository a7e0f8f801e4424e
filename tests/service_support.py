"""Helpers shared by the store, service, API and dashboard tests (real Postgres, Redis)."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import pytest

from shared.config import Settings
from shared.optim.base import Evaluation, Optimizer, Sample
from shared.schemas import InitialCondition, ShapeWeights, TaskSpec

if TYPE_CHECKING:
    from fastapi.testclient import TestClient

    from shared.store import Store

POSTGRES_ADMIN_URL = "postgresql://postgres@127.0.0.1:5432/test"
"""The running Postgres of these machines (trust auth); test databases are made beside it."""

REDIS_TEST_URL = "redis://127.0.0.1:6379/13"
"""A Redis database number kept for samara's tests; queue names get a per-test prefix too."""


def bearer(store: Any, owner: str) -> dict[str, str]:
    """Authorization headers with a fresh API token of ``owner`` from this store."""
    from shared.store import tokens

    with store.session() as s:
        return {"Authorization": f"Bearer {tokens.create_token(s, owner)}"}


def bearer_fixture(owner: str, store_fixture: str = "store") -> Any:
    """A fixture named ``owner``: its :func:`bearer` headers from the store ``store_fixture``."""

    # The store fixture is looked up by name because the API and reliability conftests call
    # their stores differently.
    @pytest.fixture(name=owner)
    def headers(request: pytest.FixtureRequest) -> dict[str, str]:
        return bearer(request.getfixturevalue(store_fixture), owner)

    return headers


def inline_api_settings(tmp_path: Path, **overrides: Any) -> Settings:
    """An in-process API's settings: SQLite in ``tmp_path``, inline executor, no-op jobs."""
    return Settings(
        data_dir=tmp_path,
        database_url=f"sqlite:///{tmp_path / 'api.db'}",
        executor="inline",
        job_kind="noop",
        poll_s=0.01,
        **overrides,
    )


@contextmanager
def inline_api_client(
    settings: Settings, store: Store, catalog: Any, **options: Any
) -> Iterator[TestClient]:
    """The API in-process over ``store`` and ``catalog`` with the inline executor."""
    # Imported here so that the store and worker tests do not load the web stack.
    from fastapi.testclient import TestClient

    from api.app import create_app

    app = create_app(settings, store=store, executor="inline", catalog=catalog)
    with TestClient(app, **options) as client:
        yield client


@contextmanager
def postgres_database() -> Iterator[str]:
    """A fresh Postgres database for one test (dropped after); skips without Postgres."""
    psycopg = pytest.importorskip("psycopg")
    name = f"samara_test_{uuid.uuid4().hex[:12]}"
    try:
        admin = psycopg.connect(POSTGRES_ADMIN_URL, autocommit=True, connect_timeout=3)
    except psycopg.OperationalError as exc:
        pytest.skip(f"Postgres not reachable at {POSTGRES_ADMIN_URL}: {exc}")
    with admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    finally:
        with psycopg.connect(POSTGRES_ADMIN_URL, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def redis_or_skip(url: str = REDIS_TEST_URL) -> Any:
    """A Redis client of the test database; skips when Redis is not running."""
    redis = pytest.importorskip("redis")
    client = redis.Redis.from_url(url)
    try:
        client.ping()
    except redis.exceptions.ConnectionError as exc:
        pytest.skip(f"Redis not reachable at {url}: {exc}")
    return client


class StubOptimizer(Optimizer):
    """A tiny deterministic ask/tell optimiser for service tests (no surrogate).

    Each iteration asks a centre and ``probes`` probes around it; tell moves the centre to
    the best probe. Its state is plain JSON, like the real ones'.
    """

    def __init__(self, spec: TaskSpec, state: dict[str, Any] | None = None) -> None:
        super().__init__(spec)
        n = len(spec.bases)
        self._iteration = 0
        self._centre = [1.0 / n] * n
        self._best: tuple[list[float], float | None] = (list(self._centre), None)
        self.told: list[list[Evaluation]] = []
        if state is not None:
            self._iteration = state["iteration"]
            self._centre = state["centre"]
            self._best = (state["best"][0], state["best"][1])

    def _weights(self, values: list[float]) -> ShapeWeights:
        return ShapeWeights(
            weights=dict(zip(self.spec.bases, values, strict=True)), mode=self.spec.mode
        )

    def ask(self) -> list[Sample]:
        it = self._iteration
        out = [Sample(f"it{it}-c", it, "center", self._weights(self._centre), InitialCondition())]
        n = len(self._centre)
        for j in range(self.spec.optimizer.probes):
            shifted = [
                c + (0.05 * (j + 1) if k == (j + it) % n else 0.0)
                for k, c in enumerate(self._centre)
            ]
            total = sum(shifted)
            probe = [v / total for v in shifted]
            out.append(
                Sample(f"it{it}-p{j}", it, "probe", self._weights(probe), InitialCondition())
            )
        return out

    def tell(self, evaluations: list[Evaluation]) -> None:
        self.told.append(evaluations)
        scored = [e for e in evaluations if e.loss is not None]
        if scored:
            best = min(scored, key=lambda e: e.loss or 0.0)
            values = [best.sample.weights.weights[k] for k in self.spec.bases]
            self._centre = values
            if self._best[1] is None or (best.loss or 0.0) < self._best[1]:
                self._best = (values, best.loss)
        self._iteration += 1

    @property
    def iteration(self) -> int:
        return self._iteration

    @property
    def finished(self) -> bool:
        return self._iteration >= self.spec.optimizer.iterations

    def best(self) -> tuple[ShapeWeights, float | None]:
        return self._weights(self._best[0]), self._best[1]

    def state_dict(self) -> dict[str, Any]:
        return {"iteration": self._iteration, "centre": self._centre, "best": list(self._best)}

    @classmethod
    def from_state(cls, spec: TaskSpec, state: dict[str, Any]) -> StubOptimizer:
        return cls(spec, state)


class StubOptimizers:
    """OptimizerFactory of StubOptimizer."""

    def make(self, spec: TaskSpec) -> Optimizer:
        return StubOptimizer(spec)

    def restore(self, spec: TaskSpec, state: dict[str, Any]) -> Optimizer:
        return StubOptimizer.from_state(spec, state)


def tiny_spec(**overrides: Any) -> TaskSpec:
    """A small task over two built-in-like keys with an explicit small simulation."""
    data: dict[str, Any] = {
        "name": "tiny",
        "kind": "spin",
        "bases": ["a", "b"],
        "mode": "barycentric",
        "simulation": {"grid": 16, "steps": 50},
        "optimizer": {"kind": "random", "iterations": 3, "probes": 2},
    }
    data.update(overrides)
    return TaskSpec.model_validate(data)


class StubCatalog:
    """A catalog of one library, ``builtin``, with seeds ``a`` and ``b`` (no shapes stack)."""

    keys: ClassVar[list[str]] = ["a", "b"]

    def seed_keys(self, ref: str) -> list[str]:
        from shared.errors import LibraryError

        if ref != "builtin":
            raise LibraryError(f"library {ref!r} not found")
        return list(self.keys)

    def describe(self) -> list[dict[str, Any]]:
        return [{"name": "builtin", "seeds": len(self.keys), "keys": list(self.keys)}]

    def library(self, ref: str) -> Any:
        from shared.errors import ConfigurationError

        raise ConfigurationError("the stub catalog has no shapes")

    def content_ref(self, ref: str) -> str:
        return ref

    def register(self, archive: bytes, **_: Any) -> dict[str, Any]:
        from shared.errors import ConfigurationError

        raise ConfigurationError("the stub catalog registers no libraries")


def task_body(**overrides: Any) -> dict[str, Any]:
    """A small TaskSpec as JSON over the stub catalog's seeds."""
    body: dict[str, Any] = {
        "name": "tiny",
        "kind": "spin",
        "bases": ["a", "b"],
        "simulation": {"grid": 16, "steps": 50},
        "optimizer": {"kind": "random", "iterations": 2, "probes": 2},
    }
    body.update(overrides)
    return body


def one_stored_sample(store: Any, weights: dict[str, float] | None = None) -> Any:
    """A task of the tiny spec in ``store`` and one stored sample of it: its ``SampleSpec``.

    ``weights``: the sample's (its keys are the task's bases); default ``a``, ``b`` at 0.5.
    """
    from services.dispatch import sample_spec
    from shared.store import samples, tasks

    weights = weights or {"a": 0.5, "b": 0.5}
    spec = tiny_spec(bases=list(weights))
    with store.session() as s:
        task_id = tasks.create_task(s, owner="ana", spec=spec).id
    sample = Sample(
        "it0-c",
        0,
        "center",
        ShapeWeights(weights=weights, mode="barycentric"),
        InitialCondition(),
    )
    x = sample_spec(task_id, spec, sample)
    with store.session() as s:
        samples.add_samples(s, [samples.NewSample(spec=x, owner="ana", key=sample.key)])
    return x


def evaluation_body() -> dict[str, Any]:
    """A study's evaluation of a task (``TaskEvaluation`` as JSON): the start, a base and
    the optimised design under 6 launches, the optimised better than the base."""
    design = {"weights": {"a": 1.0}, "spread": 0.01, "done": 6, "flights": 6}
    return {
        "reflights": 6,
        "designs": [
            {"label": "start", "mean": 1.5, **design},
            {"label": "base:a", "mean": 1.5, **design},
            {"label": "optimised", **design, "weights": {"a": 0.7, "b": 0.9}, "mean": 1.1},
        ],
        "best_base": "a",
        "comparison": {
            "reference": "base:a",
            "pairs": 6,
            "mean_difference": -0.4,
            "relative_change": -0.267,
            "ci95": [-0.29, -0.24],
            "p_value": 1e-6,
            "verdict": "better",
        },
    }
