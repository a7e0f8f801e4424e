"""The exception hierarchy of samara.

Every error samara raises on purpose derives from :class:`SamaraError`. Library code raises
the most specific subclass; only ``api/`` turns them into HTTP answers and only the CLI
turns them into a message on stderr with exit status 2.

- :class:`InvalidInput`: a value given by a user is unusable (bad weights, NaN, bounds).
  - :class:`InvalidMesh`: a mesh file is malformed, not triangles, or fails a check.
  - :class:`LibraryError`: a seed library folder or archive is malformed.
  - :class:`UnknownKey`: a seed key, task kind, loss term or id that does not exist.
  - :class:`TooLarge`: an upload past its size limit.
- :class:`NotFound`: a stored resource (task, sample, token) does not exist or is not yours.
- :class:`Unauthorized`: a missing or bad API token.
- :class:`Conflict`: an operation that the resource's current state does not allow.
- :class:`SimulationDiverged`: a flight simulation blew up; carries the reason and the step.
- :class:`InfeasibleDesign`: a design that cannot be flown as asked (it does not fit the
  lattice, the launch spin takes its tips past the Mach limit, its surface intersects
  itself); carries a short reason word.
- :class:`ConfigurationError`: settings that cannot work together.
"""

from __future__ import annotations


class SamaraError(Exception):
    """Root of every error samara raises on purpose."""


class InvalidInput(SamaraError, ValueError):
    """A user-supplied value is unusable; the message names the field or file."""


class InvalidMesh(InvalidInput):
    """A mesh file is malformed, is not made of triangles, or fails a check."""


class LibraryError(InvalidInput):
    """A seed library folder or archive is malformed; the message names file and key."""


class UnknownKey(InvalidInput, KeyError):
    """A name that does not exist: seed key, task kind, loss term, backend."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class TooLarge(InvalidInput):
    """An upload (a library archive, a request body) past its size limit."""


class NotFound(SamaraError, LookupError):
    """A stored resource does not exist (or belongs to another owner)."""


class Unauthorized(SamaraError):
    """A missing, malformed or unknown API token."""


class Conflict(SamaraError):
    """The operation is not allowed in the resource's current state."""


class ConfigurationError(SamaraError):
    """Settings that cannot work together (a missing service, a bad URL)."""


class SimulationDiverged(SamaraError):
    """A simulation blew up: NaN, density out of band, Mach above the limit, runaway body.

    ``reason`` is a short machine-readable word (``nan``, ``density``, ``mach``,
    ``runaway``); ``step`` the lattice step at which it was detected.
    """

    def __init__(self, reason: str, step: int, detail: str = "") -> None:
        self.reason = reason
        self.step = step
        self.detail = detail
        msg = f"simulation diverged at step {step}: {reason}"
        super().__init__(f"{msg} ({detail})" if detail else msg)

    def __reduce__(self) -> tuple[type, tuple[str, int, str]]:
        # rebuilt from the constructor's arguments (pickle would pass the message alone):
        # the error crosses process boundaries, from a pool's child to its parent
        return (type(self), (self.reason, self.step, self.detail))


SHAPE_REASONS: frozenset[str] = frozenset({"size", "self-intersection"})
"""The reasons of :class:`InfeasibleDesign` that belong to the shape, not to the launch."""


class InfeasibleDesign(SamaraError):
    """A design that cannot be flown as asked: too big for the lattice, a self-intersecting shell.

    ``reason`` is a short machine-readable word (``size``, ``mach``, ``self-intersection``).
    A task records such a sample as failed with the message, and its optimiser counts it as
    infeasible, as it counts a diverged flight.
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(message)

    @property
    def of_the_shape(self) -> bool:
        """Refused for the shape itself (size, self-intersection), whatever the launch."""
        return self.reason in SHAPE_REASONS

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return (type(self), (self.reason, str(self)))
