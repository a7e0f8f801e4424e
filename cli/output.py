"""How commands speak: one JSON object on stdout with ``--json``, errors on stderr, exit 2.

Use :func:`command_errors` around a command body so that every :class:`SamaraError` (and
the few standard errors bad input produces) becomes a one-line message and exit status 2,
never a traceback.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import typer
from pydantic import ValidationError

from shared.config import Settings
from shared.contract import describe_validation_error
from shared.errors import SamaraError

EXIT_USAGE = 2
"""Exit status of a command refused for bad input or a known failure."""

ProgressUpdate = Callable[..., None]
"""``update(done, total=None, note="")``: move a :func:`progress` bar."""


@contextmanager
def progress(label: str, *, transient: bool = True) -> Iterator[ProgressUpdate]:
    """The one progress bar of the CLI, on stderr: label, note, bar, done/total, time."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description} {task.fields[note]}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=transient,
    ) as prog:
        task = prog.add_task(label, total=None, note="")

        def update(done: int, total: int | None = None, note: str = "") -> None:
            prog.update(task, completed=done, total=total, note=note)

        yield update


def objective_progress(update: ProgressUpdate) -> Callable[[int, int, float], None]:
    """A ``progress(i, total, objective)`` callback of a fit, drawn on a :func:`progress` bar."""
    return lambda i, total, objective: update(i, total, f"{objective:.4g}")


def note(message: str) -> None:
    """One line of progress on stderr (stdout keeps the result)."""
    typer.echo(message, err=True)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    if hasattr(value, "item"):
        return value.item()
    return value


def emit(payload: dict[str, Any], as_json: bool, human: str | None = None) -> None:
    """Print ``payload`` as one JSON object, or ``human`` (default: key: value lines)."""
    if as_json:
        sys.stdout.write(json.dumps(_jsonable(payload)) + "\n")
        return
    if human is None:
        human = "\n".join(f"{k}: {v}" for k, v in payload.items())
    typer.echo(human)


def fail(message: str) -> typer.Exit:
    """Write ``message`` to stderr and return the Exit to raise."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(EXIT_USAGE)


@contextmanager
def command_errors() -> Iterator[None]:
    """Turn known errors into a message on stderr and exit status 2."""
    try:
        yield
    except SamaraError as exc:
        raise fail(str(exc)) from None
    except ValidationError as exc:
        raise fail(describe_validation_error(exc)) from None
    except (FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        raise fail(f"{exc.strerror}: {exc.filename}") from None


def settings() -> Settings:
    """Build the process's Settings (the one place the CLI reads the environment)."""
    return Settings()
