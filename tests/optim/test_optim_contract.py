"""Every optimiser: JSON round trips ask the same, asks stay inside the mode, tell rules."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from optim_support import BASES, evaluate, quick, task_spec
from pydantic import ValidationError

from shared.errors import Conflict, InvalidInput, UnknownKey
from shared.optim import OPTIMIZERS, Evaluation, Optimizer, make_optimizer, restore_optimizer
from shared.optim.space import WeightSpace

VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("zerograds", {}),
    ("zerograds", {"replay": True, "antithetic": True, "alpha_draws": 2}),
    ("zerograds", {"replay": True, "replay_weighting": "mixture", "deterministic": True}),
    ("random", {}),
    ("cmaes", {}),
    ("tpe", {}),
]


def _key(kind: str, options: dict[str, Any]) -> str:
    return kind + "".join(f"-{k}" for k in options)


def _asks(opt: Optimizer) -> list[tuple[str, tuple[float, ...], tuple[float, ...]]]:
    return [(s.key, tuple(s.weights.weights.values()), s.alpha.euler) for s in opt.ask()]


@pytest.mark.parametrize(("kind", "options"), VARIANTS, ids=[_key(k, o) for k, o in VARIANTS])
@pytest.mark.parametrize("mode", ["arbitrary", "barycentric"])
def test_json_round_trip_asks_the_same(kind: str, mode: str, options: dict[str, Any]) -> None:
    spec = task_spec(kind, mode, iterations=6, **quick(kind, 20), **options)
    opt = make_optimizer(spec)
    for _ in range(2):
        opt.tell(evaluate(spec, opt.ask()))
    # Mid-run, through text, as the store keeps it.
    copy = restore_optimizer(spec, json.loads(json.dumps(opt.state_dict())))
    assert _asks(copy) == _asks(opt)
    space = WeightSpace(spec.bases, spec.mode)
    while not opt.finished:
        batch = opt.ask()
        for sample in batch:
            assert space.contains(np.array(list(sample.weights.weights.values())))
        told = evaluate(spec, batch)
        opt.tell(told)
        copy.tell(told[::-1])  # told order does not matter
        assert _asks(copy) == _asks(opt)
        assert copy.state_dict() == opt.state_dict()
    assert copy.finished and opt.ask() == []
    weights, loss = opt.best()
    assert space.contains(np.array(list(weights.weights.values())))
    assert loss is not None and np.isfinite(loss)


@pytest.mark.parametrize("kind", sorted(OPTIMIZERS))
def test_same_seed_same_run_other_seed_other_run(kind: str) -> None:
    runs = []
    for seed in (0, 0, 1):
        spec = task_spec(kind, iterations=2, seed=seed, **quick(kind, 10))
        opt = make_optimizer(spec)
        opt.tell(evaluate(spec, opt.ask()))
        runs.append(_asks(opt))
    assert runs[0] == runs[1] != runs[2]


@pytest.mark.parametrize("kind", sorted(OPTIMIZERS))
def test_diverged_and_failed_samples_are_accepted(kind: str) -> None:
    spec = task_spec(kind, iterations=3, **quick(kind, 10))
    opt = make_optimizer(spec)
    while not opt.finished:
        batch = opt.ask()
        told = evaluate(spec, batch)
        if len(batch) > 2:  # not the redraw batches, so that some probes get through
            told = evaluate(spec, batch, diverge={batch[1].key})
            told[-1] = Evaluation(batch[-1], "failed")
        opt.tell(told)
    assert opt.best()[1] is not None


def test_zerograds_redraws_diverged_probes_then_gives_up() -> None:
    spec = task_spec("zerograds", iterations=2, surrogate_steps=10, max_redraws=2)
    opt = make_optimizer(spec)
    first = opt.ask()
    opt.tell(evaluate(spec, first, diverge={"it0-p1"}))
    assert opt.iteration == 0
    redraw = opt.ask()
    assert [s.key for s in redraw] == ["it0-p1-r1"]
    assert redraw[0].weights != first[2].weights  # a fresh probe, not the same one again
    opt.tell(evaluate(spec, redraw, diverge={"it0-p1-r1"}))
    assert [s.key for s in opt.ask()] == ["it0-p1-r2"]
    opt.tell(evaluate(spec, opt.ask(), diverge={"it0-p1-r2"}))
    assert opt.iteration == 1  # bounded: dropped after max_redraws rounds


def test_zerograds_redraws_a_refused_probe_but_not_a_refused_centre() -> None:
    """A design refused for its shape (whatever the launch) would be refused again at the
    same point: a probe is drawn anew, the centre is not flown again."""
    from shared.schemas import INFEASIBLE_METRIC, SHAPE_INFEASIBLE_METRIC

    spec = task_spec("zerograds", iterations=2, surrogate_steps=10, max_redraws=2)
    opt = make_optimizer(spec)
    first = opt.ask()
    refused = {"it0-c", "it0-p1"}
    opt.tell(
        [
            Evaluation(
                e.sample, "failed", metrics={INFEASIBLE_METRIC: 1.0, SHAPE_INFEASIBLE_METRIC: 1.0}
            )
            if e.sample.key in refused
            else e
            for e in evaluate(spec, first)
        ]
    )
    assert [s.key for s in opt.ask()] == ["it0-p1-r1"]


def test_all_diverged_iteration_does_not_crash() -> None:
    spec = task_spec("zerograds", iterations=2, surrogate_steps=10, max_redraws=0)
    opt = make_optimizer(spec)
    start = opt.ask()[0].weights
    opt.tell(evaluate(spec, opt.ask(), diverge={s.key for s in opt.ask()}))
    assert opt.iteration == 1 and opt.ask()[0].weights == start


def test_tell_needs_the_pending_batch() -> None:
    spec = task_spec("random", iterations=2)
    opt = make_optimizer(spec)
    told = evaluate(spec, opt.ask())
    with pytest.raises(Conflict, match="missing: it0-p5"):
        opt.tell(told[:-1])
    with pytest.raises(Conflict, match="exactly once"):
        opt.tell([*told, told[0]])
    opt.tell(told)
    opt.tell(evaluate(spec, opt.ask()))
    with pytest.raises(Conflict, match="finished"):
        opt.tell([])


def test_restore_refuses_a_foreign_state() -> None:
    spec = task_spec("zerograds", iterations=3)
    state = make_optimizer(spec).state_dict()
    with pytest.raises(InvalidInput, match="different task spec"):
        restore_optimizer(task_spec("zerograds", iterations=3, sigma=0.3), state)
    with pytest.raises(InvalidInput, match="kind 'zerograds'"):
        restore_optimizer(task_spec("cmaes"), state)
    # The budget may grow without invalidating the state.
    assert restore_optimizer(task_spec("zerograds", iterations=10), state).iteration == 0


def test_a_stored_state_survives_an_upgrade_that_adds_spec_fields_with_defaults() -> None:
    from shared.optimizer_spec import OptimizerSpec
    from shared.schemas import SimulationSpec, TaskSpec

    spec = TaskSpec.model_validate(
        {**task_spec("zerograds", iterations=3, sigma=0.2).model_dump(), "simulation": {"grid": 24}}
    )
    opt = make_optimizer(spec)
    opt.tell(evaluate(spec, opt.ask()))
    stored_spec = json.loads(spec.model_dump_json())  # as the store keeps them
    stored_state = json.loads(json.dumps(opt.state_dict()))

    class NextSimulationSpec(SimulationSpec):
        new_physics_option: float = 1.0

    class NextOptimizerSpec(OptimizerSpec):
        new_schedule: str = "geometric"

    class NextTaskSpec(TaskSpec):
        new_top_level_option: int = 7
        simulation: NextSimulationSpec | None = None
        optimizer: NextOptimizerSpec = NextOptimizerSpec()

    upgraded = NextTaskSpec.model_validate(stored_spec)
    assert upgraded.optimizer.new_schedule == "geometric"
    restored = restore_optimizer(upgraded, stored_state)
    assert restored.iteration == 1
    # a steering field that changed still refuses the state
    changed = NextTaskSpec.model_validate({**stored_spec, "new_top_level_option": 8})
    with pytest.raises(InvalidInput, match="different task spec"):
        restore_optimizer(changed, stored_state)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(UnknownKey, match="unknown optimiser 'sgd'"):
        from shared.optim import optimizer_class

        optimizer_class("sgd")
    for bad in (
        {"sigma": 0.0},
        {"sigma": -1.0},
        {"iterations": 0},
        {"probes": 0},
        {"sigma_min": 0.5},
    ):
        with pytest.raises(ValidationError):
            task_spec("zerograds", **bad)
    with pytest.raises(ValidationError, match="arbitrary weights must each lie in"):
        task_spec("zerograds").model_copy(update={}).model_validate(
            {**task_spec().model_dump(), "initial_weights": {"seed00": 1.5}}
        )


def test_custom_task_with_unknown_term_is_refused() -> None:
    from shared.schemas import TaskSpec

    spec = TaskSpec(kind="custom", bases=["a", "b"], loss_terms=[{"term": "__import__"}])
    with pytest.raises(UnknownKey, match="__import__"):
        make_optimizer(spec)


FLAT_OPTIMIZER_SPEC = {
    "kind": "zerograds",
    "seed": 0,
    "iterations": 100,
    "probes": 5,
    "sigma": 0.15,
    "sigma_decay": 0.99,
    "surrogate_hidden": 64,
    "surrogate_steps": 100,
    "surrogate_lr": 0.01,
    "weight_steps": 3,
    "weight_lr": 0.01,
    "replay": False,
    "alpha_draws": 1,
    "antithetic": False,
    "deterministic": False,
    "sigma_min": 0.0,
    "replay_window": 4,
    "replay_weighting": "own",
    "max_redraws": 2,
}
"""The flat OptimizerSpec's dump at its defaults: every option, whatever the kind."""

