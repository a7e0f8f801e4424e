"""The base of every contract: frozen models that refuse unknown fields, finite numbers,
3-vectors, and the one-line description of a refusal.

Nothing here knows a registry: the contracts built on these types validate the form of data
only (see :mod:`shared.schemas`).
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise ValueError("must be a finite number")
    return x


Finite = Annotated[float, AfterValidator(_finite)]
Vec3 = tuple[Finite, Finite, Finite]


class Contract(BaseModel):
    """Base of every contract: unknown fields are refused, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def describe_validation_error(exc: ValidationError, top: str = "input") -> str:
    """One line naming each refused field: ``weights.seed00: must be a finite number; …``."""
    parts = []
    for err in exc.errors():
        where = ".".join(str(p) for p in err.get("loc", ())) or top
        parts.append(f"{where}: {err.get('msg', 'invalid')}")
    return "; ".join(parts)
