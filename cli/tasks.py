"""``samara tasks``: the design-task kinds and the loss vocabulary a task file may use."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import typer

from cli.apps import app
from cli.output import command_errors, emit

if TYPE_CHECKING:
    from shared.schemas import LossTerm


def _loss_formula(terms: Sequence[LossTerm]) -> str:
    """``-1·final_z``; a custom task's terms come from its task file."""
    return " ".join(f"{t.coefficient:+g}·{t.term}" for t in terms) or "the task's own terms"


@app.command("tasks")
def list_tasks(
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The task kinds (their flight length, the paper's loss and its steady form) and the
    terms a custom loss can weigh."""
    with command_errors():
        from shared.tasks import TASKS, TERMS

        tasks = [
            {
                "kind": task.kind,
                "description": task.description,
                "steps": task.steps,
                "loss": [t.model_dump() for t in task.fixed_terms],
                "steady_loss": [t.model_dump() for t in task.steady_terms],
            }
            for task in TASKS.values()
        ]
        terms = [{"name": t.name, "unit": t.unit, "doc": t.doc} for t in TERMS.values()]
        width = max(len(t["name"]) for t in terms)
        human = "\n".join(
            [
                "task kinds (loss = Σ coefficient·term, lower is better; the paper's instant "
                "loss, then its steady form, `loss_form: steady`):"
            ]
            + [
                f"  {task.kind:<10} {task.steps:>6} steps  {_loss_formula(task.fixed_terms)}"
                + (
                    f"\n  {'':<10} {'steady':>12}  {_loss_formula(task.steady_terms)}"
                    if task.steady_terms
                    else ""
                )
                for task in TASKS.values()
            ]
            + ["loss terms (a custom task file's `loss_terms`):"]
            + [f"  {t['name']:<{width}}  {t['unit']:<5}  {t['doc']}" for t in terms]
        )
        emit({"tasks": tasks, "terms": terms}, as_json, human=human)
