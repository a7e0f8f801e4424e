"""The contracts refuse bad values with a message that names the field."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from shared.config import Limits
from shared.schemas import (
    AlphaDistribution,
    InitialCondition,
    ShapeWeights,
    SimulationSpec,
    TaskSpec,
    UniformBox,
    validation_context,
)


def _message(exc: pytest.ExceptionInfo[ValidationError]) -> str:
    return str(exc.value)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_weights_refuse_non_finite(bad: float) -> None:
    with pytest.raises(ValidationError) as exc:
        ShapeWeights(weights={"seed00": bad}, mode="arbitrary")
    assert "finite" in _message(exc)


def test_arbitrary_mode_bounds() -> None:
    ShapeWeights(weights={"a": 0.5, "b": 0.5, "c": 0.5, "d": 0.5}, mode="arbitrary")
    with pytest.raises(ValidationError, match=r"\[0, 1\]"):
        ShapeWeights(weights={"a": 1.2}, mode="arbitrary")
    with pytest.raises(ValidationError, match="at most 2"):
        ShapeWeights(weights={"a": 1.0, "b": 1.0, "c": 0.1}, mode="arbitrary")


def test_barycentric_normalises_and_refuses_negative() -> None:
    w = ShapeWeights(weights={"a": 1.0, "b": 3.0}, mode="barycentric")
    assert w.coefficients() == pytest.approx({"a": 0.25, "b": 0.75})
    with pytest.raises(ValidationError, match=">= 0"):
        ShapeWeights(weights={"a": -0.1, "b": 1.0}, mode="barycentric")


def test_unknown_seed_keys_with_context() -> None:
    ctx = validation_context(seed_keys=["seed00", "seed10"])
    with pytest.raises(ValidationError, match="unknown seed keys: seed99"):
        ShapeWeights.model_validate({"weights": {"seed99": 0.5}}, context=ctx)
    with pytest.raises(ValidationError, match="unknown seed keys"):
        TaskSpec.model_validate({"kind": "spin", "bases": ["seed00", "nope"]}, context=ctx)


def test_simulation_limits_from_context() -> None:
    limits = Limits(max_grid=64, max_steps=1000, max_cost=1e12)
    ctx = validation_context(limits=limits)
    SimulationSpec.model_validate({"grid": 32, "steps": 1000}, context=ctx)
    with pytest.raises(ValidationError, match="grid 65 exceeds the limit 64"):
        SimulationSpec.model_validate({"grid": 65, "steps": 10}, context=ctx)
    with pytest.raises(ValidationError, match="steps 2000 exceed"):
        SimulationSpec.model_validate({"grid": 16, "steps": 2000}, context=ctx)


def test_inverted_alpha_bounds_name_the_axis() -> None:
    with pytest.raises(ValidationError, match=r"low\[1\] = 0.5 is above high\[1\] = 0.1"):
        UniformBox(low=(0, 0.5, 0), high=(0, 0.1, 0))
    AlphaDistribution(euler=UniformBox(low=(-0.1,) * 3, high=(0.1,) * 3))


def test_initial_condition_refuses_nan_and_extra_fields() -> None:
    with pytest.raises(ValidationError, match="velocity"):
        InitialCondition(velocity=(0.0, math.nan, 0.0))
    with pytest.raises(ValidationError, match="Extra inputs"):
        InitialCondition.model_validate({"spin": 3})


def test_task_spec_consistency() -> None:
    with pytest.raises(ValidationError, match="unique"):
        TaskSpec(kind="spin", bases=["a", "a"])
    with pytest.raises(ValidationError, match="custom task needs"):
        TaskSpec(kind="custom", bases=["a"])
    with pytest.raises(ValidationError, match="not in bases"):
        TaskSpec(kind="spin", bases=["a"], initial_weights={"b": 1.0})
    with pytest.raises(ValidationError, match="library"):
        TaskSpec(kind="spin", bases=["a"], library="../../etc")
    with pytest.raises(ValidationError, match="no vein"):
        TaskSpec(kind="spin", bases=["a"], simulation=SimulationSpec(vein_fraction=0.3))


def test_a_refined_spec_is_the_same_flight_on_a_finer_lattice() -> None:
    from shared.errors import InvalidInput
    from shared.sim.units import LatticeUnits

    base = SimulationSpec(steps=1000, record_every=50)
    fine = base.refined(2)
    assert (fine.grid, fine.steps, fine.record_every) == (81, 2000, 100)
    # the same box, seed size, duration and sampling times
    assert math.isclose((fine.grid - 1) * fine.dx, (base.grid - 1) * base.dx)
    assert math.isclose(fine.cells_per_unit * fine.dx, base.cells_per_unit * base.dx)
    assert math.isclose(fine.steps * fine.dt, base.steps * base.dt)
    assert math.isclose(fine.record_every * fine.dt, base.record_every * base.dt)
    coarse_units, fine_units = LatticeUnits.from_spec(base), LatticeUnits.from_spec(fine)
    assert math.isclose(fine_units.velocity, coarse_units.velocity)  # same lattice Mach
    nu = base.viscosity
    assert math.isclose(fine_units.tau(nu) - 0.5, 2 * (coarse_units.tau(nu) - 0.5))
    assert base.refined(1) == base
    with pytest.raises(InvalidInput, match="refinement factor"):
        base.refined(0)
    with pytest.raises(ValidationError, match="grid 81 exceeds"):
        base.refined(2, Limits(max_grid=64))
    # a factor that is not whole still gives whole cells and steps, or is refused
    half = base.refined(1.5)
    assert (half.grid, half.steps, half.record_every) == (61, 1500, 75)
    assert math.isclose(half.cells_per_unit * half.dx, base.cells_per_unit * base.dx)
    with pytest.raises(InvalidInput, match=r"gives 53.2 for grid .* whole number"):
        base.refined(1.33)
    with pytest.raises(InvalidInput, match="must be at least 1"):
        base.refined(float("nan"))


def test_the_named_fidelities() -> None:
    from shared.errors import InvalidInput, UnknownKey
    from shared.sim.fidelities import FIDELITIES, VALIDATION, get_fidelity

    spec = SimulationSpec(steps=8000)
    assert get_fidelity("optimise").apply(spec) == spec
    fine = get_fidelity(VALIDATION).apply(spec)
    assert (fine.grid, fine.steps, fine.mass_model) == (61, 12000, spec.mass_model)
    # every fidelity takes the default lattice and the paper's 33³ of Sec. 9.5
    for fidelity in FIDELITIES.values():
        fidelity.apply(SimulationSpec(grid=33, steps=15000, record_every=150))
    with pytest.raises(UnknownKey, match="known fidelities: optimise, validate, nested2, nested3"):
        get_fidelity("fine")
    for name, levels in (("nested2", 2), ("nested3", 3)):
        nested = get_fidelity(name).apply(spec)  # the same box and steps, finer about the seed
        assert (nested.grid, nested.steps, nested.dt) == (spec.grid, spec.steps, spec.dt)
        assert (nested.levels, nested.level_cells) == (levels, "fit")
    with pytest.raises(InvalidInput, match="has 2 already"):
        get_fidelity("nested3").apply(SimulationSpec(levels=2))
