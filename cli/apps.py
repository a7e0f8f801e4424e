"""The typer apps of the command tree, shared by the topic modules."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="samara",
    help="Design winged seeds: shape space, flight simulation, optimisation service.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
library_app = typer.Typer(
    help="Seed libraries: list, import, build, add, push.", no_args_is_help=True
)
shape_app = typer.Typer(
    help="Shapes: shoot (Exp*), fit (Log*), check, outline.", no_args_is_help=True
)
bench_app = typer.Typer(help="Benchmarks; each prints JSON.", no_args_is_help=True)
study_app = typer.Typer(help="Studies over design spaces.", no_args_is_help=True)
token_app = typer.Typer(help="API tokens.", no_args_is_help=True)
report_app = typer.Typer(help="Reports made from committed results.", no_args_is_help=True)

app.add_typer(library_app, name="library")
app.add_typer(shape_app, name="shape")
app.add_typer(bench_app, name="bench")
app.add_typer(study_app, name="study")
app.add_typer(token_app, name="token")
app.add_typer(report_app, name="report")
