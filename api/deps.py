"""FastAPI dependencies: the app's services, and the owner behind a bearer token."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from services.catalog import Catalog
from services.executors import Executor
from services.shapes import ShapeService
from shared.config import Settings
from shared.errors import Unauthorized
from shared.store import Store, tasks, tokens


@dataclass
class Services:
    """Everything a route may use; one per app, on ``app.state.services``."""

    settings: Settings
    store: Store
    executor: Executor
    catalog: Catalog
    shapes: ShapeService


def get_services(request: Request) -> Services:
    """The app's services."""
    return request.app.state.services


_bearer = HTTPBearer(auto_error=False, description="an API token from `samara token create`")


def current_owner(
    services: Annotated[Services, Depends(get_services)],
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str:
    """The owner of the request's bearer token; 401 without a valid one."""
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise Unauthorized("missing bearer token (Authorization: Bearer <token>)")
    with services.store.reader() as s:
        return tokens.verify_token(s, credentials.credentials)


ServicesDep = Annotated[Services, Depends(get_services)]
OwnerDep = Annotated[str, Depends(current_owner)]


def owned_task(task_id: str, services: ServicesDep, owner: OwnerDep) -> str:
    """The path's task id once the caller is known to own it (404 otherwise). A route that
    takes a body depends on it so that ownership is settled before the body is validated:
    another owner's task answers 404 to any body, never a 422 that says it exists."""
    with services.store.reader() as s:
        tasks.get_task(s, task_id, owner)
    return task_id


OwnedTaskDep = Annotated[str, Depends(owned_task)]
