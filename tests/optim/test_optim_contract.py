"""Every optimiser: JSON round trips ask the same, asks stay inside the mode, tell rules."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from optim_support import evaluate, task_spec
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
    spec = task_spec(kind, mode, iterations=6, surrogate_steps=20, **options)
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
        spec = task_spec(kind, iterations=2, surrogate_steps=10, seed=seed)
        opt = make_optimizer(spec)
        opt.tell(evaluate(spec, opt.ask()))
        runs.append(_asks(opt))
    assert runs[0] == runs[1] != runs[2]


@pytest.mark.parametrize("kind", sorted(OPTIMIZERS))
def test_diverged_and_failed_samples_are_accepted(kind: str) -> None:
    spec = task_spec(kind, iterations=3, surrogate_steps=10)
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
    from shared.schemas import OptimizerSpec, SimulationSpec, TaskSpec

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
