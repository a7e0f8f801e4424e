"""The import contracts of pyproject.toml (docs/architecture.md §2) hold, and they are not
vacuous: an import that runs up a layer, even one inside a function, breaks them."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("shared", "services", "worker", "api", "cli")
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint_imports(tree: Path) -> subprocess.CompletedProcess[str]:
    """``lint-imports`` on the packages under ``tree`` (they, not the installed ones, are
    found first), with the contracts of ``tree/pyproject.toml``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A copy of the project's packages and its pyproject.toml."""
    for name in PACKAGES:
        shutil.copytree(
            ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__", "*.so")
        )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_project_keeps_its_import_contracts(tree: Path) -> None:
    done = _lint_imports(tree)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 broken" in done.stdout


UPWARD = [
    (
        "shared/schemas.py",
        "def _kinds() -> object:\n    from shared.tasks.catalog import TASKS\n\n    return TASKS\n",
        "shared: the science core above the contracts",
    ),
    (
        "shared/sim/fluid.py",
        "def _select() -> object:\n    from shared.sim.backends import select_backend\n\n"
        "    return select_backend\n",
        "sim: the seam one way (host, backends, interfaces)",
    ),
    (
        "worker/noop.py",
        "def _coordinator() -> object:\n    import services.coordinator\n\n"
        "    return services.coordinator\n",
        "Layers: cli, api, services, worker, shared",
    ),
    (
        "shared/optim/cmaes.py",
        "def _other() -> object:\n    from shared.optim import tpe\n\n    return tpe\n",
        "Each optimiser stands alone",
    ),
]


@pytest.mark.parametrize(("path", "code", "contract"), UPWARD, ids=[u[0] for u in UPWARD])
def test_an_import_inside_a_function_that_runs_up_a_layer_breaks_a_contract(
    tree: Path, path: str, code: str, contract: str
) -> None:
    with (tree / path).open("a", encoding="utf-8") as module:
        module.write("\n\n" + code)
    done = _lint_imports(tree)
    assert done.returncode != 0, done.stdout
    broken = [line for line in done.stdout.splitlines() if line.endswith("BROKEN")]
    assert f"{contract} BROKEN" in broken, done.stdout
