"""Seed libraries (listed, registered by content, fetched), shape previews and one-off
simulation jobs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, Response

from api.deps import OwnerDep, ServicesDep
from api.schemas import (
    LibraryPublic,
    LibraryRegistered,
    MeshPublic,
    PreviewCreate,
    SimulationCreate,
    SimulationPublic,
    TrajectoryPublic,
)
from services.submission import submit_simulation
from shared.errors import NotFound, TooLarge
from shared.store import libraries, samples

router = APIRouter(tags=["shapes"])


@router.get("/libraries", response_model=list[LibraryPublic])
def list_libraries(services: ServicesDep) -> list[LibraryPublic]:
    """The seed libraries shapes can be built from."""
    return [LibraryPublic.model_validate(d) for d in services.catalog.describe()]


Digest = Annotated[str, Path(pattern=r"^[0-9a-f]{64}$", description="SHA-256, lower-case hex")]

LIBRARY_ARCHIVE_TYPE = "application/x-tar"
"""The media type of a library archive sent back."""

UPLOAD_TYPE = "application/octet-stream"
"""The media type of a library archive uploaded (its bytes, whatever a client calls them)."""


async def read_capped(request: Request, limit: int) -> bytes:
    """The request body, refused (TooLarge) as soon as it passes ``limit`` bytes: a body
    sent without a length is not read past the limit either."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise TooLarge(f"library archive larger than {limit} bytes (the limit)")
        chunks.append(chunk)
    return b"".join(chunks)


@router.put(
    "/libraries/{digest}",
    response_model=LibraryRegistered,
    status_code=status.HTTP_201_CREATED,
    responses={200: {"model": LibraryRegistered, "description": "registered already"}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {UPLOAD_TYPE: {"schema": {"type": "string", "format": "binary"}}},
        }
    },
)
async def register_library(
    digest: Digest,
    request: Request,
    services: ServicesDep,
    owner: OwnerDep,
    name: Annotated[str, Query(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")],
) -> Response:
    """Register a library archive (``samara library push``) under its SHA-256: 201 when
    stored now, 200 when it was registered already (stored once). Refused: an archive past
    the size limit (413), one whose hash is not ``digest`` or that is no library (422)."""
    data = await read_capped(request, services.settings.limits.max_library_bytes)
    info = await run_in_threadpool(
        services.catalog.register, data, name=name, owner=owner, expected=digest
    )
    body = LibraryRegistered.model_validate(info)
    code = status.HTTP_201_CREATED if body.stored else status.HTTP_200_OK
    return JSONResponse(body.model_dump(), status_code=code)


@router.get("/libraries/{digest}", response_model=LibraryRegistered)
def library_registered(digest: Digest, services: ServicesDep, owner: OwnerDep) -> LibraryRegistered:
    """A registered library's reference and size (404: not registered)."""
    from shared.shapes.archive import content_ref

    with services.store.reader() as s:
        row = libraries.library_info(s, digest)
    if row is None:
        raise NotFound(f"library sha256:{digest} is not registered")
    return LibraryRegistered(
        library=content_ref(digest),
        digest=digest,
        name=row.name,
        seeds=row.seeds,
        vertices=row.vertices,
        size=row.size,
        stored=False,
    )


@router.get(
    "/libraries/{digest}/archive",
    response_class=Response,
    responses={200: {"content": {LIBRARY_ARCHIVE_TYPE: {}}}},
)
def library_archive(digest: Digest, services: ServicesDep, owner: OwnerDep) -> Response:
    """The archive of a registered library (its SHA-256 is ``digest``)."""
    with services.store.reader() as s:
        data = libraries.get_archive(s, digest)
    return Response(data, media_type=LIBRARY_ARCHIVE_TYPE)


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
