"""A study's figures: the loss curve, the radar of the weights (the paper's Figs. 10–11),
the shapes before and after, and the re-flights' trajectories; for a robustness comparison
(Sec. 9.3, with and without p(α)) both arms' loss curves and each design's loss on each
fresh α."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from services.paper.evaluation import Design, Flight, reflight_id, validation_designs
from services.paper.robustness import shown_designs
from services.paper.runner import HistoryPoint
from shared.schemas import ShapeWeights, TaskSpec


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def radar_png(spec: TaskSpec, report: dict[str, Any], path: Path) -> None:
    """The weights of the start, the best base and the optimised design, one axis a base."""
    plt = _pyplot()
    bases = list(spec.bases)
    angles = np.linspace(0.0, 2.0 * np.pi, len(bases), endpoint=False)
    closed = np.concatenate([angles, angles[:1]])
    fig = plt.figure(figsize=(5, 5), dpi=100)
    ax = fig.add_subplot(111, projection="polar")
    ev = report["evaluation"]
    chosen = ["start", f"base:{ev['best_base']}", "optimised"]
    for k, label in enumerate(chosen):
        stats = ev["designs"].get(label)
        if stats is None:
            continue
        r = np.array([stats["weights"].get(b, 0.0) for b in bases])
        r = np.concatenate([r, r[:1]])
        ax.plot(closed, r, "-o", color=f"C{k}", markersize=3, label=label)
        ax.fill(closed, r, color=f"C{k}", alpha=0.1)
    ax.set_xticks(angles)
    ax.set_xticklabels(bases, fontsize=8)
    ax.set_title("weights over the bases", fontsize=10)
    ax.legend(loc="upper right", bbox_to_anchor=(1.3, 1.1), fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def shapes_png(meshes: list[tuple[str, Any]], path: Path) -> None:
    """Top views (x, y) of the given (label, mesh) shapes side by side (a mesh: vertices
    (n, 3), faces (m, 3))."""
    plt = _pyplot()
    # Shared axes: the panels show the shapes' sizes against each other too.
    fig, axes = plt.subplots(
        1, len(meshes), figsize=(3.2 * len(meshes), 3.4), dpi=100, sharex=True, sharey=True
    )
    for ax, (label, mesh) in zip(np.atleast_1d(axes), meshes, strict=True):
        v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        shade = np.full(len(f), 0.7)
        ax.tripcolor(v[:, 0], v[:, 1], f, facecolors=shade, cmap="copper", vmin=0, vmax=1)
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def trajectories_png(curves: list[tuple[str, list[dict[str, Any]]]], path: Path) -> None:
    """Height against time and the top view of each design's re-flights, a colour a design."""
    plt = _pyplot()
    fig, (side, top) = plt.subplots(1, 2, figsize=(9, 4), dpi=100)
    for k, (label, trajectories) in enumerate(curves):
        for j, traj in enumerate(trajectories):
            pos = np.asarray(traj.get("position") or [], dtype=float).reshape(-1, 3)
            t = np.asarray(traj.get("t") or [], dtype=float)
            if len(pos) == 0 or len(t) != len(pos):
                continue
            name = label if j == 0 else None
            side.plot(t, pos[:, 2], color=f"C{k}", alpha=0.6, linewidth=1, label=name)
            top.plot(pos[:, 0], pos[:, 1], color=f"C{k}", alpha=0.6, linewidth=1)
    side.set_xlabel("t (s)")
    side.set_ylabel("z (m)")
    side.set_title("height of the centre of mass")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view")
    top.set_aspect("equal", adjustable="datalim")
    if side.get_legend_handles_labels()[0]:
        side.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def launch_losses_png(ev: dict[str, Any], labels: list[str], path: Path) -> None:
    """Each chosen design's loss on each fresh α of an evaluation, in launch order (the
    designs share the launches, so a column of points is one α), its mean dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for k, label in enumerate(labels):
        stats = ev["designs"][label]
        per_launch = [np.nan if x is None else x for x in stats["per_launch"]]
        launches = np.arange(1, len(per_launch) + 1)
        ax.plot(launches, per_launch, "-o", color=f"C{k}", markersize=4, label=label)
        if stats["mean"] is not None:
            ax.axhline(stats["mean"], color=f"C{k}", linestyle="--", linewidth=1, alpha=0.7)
    ax.set_xticks(
        np.arange(1, max((len(ev["designs"][x]["per_launch"]) for x in labels), default=0) + 1)
    )
    ax.set_xlabel("fresh α (launch)")
    ax.set_ylabel("loss (lower is better)")
    ax.set_title("loss of each design on the same fresh α; dashed: its mean", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _curves(
    shown: list[Design], flights: dict[str, Flight], n: int
) -> list[tuple[str, list[dict[str, Any]]]]:
    """Each shown design's re-flown trajectories, by label."""
    return [
        (
            d.label,
            [
                f.trajectory
                for j in range(n)
                if (f := flights.get(reflight_id(d, j))) is not None and f.trajectory
            ],
        )
        for d in shown
    ]


def write_figures(
    spec: TaskSpec,
    report: dict[str, Any],
    history: list[HistoryPoint],
    flights: dict[str, Flight],
    designs: list[Design],
    shape_of: Callable[[ShapeWeights], Any],
    out: Path,
) -> tuple[dict[str, str], dict[str, str]]:
    """The study's PNGs in ``out``: written files and, for each that could not be, why."""
    from services.report import Artefacts, loss_curve_png

    artefacts = Artefacts()

    def attempt(name: str, make: Callable[[Path], None]) -> None:
        artefacts.attempt(name, out / f"{name}.png", make)

    ev = report["evaluation"]
    shown = validation_designs(designs, ev)
    n = report["reflights"]
    attempt("loss_curve", lambda p: loss_curve_png(history, p))
    attempt("radar", lambda p: radar_png(spec, report, p))
    attempt("shapes", lambda p: shapes_png([(d.label, shape_of(d.weights)) for d in shown], p))
    curves = _curves(shown, flights, n)
    attempt("trajectories", lambda p: trajectories_png(curves, p))
    return artefacts.files, artefacts.missing


def write_robustness_figures(
    report: dict[str, Any],
    histories: dict[str, list[HistoryPoint]],
    flights: dict[str, Flight],
    designs: list[Design],
    shape_of: Callable[[ShapeWeights], Any],
    out: Path,
) -> tuple[dict[str, str], dict[str, str]]:
    """A robustness comparison's PNGs in ``out`` (each arm's loss curve, the loss on each
    fresh α, the shapes and the trajectories of the start, the best base and both arms'
    designs): written files and, for each that could not be, why."""
    from services.report import Artefacts, loss_curve_png

    artefacts = Artefacts()

    def attempt(name: str, make: Callable[[Path], None]) -> None:
        artefacts.attempt(name, out / f"{name}.png", make)

    for arm, history in histories.items():

        def curve(p: Path, history: list[HistoryPoint] = history) -> None:
            loss_curve_png(history, p)

        attempt(f"loss_curve_{arm}", curve)
    ev = report["evaluation"]
    shown = shown_designs(designs, ev)
    attempt("launch_losses", lambda p: launch_losses_png(ev, [d.label for d in shown], p))
    attempt("shapes", lambda p: shapes_png([(d.label, shape_of(d.weights)) for d in shown], p))
    curves = _curves(shown, flights, report["reflights"])
    attempt("trajectories", lambda p: trajectories_png(curves, p))
    return artefacts.files, artefacts.missing
