"""The design-space study (``samara study spaces``): the paper's Table 1.

For one task, N random samples each of (a) this shape space (uniform weights over the
bases, arbitrary mode), (b) a 6 × 6 × 6 FFD cage around the best base seed and (c) the
CAD propeller family. Every sample runs as a job through the embedded machinery of a design
task: a throw-away SQLite store and the inline executor, i.e. the job function a worker
runs, with each result written once into its row. The bases are evaluated first; the best
of them is the FFD cage's base (the paper deforms "the best sample in the dataset").
"""

from __future__ import annotations

import logging
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shared.config import Settings
from shared.errors import InvalidInput
from shared.schemas import FINAL_SAMPLE_STATUSES, SampleSpec, SimulationSpec

log = logging.getLogger(__name__)

STUDY_SEED = 0
"""Default seed of the samplers and of α."""
QUICK_SIMULATION = {"grid": 24, "steps": 300, "dx": 0.01, "cells_per_unit": 1.5, "record_every": 30}
"""``--quick``: the quick task files' coarse, short flight (the seed keeps its size)."""
SPACES = ("shape_space", "ffd", "propeller")
"""The compared design spaces, in the report's order."""


@dataclass(frozen=True)
class StudyPlan:
    """What to sample and how to fly it."""

    kind: str
    n: int
    seed: int
    library: str
    bases: list[str]
    simulation: SimulationSpec


class JobRunner:
    """Runs sample specs as jobs: embedded store, inline executor, the worker's job function,
    by the coordinator's own path (:func:`services.dispatch.submit_samples`)."""

    def __init__(self, config: Settings, store: Any = None, processes: int = 0) -> None:
        """``store``: run against that store (a study's own, left open) instead of a
        throw-away one; ``processes``: as :class:`services.executors.InlineExecutor`'s (0:
        the jobs run in this process, one at a time)."""
        from services.executors import InlineExecutor
        from shared.store import Store

        self._folder: tempfile.TemporaryDirectory[str] | None = None
        if store is None:
            self._folder = tempfile.TemporaryDirectory(prefix="samara-study-")
            store = Store(f"sqlite:///{Path(self._folder.name) / 'study.db'}")
            store.migrate()
        self.config = config
        self.store = store
        self.executor = InlineExecutor(config, self.store, processes=processes)

    def run(self, specs: list[SampleSpec]) -> dict[str, dict[str, Any]]:
        """Status, loss and error of each spec's row once its job ran, by sample id."""
        from services.dispatch import enqueue_specs, submit_samples
        from shared.queueing import SAMPLE_JOB
        from shared.store import samples
        from shared.store.models import SampleRow

        news = [samples.NewSample(spec=x, owner="study", key=x.sample_id) for x in specs]
        submit_samples(self.store, self.executor, SAMPLE_JOB, news)
        self.executor.drain()
        # Once drain returns no job of this runner runs, so a row still unfinished has no
        # job that will finish it: one a killed run left queued again (its job died with
        # it; this executor is new and holds none), or one whose job was lost with its
        # process (a pool's process that died), under a lease nobody renews. Each goes back
        # to the queue with a new job, or it would be read back as a lost flight; every
        # claim counts an attempt, so a sample that keeps losing its process fails after
        # its retries (the first round may be a killed run's rows, which count none).
        for _ in range(self.config.job_retries + 3):
            with self.store.session() as s:
                unfinished = {
                    r.id: r.enqueues
                    for r in (s.get(SampleRow, x.sample_id) for x in specs)
                    if r is not None and r.status not in FINAL_SAMPLE_STATUSES
                }
                for sample_id in unfinished:
                    samples.requeue(s, sample_id)
            if not unfinished:
                break
            log.info("study: %d flights without a job, given one", len(unfinished))
            enqueue_specs(
                self.store,
                self.executor,
                SAMPLE_JOB,
                [x for x in specs if x.sample_id in unfinished],
                enqueue={k: n + 1 for k, n in unfinished.items()},
            )
            self.executor.drain()
        with self.store.reader() as s:
            rows = {x.sample_id: samples.get_sample(s, x.sample_id) for x in specs}
        return {k: {"status": r.status, "loss": r.loss, "error": r.error} for k, r in rows.items()}

    def close(self) -> None:
        self.executor.close()
        if self._folder is not None:
            self.store.dispose()
            self._folder.cleanup()


