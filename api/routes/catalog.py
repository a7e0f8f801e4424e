"""Seed libraries, shape previews and one-off simulation jobs."""

from __future__ import annotations

from fastapi import APIRouter, status

from api.deps import OwnerDep, ServicesDep
from api.schemas import (
    LibraryPublic,
    MeshPublic,
    PreviewCreate,
    SimulationCreate,
    SimulationPublic,
    TrajectoryPublic,
)
from services.submission import submit_simulation
from shared.errors import NotFound
from shared.store import samples

router = APIRouter(tags=["shapes"])


@router.get("/libraries", response_model=list[LibraryPublic])
def list_libraries(services: ServicesDep) -> list[LibraryPublic]:
    """The seed libraries shapes can be built from."""
    return [LibraryPublic.model_validate(d) for d in services.catalog.describe()]


@router.post("/shapes/preview", response_model=MeshPublic)
def preview_shape(body: PreviewCreate, services: ServicesDep, owner: OwnerDep) -> MeshPublic:
    """Shoot ``weights`` over a library: the mesh for the viewer (cached)."""
    return MeshPublic.model_validate(services.shapes.mesh_json(body.library, body.weights))


@router.post("/simulations", status_code=status.HTTP_201_CREATED, response_model=SimulationPublic)
def create_simulation(
    body: SimulationCreate, services: ServicesDep, owner: OwnerDep
) -> SimulationPublic:
    """Enqueue one flight simulation of one shape."""
    row = submit_simulation(
        services.store,
        services.executor,
        services.settings,
        services.catalog,
        owner,
        body,
    )
    return SimulationPublic.from_row(row)


def _simulation(services: ServicesDep, sim_id: str, owner: str) -> samples.SampleRow:
    with services.store.reader() as s:
        row = samples.get_sample(s, sim_id, owner)
    if row.task_id is not None:
        raise NotFound(f"simulation {sim_id} not found")
    return row


@router.get("/simulations/{sim_id}", response_model=SimulationPublic)
def get_simulation(sim_id: str, services: ServicesDep, owner: OwnerDep) -> SimulationPublic:
    """Status and result of a one-off simulation."""
    return SimulationPublic.from_row(_simulation(services, sim_id, owner))


@router.get("/simulations/{sim_id}/trajectory", response_model=TrajectoryPublic)
def simulation_trajectory(sim_id: str, services: ServicesDep, owner: OwnerDep) -> TrajectoryPublic:
    """The down-sampled flight of a one-off simulation (null until it is done)."""
    row = _simulation(services, sim_id, owner)
    return TrajectoryPublic(sample_id=row.id, trajectory=row.trajectory)
