"""Helpers of the command-line tests: the whole ``samara`` tree, invoked in process."""

from __future__ import annotations

import json
from typing import Any

from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app

_assemble()


def cli_json(command: str, *args: str) -> dict[str, Any]:
    """The JSON object ``samara COMMAND ARGS… --json`` prints, after checking it exited 0.

    ``command`` is split on spaces (subcommands and plain options); ``args`` pass as they
    are (paths).
    """
    result = CliRunner().invoke(app, [*command.split(), *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)
