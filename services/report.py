"""What an embedded run leaves in its folder: best shape, curves, outline, summary."""

from __future__ import annotations

import json
import logging
import re
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from services.plots import trajectory_png
from services.shapes import ShapeService
from shared.errors import SamaraError
from shared.schemas import ShapeWeights, TaskSpec
from shared.store import Store, samples, tasks

log = logging.getLogger(__name__)

REASONS_SHOWN = 3
"""Kinds of error a summary lists for the samples that gave no loss, most frequent first."""

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def no_loss_reasons(rows: list[Any]) -> list[dict[str, Any]]:
    """Why samples gave no loss: their errors grouped by kind (the text with its numbers
    masked, so that one refusal of many designs is one kind), each with its count and the
    first message of the kind, most frequent first."""
    errors = [r.error for r in rows if r.status in ("diverged", "failed") and r.error]
    first: dict[str, str] = {}
    for error in errors:
        first.setdefault(_NUMBER.sub("#", error), error)
    kinds = Counter(_NUMBER.sub("#", error) for error in errors)
    return [
        {"samples": count, "error": first[kind]} for kind, count in kinds.most_common(REASONS_SHOWN)
    ]


class Artefacts:
    """The files a report writes and, for each that could not be made, why."""

    def __init__(self) -> None:
        self.files: dict[str, str] = {}
        self.missing: dict[str, str] = {}

    def attempt(self, name: str, path: Path, make: Callable[[Path], Any]) -> None:
        """Make ``path``; a failure (e.g. no shapes stack) is recorded, not raised."""
        try:
            make(path)
            self.files[name] = str(path)
        except (SamaraError, ImportError, OSError, ValueError) as exc:
            self.missing[name] = str(exc)
            log.warning("could not write %s: %s", name, exc)


def loss_curve_png(rows: list[Any], path: Path) -> None:
    """The losses of a task's samples by iteration (rows with iteration, role, loss)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    centre = sorted(
        (r.iteration, r.loss) for r in rows if r.role == "center" and r.loss is not None
    )
    probes = [(r.iteration, r.loss) for r in rows if r.role != "center" and r.loss is not None]
    if probes:
        ax.scatter([i for i, _ in probes], [v for _, v in probes], s=10, alpha=0.5, label="probes")
    if centre:
        ax.plot([i for i, _ in centre], [v for _, v in centre], "-o", color="C3", label="centre")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    if probes or centre:  # a run without a single loss has nothing to label
        ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_run_folder(store: Store, shapes: ShapeService, task_id: str, out: Path) -> dict[str, Any]:
    """Write the run's artefacts into ``out``; the summary (also written as summary.json).

    An artefact that cannot be made (e.g. no shapes stack) is listed under ``missing``
    with the reason, and the others are still written.
    """
    out.mkdir(parents=True, exist_ok=True)
    with store.reader() as s:
        row = tasks.get_task(s, task_id)
        rows = samples.task_samples(s, task_id)
        best = samples.get_sample(s, row.best_sample_id) if row.best_sample_id else None
    artefacts = Artefacts()
    files, missing, attempt = artefacts.files, artefacts.missing, artefacts.attempt
    attempt("loss_curve", out / "loss_curve.png", lambda p: loss_curve_png(rows, p))
    if best is not None and best.trajectory:
        traj = best.trajectory
        attempt(
            "trajectory",
            out / "trajectory.png",
            lambda p: trajectory_png(
                p,
                traj.get("t") or [],
                traj.get("position") or [],
                angular_velocity=traj.get("angular_velocity"),
            ),
        )
    if row.best_weights is not None:
        from shared.tasks import simulation_for

        spec = TaskSpec.model_validate(row.spec)
        library, simulation = spec.library, simulation_for(spec)
        weights = ShapeWeights.model_validate(row.best_weights)
        attempt(
            "best_shape",
            out / "best_shape.ply",
            lambda p: p.write_bytes(shapes.mesh_file(library, weights, "ply")),
        )
        attempt(
            "outline",
            out / "outline.svg",
            lambda p: p.write_bytes(shapes.outline_svg(library, weights, simulation)),
        )
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.status] = counts.get(r.status, 0) + 1
    summary = {
        "task_id": row.id,
        "name": row.name,
        "status": row.status,
        "iterations": row.iteration,
        "best_loss": row.best_loss,
        "best_weights": row.best_weights,
        "best_sample_id": row.best_sample_id,
        "samples": counts,
        "error": row.error,
        "no_loss_reasons": no_loss_reasons(rows),
        "files": files,
        "missing": missing,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files["summary"] = str(out / "summary.json")
    return summary