STORED_FLAT_SPECS = [
    (
        FLAT_OPTIMIZER_SPEC | {"iterations": 3, "sigma": 0.2, "surrogate_steps": 5, "replay": True},
        ("291cd4a5bcbe04ee", "f8d5ea2d6ef7952d"),
    ),
    (
        FLAT_OPTIMIZER_SPEC | {"kind": "cmaes", "iterations": 2, "sigma": 0.3},
        ("b451d1a866fa8de7", "d4623653c45e80ba"),
    ),
    (
        FLAT_OPTIMIZER_SPEC | {"kind": "random", "iterations": 2, "probes": 2},
        ("b8c52a39ced03dad", "3803a5687d21df10"),
    ),
]
"""Optimiser specs as the store kept them while every option was a flat field of
OptimizerSpec, with the two fingerprints the optimiser states of then carry."""


@pytest.mark.parametrize(
    ("flat", "fingerprints"), STORED_FLAT_SPECS, ids=[f["kind"] for f, _ in STORED_FLAT_SPECS]
)
def test_a_state_stored_under_the_flat_optimizer_spec_restores(
    flat: dict[str, Any], fingerprints: tuple[str, str]
) -> None:
    from shared.optim.batch import spec_fingerprint
    from shared.schemas import TaskSpec

    stored = {"kind": "descent", "bases": BASES, "optimizer": flat}
    spec = TaskSpec.model_validate(stored)
    assert isinstance(spec.optimizer.options, OPTIMIZERS[flat["kind"]].options_model)
    for name, value in spec.optimizer.options.model_dump().items():
        assert value == flat[name]  # every option of the kind came across
    assert (spec_fingerprint(spec), spec_fingerprint(spec, with_defaults=True)) == fingerprints
    opt = make_optimizer(spec)
    opt.tell(evaluate(spec, opt.ask()))
    state = json.loads(json.dumps(opt.state_dict()))
    for fingerprint in fingerprints:
        restored = restore_optimizer(spec, {**state, "fingerprint": fingerprint})
        assert _asks(restored) == _asks(opt)
    # the spec as the store now keeps it reads back to the same spec and fingerprint
    again = TaskSpec.model_validate(json.loads(spec.model_dump_json()))
    assert again == spec and spec_fingerprint(again) == fingerprints[0]


def test_an_option_the_optimiser_does_not_have_is_refused_by_name() -> None:
    with pytest.raises(ValidationError, match="optimiser 'cmaes' has no option 'replay'"):
        task_spec("cmaes", replay=True)
    with pytest.raises(ValidationError, match="optimiser 'random' has no option 'sigma'"):
        task_spec("random", sigma=0.3)
    with pytest.raises(ValidationError, match=r"optimizer\.options\.sigma\n  Extra inputs"):
        task_spec("random", options={"sigma": 0.3})
    with pytest.raises(ValidationError, match="both flat and under options"):
        task_spec("zerograds", sigma=0.2, options={"sigma": 0.3})
    nested = task_spec("zerograds", options={"replay": True, "sigma": 0.2})
    assert nested == task_spec("zerograds", replay=True, sigma=0.2)
