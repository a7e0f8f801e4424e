"""``samara report docs``: the docs' generated tables, rebuilt from their committed JSON."""

from __future__ import annotations

from pathlib import Path

import typer

from cli.apps import report_app
from cli.output import command_errors, emit, fail


@report_app.command("docs")
def docs_command(
    root: Path = typer.Option(Path("."), "--root", help="the repository's root"),
    check: bool = typer.Option(
        False, "--check", help="change nothing; exit 1 when a table differs from its JSON"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Rewrite every table between ``<!-- table: KIND JSON -->`` and ``<!-- end table -->``
    in README.md and docs/ from its JSON (``services.doc_tables``)."""
    with command_errors():
        from services.doc_tables import regenerate_pages, stale

        if not (root / "docs").is_dir():
            raise fail(f"--root {root}: no docs/ folder there")
        if check:
            behind = stale(root)
            emit(
                {"stale": [f"{b.page.relative_to(root)}: {b.kind} {b.source}" for b in behind]},
                as_json,
                human="\n".join(
                    f"stale: {b.page.relative_to(root)}: {b.kind} {b.source}" for b in behind
                )
                or "every generated table matches its JSON",
            )
            if behind:
                raise typer.Exit(1)
            return
        changed = regenerate_pages(root)
        emit(
            {"rewritten": [str(p.relative_to(root)) for p in changed]},
            as_json,
            human="\n".join(f"rewritten: {p.relative_to(root)}" for p in changed)
            or "every generated table was up to date",
        )
