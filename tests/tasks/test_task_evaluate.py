"""evaluate_sample: a real flight end to end, and the outcomes that are not a loss."""

from __future__ import annotations

import json

import numpy as np
import pytest

from services.dispatch import sample_spec
from shared.errors import SimulationDiverged
from shared.optim import Evaluation, make_optimizer, restore_optimizer
from shared.schemas import (
    INFEASIBLE_METRIC,
    SHAPE_INFEASIBLE_METRIC,
    InitialCondition,
    LossSpec,
    SampleSpec,
    ShapeWeights,
    SimulationSpec,
    TaskSpec,
)
from shared.shapes.library import BUILTIN_DIR, load_library
from shared.tasks import simulation_for
from shared.tasks.evaluate import evaluate_sample

TINY = {"grid": 16, "steps": 60, "record_every": 20, "dx": 0.01, "cells_per_unit": 1.0}
"""A flight of seconds: 16³ cells of 1 cm, 60 steps."""

needs_builtin = pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)


def _builtin_keys(n: int) -> list[str]:
    return load_library("builtin").keys[:n]


def _spec(**changes: object) -> SampleSpec:
    key = _builtin_keys(1)[0]
    base = {
        "sample_id": "s1",
        "weights": ShapeWeights(weights={key: 1.0}, mode="barycentric"),
        "alpha": InitialCondition(),
        "simulation": SimulationSpec(**TINY),
        "loss": LossSpec(kind="spin"),
    }
    return SampleSpec(**{**base, **changes})


@needs_builtin
def test_diverged_flight_is_a_result(monkeypatch: pytest.MonkeyPatch) -> None:
    import shared.sim.simulator as simulator

    def blow_up(*args: object, **kwargs: object) -> None:
        raise SimulationDiverged("density", 17, "ρ out of band")

    monkeypatch.setattr(simulator, "simulate", blow_up)
    result = evaluate_sample(_spec())
    assert result.status == "diverged" and result.loss is None
    assert "density" in (result.error or "") and result.metrics["diverged_step"] == 17
    assert result.timings["total"] >= result.timings["shoot"] >= 0


@needs_builtin
def test_unbuildable_sample_fails_without_raising() -> None:
    result = evaluate_sample(_spec(weights=ShapeWeights(weights={"no_such_seed": 1.0})))
    assert result.status == "failed" and "no_such_seed" in (result.error or "")
    result = evaluate_sample(_spec(library="../etc"))
    assert result.status == "failed" and "LibraryError" in (result.error or "")


@needs_builtin
@pytest.mark.slow
def test_tiny_design_run_end_to_end() -> None:
    """Three iterations of ZeroGrads over built-in seeds on real flights: valid state."""
    spec = TaskSpec(
        kind="spin",
        bases=_builtin_keys(3),
        simulation=SimulationSpec(**TINY),
        optimizer={"iterations": 3, "probes": 2, "surrogate_steps": 20},
    )
    opt = make_optimizer(spec)
    libraries: dict[str, object] = {}
    results = []
    while not opt.finished:
        batch = opt.ask()
        told = []
        for sample in batch:
            payload = sample_spec("tiny", spec, sample)  # as the coordinator makes it
            result = evaluate_sample(payload, libraries=libraries)
            results.append(result)
            told.append(Evaluation(sample, result.status, result.loss))  # type: ignore[arg-type]
        opt.tell(told)
    state = json.loads(json.dumps(opt.state_dict()))
    assert restore_optimizer(spec, state).iteration == 3
    assert all(r.status == "done" for r in results)
    first = results[0]
    assert first.trajectory is not None and len(first.trajectory.t) == 4  # t = 0, 20, 40, 60 steps
    assert first.loss is not None and np.isfinite(first.loss)
    assert set(first.timings) >= {"shoot", "simulate", "total"}


@needs_builtin
def test_design_points_rebuild_their_meshes() -> None:
    from shared.schemas import DesignPoint
    from shared.shapes.seed import shoot_seed
    from shared.spaces import sample_ffd, sample_propeller
    from shared.tasks.evaluate import design_shape

    rng = np.random.default_rng(4)
    drawn = sample_propeller(rng)
    params = {k: v for k, v in drawn.params.items() if k != "space"}
    mesh, nut = design_shape(DesignPoint(space="propeller", params=params), lambda: None)
    np.testing.assert_allclose(mesh.vertices, drawn.mesh.vertices)
    np.testing.assert_array_equal(nut, np.zeros(3))
    base = shoot_seed(load_library("builtin"), _spec().weights)
    cage = sample_ffd(base.mesh, base.nut, rng)
    point = DesignPoint(
        space="ffd", params={k: cage.params[k] for k in ("cage_low", "cage_size", "displacements")}
    )
    mesh, nut = design_shape(point, lambda: base)
    np.testing.assert_allclose(mesh.vertices, cage.mesh.vertices, atol=1e-12)
    np.testing.assert_allclose(nut, cage.nut, atol=1e-12)
    result = evaluate_sample(_spec(design=DesignPoint(space="ffd", params={"cage_size": 1.0})))
    assert result.status == "failed" and "bad parameters" in (result.error or "")


