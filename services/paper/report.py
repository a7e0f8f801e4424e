"""A study's evaluation as a plain-text table."""

from __future__ import annotations

from typing import Any

from services.paper.experiments import get_column


def comparison_line(c: dict[str, Any], design: str, reference: str) -> str:
    """One paired verdict (:func:`services.paired.paired_difference`) of ``design`` against
    ``reference``: the relative change, its interval, the p-value, the verdict."""
    change = c["relative_change"]
    text = f"{design} vs {reference}, paired over {c['pairs']} launches: "
    text += "no pair" if change is None else f"{100 * change:+.1f} %"
    if c["ci95"] is not None:
        low, high = c["ci95"]
        text += f", 95 % interval {100 * low:+.1f} % to {100 * high:+.1f} %"
    if c["p_value"] is not None:
        text += f", p = {c['p_value']:.2g}"
    lost = c["lost"]["design"]
    if lost:
        text += f", {lost} flight(s) lost that the reference finished"
    return f"{text}: {c['verdict'].upper()}"


def verdict_lines(comparison: dict[str, Any] | None) -> list[str]:
    """The paired verdicts of an evaluation, one line each against the best base and the
    start (none without an optimised design)."""
    if comparison is None:
        return []
    return [
        comparison_line(comparison, "optimised", f"the best base ({comparison['best_base']})"),
        comparison_line(comparison["start"], "optimised", "the start"),
    ]


def design_rows(ev: dict[str, Any]) -> list[str]:
    """An evaluation's designs, one line each under a header: mean loss, spread, flights."""
    lines = [f"{'design':24s} {'mean loss':>12s} {'spread':>11s} {'flights':>8s}"]
    for label, stats in ev["designs"].items():
        mark = " (best base)" if label == f"base:{ev['best_base']}" else ""
        mean = "–" if stats["mean"] is None else f"{stats['mean']:.5g}"
        spread = "–" if stats["spread"] is None else f"{stats['spread']:.3g}"
        lines.append(
            f"{label + mark:24s} {mean:>12s} {spread:>11s} {stats['done']:>4d}/{stats['flights']}"
        )
    return lines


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

    def rows(ev: dict[str, Any]) -> None:
        lines.extend(design_rows(ev))
        change = ev["relative_change"]
        if change is not None:
            lines.append(
                f"optimised vs best base ({ev['best_base']}): {100 * change:+.1f} % change of "
                "the mean loss (negative: better)"
            )
        lines.extend(verdict_lines(ev.get("comparison")))

    rows(ev)
    check = report.get("validation")
    if check is not None:
        grid, steps = check["lattice"]["grid"], check["lattice"]["steps"]
        levels = check["lattice"].get("levels", 1)
        nested = f" with {levels - 1} finer level{'s' if levels > 2 else ''}" if levels > 1 else ""
        lines.append(
            f"validation at the {check['fidelity']!r} fidelity ({grid}³{nested}, {steps} steps), "
            f"the first {check['reflights']} of the same α:"
        )
        rows(check["evaluation"])
    return "\n".join(lines)