class _SpecMaker:
    """SampleSpecs of one study, each with its own α draw (seeded)."""

    def __init__(self, plan: StudyPlan, stream: int) -> None:
        from shared.tasks import get_task

        self.plan = plan
        self.rng = np.random.Generator(np.random.PCG64([plan.seed, stream]))
        self.alpha = get_task(plan.kind).alpha_for(plan.simulation)

    def __call__(
        self, sample_id: str, weights: dict[str, float], mode: str, design: Any = None
    ) -> SampleSpec:
        from shared.schemas import LossSpec, ShapeWeights, WeightMode
        from shared.tasks import sample_alpha

        return SampleSpec(
            sample_id=sample_id,
            role="study",
            library=self.plan.library,
            weights=ShapeWeights(weights=weights, mode=WeightMode(mode)),
            alpha=sample_alpha(self.alpha, self.rng),
            simulation=self.plan.simulation,
            loss=LossSpec(kind=self.plan.kind),
            design=design,
        )


def base_specs(plan: StudyPlan) -> list[SampleSpec]:
    """Each base seed on its own."""
    make = _SpecMaker(plan, 0)
    return [make(f"base-{b}", {b: 1.0}, "barycentric") for b in plan.bases]


def shape_space_specs(plan: StudyPlan) -> list[SampleSpec]:
    """(a) Uniform points of the arbitrary weight space over the bases."""
    from shared.optim.space import WeightSpace
    from shared.schemas import WeightMode

    make = _SpecMaker(plan, 1)
    points = WeightSpace(plan.bases, WeightMode.arbitrary).sample_uniform(make.rng, plan.n)
    return [
        make(f"ours-{i}", dict(zip(plan.bases, map(float, x), strict=True)), "arbitrary")
        for i, x in enumerate(points)
    ]


def ffd_specs(plan: StudyPlan, base: SampleSpec, search_dirs: list[Path]) -> list[SampleSpec]:
    """(b) Random cages around the base's shape (shot here once, to place the cage)."""
    from shared.schemas import DesignPoint
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.spaces import sample_ffd

    make = _SpecMaker(plan, 2)
    shape = shoot_seed(load_library(plan.library, search_dirs), base.weights)
    out = []
    for i in range(plan.n):
        params = sample_ffd(shape.mesh, shape.nut, make.rng).params
        keep = {k: params[k] for k in ("cage_low", "cage_size", "displacements")}
        design = DesignPoint(space="ffd", params=keep)
        out.append(make(f"ffd-{i}", dict(base.weights.weights), base.weights.mode.value, design))
    return out


def propeller_specs(plan: StudyPlan) -> list[SampleSpec]:
    """(c) Random members of the propeller family (the weights are unused)."""
    from shared.schemas import DesignPoint
    from shared.spaces import sample_propeller

    make = _SpecMaker(plan, 3)
    out = []
    for i in range(plan.n):
        params = {k: v for k, v in sample_propeller(make.rng).params.items() if k != "space"}
        design = DesignPoint(space="propeller", params=params)
        out.append(make(f"propeller-{i}", {plan.bases[0]: 1.0}, "barycentric", design))
    return out


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    losses = [r["loss"] for r in rows if r["status"] == "done" and r["loss"] is not None]
    return {
        "n": len(rows),
        "done": len(losses),
        "diverged": sum(r["status"] == "diverged" for r in rows),
        "failed": sum(r["status"] == "failed" for r in rows),
        "mean": float(np.mean(losses)) if losses else None,
        "min": float(np.min(losses)) if losses else None,
    }


def spaces_study(
    plan: StudyPlan, config: Settings, note: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """The study's JSON payload (see the module docstring); ``note`` hears progress."""
    note = note or (lambda message: None)
    if plan.n < 1:
        raise InvalidInput("--n must be positive")
    started = time.perf_counter()
    report: dict[str, Any] = {
        "task": plan.kind,
        "n": plan.n,
        "library": plan.library,
        "machinery": "jobs: inline executor, embedded SQLite store",
        "simulation": plan.simulation.model_dump(mode="json"),
        "spaces": {},
    }
    runner = JobRunner(config)
    try:
        note(f"study spaces: {len(plan.bases)} bases")
        bases = base_specs(plan)
        base_rows = runner.run(bases)
        report["bases"] = {k.removeprefix("base-"): r["loss"] for k, r in base_rows.items()}
        scored = [(r["loss"], k) for k, r in base_rows.items() if r["status"] == "done"]
        if not scored:
            problems = sorted({str(r["error"]) for r in base_rows.values()})
            raise InvalidInput(f"no base seed could be evaluated: {'; '.join(problems)}")
        best = next(x for x in bases if x.sample_id == min(scored)[1])
        report["ffd_base"] = best.sample_id.removeprefix("base-")
        makers = {
            "shape_space": lambda: shape_space_specs(plan),
            "ffd": lambda: ffd_specs(plan, best, config.library_dirs),
            "propeller": lambda: propeller_specs(plan),
        }
        for space in SPACES:
            note(f"study spaces: {space} × {plan.n}")
            report["spaces"][space] = _summary(list(runner.run(makers[space]()).values()))
    finally:
        runner.close()
    report["seconds"] = time.perf_counter() - started
    return report
