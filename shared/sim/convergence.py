"""Richardson extrapolation of a flight figure over lattices refined by a constant ratio.

A figure f measured on three lattices of spacing h, h/r and h/r² (one, two and three nested
levels: r = 2) behaves, once the lattices resolve the flow, as f(h) = f∞ + C hᵖ. Then the
observed order is p = log(Δ₁ / Δ₂) / log r with Δ₁ = f(h) − f(h/r) and Δ₂ = f(h/r) − f(h/r²),
and the converged value is f∞ = f(h/r²) − Δ₂ / (rᵖ − 1). That holds only where the three
converge monotonically (Δ₁ and Δ₂ of one sign, |Δ₂| < |Δ₁|); elsewhere no estimate is made and
:class:`Richardson` says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MONOTONE = "monotone"
"""The three values converge monotonically: an order and a limit."""
OSCILLATING = "oscillating"
"""The differences change sign: no estimate."""
NOT_CONVERGING = "not converging"
"""The finer difference is no smaller than the coarser: no estimate."""
CONVERGED = "converged"
"""The two finer values are equal (to the tolerance): the limit is that value, no order."""


@dataclass(frozen=True)
class Richardson:
    """The extrapolation of three values; ``order`` and ``limit`` None where there is none."""

    verdict: str
    order: float | None
    limit: float | None


def richardson(
    coarse: float, medium: float, fine: float, ratio: float = 2.0, tol: float = 1e-12
) -> Richardson:
    """The observed order and converged value from the values on spacings h, h/ratio and
    h/ratio² (module docstring); ``tol``: the absolute difference taken as none."""
    if not all(math.isfinite(x) for x in (coarse, medium, fine)):
        raise ValueError(f"three finite values are needed, not {coarse}, {medium}, {fine}")
    if ratio <= 1.0:
        raise ValueError(f"the refinement ratio must exceed 1, not {ratio}")
    d1, d2 = coarse - medium, medium - fine
    if abs(d2) <= tol:
        return Richardson(CONVERGED, None, fine)
    if abs(d1) <= tol or (d1 > 0) != (d2 > 0):
        return Richardson(OSCILLATING, None, None)
    if abs(d2) >= abs(d1):
        return Richardson(NOT_CONVERGING, None, None)
    order = math.log(d1 / d2) / math.log(ratio)
    return Richardson(MONOTONE, order, fine - d2 / (ratio**order - 1.0))
