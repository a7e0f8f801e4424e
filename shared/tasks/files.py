"""Task files: a TaskSpec written as YAML (or JSON, which is YAML too).

``load_task_file`` reads one and reports every problem as :class:`InvalidInput` naming the
file, the field and what is wrong (an unknown loss term as :class:`UnknownKey`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from shared.contract import describe_validation_error
from shared.errors import InvalidInput, UnknownKey
from shared.schemas import TaskSpec
from shared.tasks.resolve import check_task_spec
from shared.tasks.vocabulary import entry_context

MAX_TASK_FILE_BYTES = 1_000_000
"""A task file is a few hundred bytes; anything this large is not one."""


def read_task_data(path: str | Path) -> dict[str, Any]:
    """The mapping a task file holds, before validation."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"task file {path}: no such file")
    if path.stat().st_size > MAX_TASK_FILE_BYTES:
        raise InvalidInput(f"task file {path}: larger than {MAX_TASK_FILE_BYTES} bytes")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InvalidInput(f"task file {path}: not UTF-8 text") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise InvalidInput(f"task file {path}: not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise InvalidInput(f"task file {path}: must hold a mapping of TaskSpec fields")
    return data


def load_task_file(path: str | Path, context: dict[str, Any] | None = None) -> TaskSpec:
    """The TaskSpec of a YAML file, checked: a task file is where a spec enters, so the
    registries' names are checked with the rest (``context``: more of it, such as the seed
    keys, see :mod:`shared.schemas`)."""
    data = read_task_data(path)
    try:
        spec = TaskSpec.model_validate(data, context={**(context or {}), **entry_context()})
    except ValidationError as exc:
        raise InvalidInput(
            f"task file {path}: {describe_validation_error(exc, top='(top level)')}"
        ) from None
    try:
        check_task_spec(spec)
    except UnknownKey as exc:
        raise UnknownKey(f"task file {path}: {exc}") from None
    except InvalidInput as exc:
        raise InvalidInput(f"task file {path}: {exc}") from None
    return spec