@needs_builtin
def test_a_design_too_big_for_the_lattice_fails_as_infeasible() -> None:
    """On 12³ (3.5 cells of room) the built-in wings are refused before they fly: the sample
    is failed with the refusal, flagged infeasible; an unbuildable sample is not."""
    from shared.optim.base import Sample

    too_small = SimulationSpec(grid=12, steps=20, record_every=10)
    result = evaluate_sample(_spec(simulation=too_small))
    assert result.status == "failed" and result.loss is None
    assert "InfeasibleDesign" in (result.error or "") and "does not fit" in (result.error or "")
    assert result.metrics == {INFEASIBLE_METRIC: 1.0, SHAPE_INFEASIBLE_METRIC: 1.0}
    assert "simulate" not in result.timings  # refused for its shape, before it flew
    sample = Sample("it0-c", 0, "center", _spec().weights, InitialCondition())
    told = Evaluation(sample, result.status, result.loss, result.metrics)  # type: ignore[arg-type]
    assert told.infeasible and Evaluation(sample, "diverged").infeasible
    unbuildable = evaluate_sample(_spec(weights=ShapeWeights(weights={"no_such_seed": 1.0})))
    assert not Evaluation(sample, unbuildable.status, None, unbuildable.metrics).infeasible  # type: ignore[arg-type]


def test_the_optimiser_treats_an_infeasible_sample_as_a_diverged_one() -> None:
    """The same batch told with one probe diverged, or with it refused as infeasible, leads
    to the same redraw and the same next iteration."""
    spec = TaskSpec(
        kind="spin",
        bases=["a", "b", "c"],
        optimizer={"iterations": 2, "probes": 3, "surrogate_steps": 5},
    )
    runs = []
    for bad in (
        {"status": "diverged"},
        {"status": "failed", "metrics": {INFEASIBLE_METRIC: 1.0, SHAPE_INFEASIBLE_METRIC: 1.0}},
    ):
        opt = make_optimizer(spec)
        asked = []
        for _ in range(3):  # the batch, the redraw of its probe 1, then iteration 1
            batch = opt.ask()
            asked.append([(s.key, s.weights, s.alpha) for s in batch])
            told = [
                Evaluation(s, **bad) if s.key == "it0-p1" else Evaluation(s, "done", float(i))  # type: ignore[arg-type]
                for i, s in enumerate(batch)
            ]
            opt.tell(told)
        runs.append((asked, opt.best()))
    assert runs[0] == runs[1]
    assert [key for key, _, _ in runs[0][0][1]] == ["it0-p1-r1"]


@needs_builtin
def test_the_boomerang_launches_upright_spinning_about_its_normal() -> None:
    """boomerang-quick's first sample, shortened: α carries the public code's pose, the
    span (the template's y) is vertical at step 0, the spin about +y is about the plane's
    normal (the largest inertia), so the tips stay under the Mach limit and it flies."""
    from pathlib import Path

    from shared.schemas import LossSpec
    from shared.shapes.seed import shoot_seed
    from shared.sim import simulate
    from shared.sim.masses import mass_model
    from shared.tasks.files import load_task_file

    examples = Path(__file__).resolve().parents[2] / "examples"
    spec = load_task_file(examples / "boomerang-quick.yaml")
    sample = make_optimizer(spec).ask()[0]
    assert sample.alpha.euler == (np.pi / 2, 0.0, 0.0)
    simulation = simulation_for(spec).model_copy(update={"steps": 20, "record_every": 10})
    payload = SampleSpec(
        sample_id=sample.key,
        weights=sample.weights,
        alpha=sample.alpha,
        simulation=simulation,
        loss=LossSpec(kind="boomerang"),
    )
    result = evaluate_sample(payload)
    assert result.status == "done", result.error
    assert result.loss is not None and np.isfinite(result.loss)
    seed = shoot_seed(load_library("builtin"), sample.weights)
    traj = simulate(seed.mesh, seed.nut, sample.alpha, simulation)
    np.testing.assert_allclose(traj.rotation[0] @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-12)
    # the world axis of the body's largest inertia is ±y, and ω at launch is close to it
    model = mass_model(seed.mesh, seed.nut, simulation)
    principal = np.linalg.eigh(model.inertia)[1][:, -1]
    assert abs((traj.rotation[0] @ principal)[1]) > 0.99
    omega = traj.angular_velocity[0]
    assert omega[1] > 0.95 * np.linalg.norm(omega)
