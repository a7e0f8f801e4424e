"""From a TaskSpec to the concrete settings of its samples (defaults filled in)."""

from __future__ import annotations

from shared.schemas import AlphaDistribution, LossSpec, SimulationSpec, TaskSpec
from shared.sim.masses import get_mass_model
from shared.tasks.catalog import get_task


def simulation_for(spec: TaskSpec) -> SimulationSpec:
    """The spec's simulation, or its task kind's default."""
    return (
        spec.simulation if spec.simulation is not None else get_task(spec.kind).default_simulation
    )


def alpha_for(spec: TaskSpec) -> AlphaDistribution:
    """The spec's p(α), or its task kind's default under the spec's simulation units."""
    if spec.alpha is not None:
        return spec.alpha
    return get_task(spec.kind).alpha_for(simulation_for(spec))


def loss_spec_for(spec: TaskSpec) -> LossSpec:
    """The loss every sample of the task is scored with."""
    return LossSpec(kind=spec.kind, terms=list(spec.loss_terms), form=spec.loss_form)


def check_task_spec(spec: TaskSpec) -> None:
    """Checks a TaskSpec's schema cannot make alone: the task kind, the loss terms and the
    mass model, for a spec validated by its form alone (one built in code and submitted).

    Raises :class:`~shared.errors.UnknownKey` for an unknown kind, term or mass model and
    :class:`~shared.errors.InvalidInput` for terms on a task that fixes its own loss.
    """
    get_task(spec.kind).terms(spec.loss_terms, spec.loss_form)
    if spec.simulation is not None:
        get_mass_model(spec.simulation.mass_model)
