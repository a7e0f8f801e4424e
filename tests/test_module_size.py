"""The house's size rule: a module of the science core or the service layer stays readable
in one sitting, so none grows past MAX_LINES; a file that does is split by concern."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MAX_LINES = 600
"""The most lines a Python file of services/ or shared/ may have."""


def test_no_module_of_services_or_shared_is_over_the_size_rule() -> None:
    sizes = {
        str(path.relative_to(ROOT)): len(path.read_text(encoding="utf-8").splitlines())
        for folder in ("services", "shared")
        for path in sorted((ROOT / folder).rglob("*.py"))
    }
    assert sizes, "no Python files found under services/ and shared/"
    too_long = {name: n for name, n in sizes.items() if n > MAX_LINES}
    assert not too_long, f"split these by concern (at most {MAX_LINES} lines): {too_long}"
