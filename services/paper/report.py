"""A study's evaluation as a plain-text table."""

from __future__ import annotations

from typing import Any

from services.paper.experiments import get_column


def evaluation_table(report: dict[str, Any]) -> str:
    """The re-evaluation as a plain-text table (lower loss is better)."""
    ev = report["evaluation"]
    flights = report["reflights"]
    lines = [
        f"{report['experiment']} (Sec. {report['section']}): each design flown under the same "
        f"{flights} fresh α (lower loss is better)"
    ]
    if "column" in report:
        lines.append(f"column {report['column']}: {get_column(report['column']).description}")
    lines.append(f"{'design':24s} {'mean loss':>12s} {'spread':>11s} {'flights':>8s}")

    def row(label: str, stats: dict[str, Any]) -> str:
        mean = "–" if stats["mean"] is None else f"{stats['mean']:.5g}"
        spread = "–" if stats["spread"] is None else f"{stats['spread']:.3g}"
        return f"{label:24s} {mean:>12s} {spread:>11s} {stats['done']:>4d}/{stats['flights']}"

    def rows(ev: dict[str, Any]) -> None:
        for label, stats in ev["designs"].items():
            mark = " (best base)" if label == f"base:{ev['best_base']}" else ""
            lines.append(row(label + mark, stats))
        change = ev["relative_change"]
        if change is not None:
            lines.append(
                f"optimised vs best base ({ev['best_base']}): {100 * change:+.1f} % change of "
                "the mean loss (negative: better)"
            )

    rows(ev)
    check = report.get("validation")
    if check is not None:
        grid, steps = check["lattice"]["grid"], check["lattice"]["steps"]
        lines.append(
            f"validation at the {check['fidelity']!r} fidelity ({grid}³, {steps} steps), "
            f"the first {check['reflights']} of the same α:"
        )
        rows(check["evaluation"])
    return "\n".join(lines)
