"""The paper studies' tables: a study's re-evaluation, its validation on the finer fidelity
and its paired comparison (each from its ``study.json``), and the overview of every
experiment (an index that names the studies' ``study.json`` and the experiments' task files,
loaded by :func:`read_overview`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from services.doc_tables.cells import blend, number, p_value, percent, spread, table
from shared.errors import InvalidInput

LOSS_LABELS: dict[str, tuple[str, int]] = {
    "descent": ("m fallen in 0.8 s", 3),
    "spin": ("−\\|ω_z\\| at 0.8 s, rad/s", 2),
    "distance": ("m", 3),
    "fabrication": ("−\\|ω_z\\| at 1.5 s, rad/s", 2),
}
"""Per experiment: what its loss measures (a column header) and the decimals shown."""


STEADY_LOSS_LABELS: dict[str, tuple[str, int]] = {
    "descent": ("m/s lost over the tail", 3),
    "spin": ("−mean \\|ω_z\\| over the tail, rad/s", 2),
    "distance": ("m, means over the tail", 3),
    "fabrication": ("−mean \\|ω_z\\| over the tail, rad/s", 2),
}
"""The same for the steady form of each loss (a study of the ``samara`` column)."""


def _loss_label(report: dict[str, Any]) -> tuple[str, int]:
    """What a study's loss measures: the column's form of it (a study that names no column
    predates the steady form and flew the paper's)."""
    from services.paper.experiments import get_column

    steady = "column" in report and get_column(report["column"]).loss_form == "steady"
    return (STEADY_LOSS_LABELS if steady else LOSS_LABELS)[report["experiment"]]


def paper_evaluation(report: dict[str, Any]) -> str:
    """A paper study's re-evaluation (its ``study.json``): each design's mean loss and spread
    over the same re-flights and how many finished; the optimised design with its blend."""
    label, digits = _loss_label(report)
    designs = report["evaluation"]["designs"]
    start = designs["start"]
    start_key = blend(start["weights"])
    rows: list[tuple[object, ...]] = []
    for key, stats in designs.items():
        if key == "start":
            name = f"start ({start_key})"
        elif key == "optimised":
            name = f"**optimised** ({blend(stats['weights'])})"
        else:
            name = key.removeprefix("base:")
        done = f"{stats['done']} of {stats['flights']}"
        mean = number(stats["mean"], digits)
        rows.append(
            (
                name,
                f"**{mean}**" if key == "optimised" else mean,
                spread(stats["spread"], digits),
                done if stats["done"] == stats["flights"] else f"**{done}**",
            )
        )
    header = ("design", f"mean loss ({label})", "spread (std)", "flights done")
    return table(header, rows)


def paper_validation(report: dict[str, Any]) -> str:
    """A paper study's validation (``study.json``'s ``validation``): the designs flown again
    on the finer fidelity under the first of the same α."""
    label, digits = _loss_label(report)
    check = report["validation"]
    grid, flights = check["lattice"]["grid"], check["reflights"]
    finer = int(check["lattice"].get("levels") or 1) - 1
    lattice = f"{grid}³" + (f" with {finer} finer level{'s' if finer > 1 else ''}" if finer else "")
    rows: list[tuple[object, ...]] = []
    for key, stats in check["evaluation"]["designs"].items():
        name = key.removeprefix("base:")
        if key == "start":
            name = f"start ({blend(stats['weights'])})"
        rows.append(
            (
                name,
                number(stats["mean"], digits),
                spread(stats["spread"], digits),
                f"{stats['done']} of {stats['flights']}",
            )
        )
    header = (
        "design",
        f"mean loss at {lattice} ({label}, {flights} flights)",
        "spread (std)",
        "flights done",
    )
    return table(header, rows)


def _interval(c: dict[str, Any]) -> str:
    """A paired comparison's 95 % interval on the relative change; ``–`` where it has none."""
    if c["ci95"] is None:
        return "–"
    low, high = c["ci95"]
    return f"{percent(low)} to {percent(high)}"


def paper_comparison(report: dict[str, Any]) -> str:
    """A paper study's paired comparison (``study.json``'s ``comparison``): the optimised
    design against the best base and against the start over the launches both finished."""
    from services.paper.evaluation import recorded_comparison

    comparison = recorded_comparison(report)
    if comparison is None:
        raise InvalidInput(f"paper-comparison: {report.get('task')} has no optimised design")
    rows: list[tuple[object, ...]] = []
    for name, c in (
        (f"the best base ({comparison['best_base']})", comparison),
        ("the start", comparison["start"]),
    ):
        rows.append(
            (
                name,
                c["pairs"],
                percent(c["relative_change"]),
                _interval(c),
                p_value(c["p_value"]),
                f"**{c['verdict']}**",
            )
        )
    header = (
        "optimised against",
        "shared launches",
        "mean paired change",
        "95 % interval",
        "p (paired t)",
        "verdict",
    )
    return table(header, rows)


# -- the overview ------------------------------------------------------------------------


def _verdict(c: dict[str, Any] | None) -> str:
    """A paired verdict (``services.paired``) in a cell: the verdict, the relative change
    and its 95 % interval."""
    if c is None:
        return "– (no design to compare)"
    if c["pairs"] == 0:
        return "– (no launch that both designs finished in a known order)"
    text = f"**{c['verdict']}**, {percent(c['relative_change'])}"
    if c["ci95"] is not None:
        text += f" (95 %: {_interval(c)})"
    return text


def _budget(report: dict[str, Any], full: int) -> str:
    """What a study ran: its iterations against the task file's, its re-flights against the
    protocol's, and its task where it is not the experiment's own."""
    from services.paper.evaluation import REFLIGHTS

    if report.get("study") == "robustness":
        runs = [arm["iterations"] for arm in report["arms"].values()]
        text = f"{min(runs)} of {full} iterations per arm"
    else:
        text = f"{report['iterations']} of {full} iterations"
    text += f", {report['reflights']} of {REFLIGHTS} re-flights"
    if report["task"] != f"paper-{report['experiment']}":
        text += f", task `{report['task']}`"
    return text


def _study_verdict(report: dict[str, Any]) -> str:
    """The paired verdicts a study ended with: the optimised design against the best base;
    for a robustness comparison, the design optimised with p(α) against the one optimised
    at the nominal launch, and each against the best base."""
    if report.get("study") == "robustness":
        c = report["comparison"]
        return (
            f"with p(α) vs nominal: {_verdict(c['expectation_vs_nominal'])}; vs the best base: "
            f"with p(α) {_verdict(c['expectation'])}, nominal {_verdict(c['nominal'])}"
        )
    from services.paper.evaluation import recorded_comparison

    comparison = recorded_comparison(report)
    text = _verdict(comparison)
    if comparison is not None and comparison.get("recorded_from"):
        text += ", paired from the recorded losses"
    return text


def paper_overview(index: dict[str, Any]) -> str:
    """The overview of the paper's experiments (``docs/results/overview.json``, as
    :func:`read_overview` loads it): for each, the budget each study ran, its column and its
    paired verdict against the best base, read from the studies' ``study.json``
    (``report``); ``not yet run`` where it has none. The full budget is the experiment's
    task file's (``iterations``)."""
    rows: list[tuple[object, ...]] = []
    for entry in index["experiments"]:
        full = entry["iterations"]
        studies = entry["studies"]
        title = entry["title"]
        if not studies:
            link = f"[not yet run](#{entry['anchor']})" if "anchor" in entry else "–"
            rows.append((title, f"`{entry['task_file']}`", "not yet run", "–", "–", link))
            continue
        several = len(studies) > 1

        def cell(text: str, report: dict[str, Any], several: bool = several) -> str:
            return f"{report.get('column') or 'samara'}: {text}" if several else text

        reports = [s["report"] for s in studies]
        rows.append(
            (
                title,
                f"`{entry['task_file']}`",
                "; ".join(cell(_budget(r, full), r) for r in reports),
                ", ".join(r.get("column") or "samara" for r in reports),
                "; ".join(cell(_study_verdict(r), r) for r in reports),
                ", ".join(
                    f"[{r.get('column') or 'samara'}](#{s['anchor']})"
                    for s, r in zip(studies, reports, strict=True)
                ),
            )
        )
    header = ("experiment", "task file", "budget run", "columns run", "verdict (paired)", "table")
    return table(header, rows)


def read_overview(source: Path, root: Path) -> dict[str, Any]:
    """The overview's index ``source`` with what it names loaded (paths from ``root``): each
    study's ``study.json`` as its ``report`` and each experiment's full budget as its
    ``iterations`` (its task file's). OSError or ValueError, naming the file, for one that
    cannot be read."""
    import yaml

    def included(path: Path, parse: Any) -> Any:
        try:
            return parse(path.read_text())
        except (ValueError, yaml.YAMLError) as exc:
            # the table's error names the index; this names the file within it
            raise ValueError(f"{path}: {exc}") from exc

    index: dict[str, Any] = json.loads(source.read_text())
    for entry in index["experiments"]:
        task = included(root / entry["task_file"], yaml.safe_load)
        entry["iterations"] = int(task["optimizer"]["iterations"])
        for study in entry["studies"]:
            study["report"] = included(root / study["path"], json.loads)
    return index
