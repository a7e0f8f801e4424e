"""The one place a ``SamaraError`` (or a refused request field) becomes an HTTP answer."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from api.schemas import ErrorBody
from shared.errors import (
    ConfigurationError,
    Conflict,
    InfeasibleDesign,
    InvalidInput,
    NotFound,
    SamaraError,
    SimulationDiverged,
    TooLarge,
    Unauthorized,
)

STATUS_OF: tuple[tuple[type[SamaraError], int], ...] = (
    (Unauthorized, 401),
    (NotFound, 404),
    (Conflict, 409),
    (TooLarge, 413),
    (InvalidInput, 422),
    (SimulationDiverged, 422),
    (InfeasibleDesign, 422),
    (ConfigurationError, 503),
)
"""Most specific first: the first class an error is an instance of gives its status."""


ERROR_RESPONSES: dict[int | str, dict[str, object]] = {
    401: {"model": ErrorBody, "description": "no valid bearer token"},
    404: {"model": ErrorBody, "description": "unknown id, or another owner's"},
    409: {"model": ErrorBody, "description": "not allowed in the resource's state, or a limit"},
    413: {"model": ErrorBody, "description": "request body too large"},
    422: {"model": ErrorBody, "description": "a refused field, named in the message"},
    503: {"model": ErrorBody, "description": "the stack this needs is unavailable"},
}
"""The error answers every API route may give, declared in the OpenAPI schema as they are
sent (FastAPI's default 422 declares a different body)."""


def status_for(exc: SamaraError) -> int:
    """The HTTP status of a samara error (500 for one not listed)."""
    for cls, status in STATUS_OF:
        if isinstance(exc, cls):
            return status
    return 500


async def _samara_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, SamaraError)
    status = status_for(exc)
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    return JSONResponse({"detail": str(exc)}, status_code=status, headers=headers)


async def _request_invalid(_: Request, exc: Exception) -> JSONResponse:
    # FastAPI's own answer echoes the refused input, which cannot be JSON when it is NaN;
    # this one names each field and the problem only.
    assert isinstance(exc, RequestValidationError)
    errors = [
        {"loc": [str(p) for p in err.get("loc", ())], "msg": str(err.get("msg", "invalid"))}
        for err in exc.errors()
    ]
    message = "; ".join(f"{'.'.join(e['loc'][1:]) or 'body'}: {e['msg']}" for e in errors)
    return JSONResponse({"detail": message, "errors": errors}, status_code=422)


def install_error_handler(app: FastAPI) -> None:
    """Register the handlers on ``app``: samara errors, and refused request fields."""
    app.add_exception_handler(SamaraError, _samara_error)
    app.add_exception_handler(RequestValidationError, _request_invalid)
