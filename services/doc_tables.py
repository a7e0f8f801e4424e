"""The docs' tables, generated from the committed JSON they report.

A table in a markdown page sits between two marker comments that name its kind and its
JSON (a path from the repository root; for a kind that reads a folder of records, the
folder)::

    <!-- table: paper-evaluation docs/results/spin-9.2.json -->
    | design | ... |
    <!-- end table -->

``regenerate`` rewrites every such block from its JSON; ``stale`` lists the blocks whose text
differs from what their JSON gives (``samara report docs --check``, and a default-suite test).
Call order: ``render`` (one table) ← ``regenerate`` (one page) ← ``regenerate_pages`` (a tree).
A renderer reads only its JSON: no number in a generated table comes from anywhere else.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services import peer
from shared.errors import InvalidInput

BLOCK = re.compile(
    r"^(?P<indent>[ \t]*)(?P<open><!-- table: (?P<kind>[a-z-]+) (?P<source>\S+) -->\n)"
    r"(?P<body>.*?)"
    r"^(?P=indent)(?P<close><!-- end table -->)",
    re.DOTALL | re.MULTILINE,
)
"""A generated block: its opening marker (kind, JSON path), the table, the closing marker,
all at one indent (a table inside a list item is indented with it)."""

PAGES = ("README.md", "docs")
"""Where ``regenerate_pages`` looks for markdown (files, or folders searched recursively)."""


def _row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header: tuple[str, ...], rows: list[tuple[object, ...]]) -> str:
    lines = [_row(*header), _row(*("---" for _ in header))]
    return "\n".join([*lines, *(_row(*r) for r in rows)]) + "\n"


def _number(value: float | None, digits: int) -> str:
    """``value`` to ``digits`` decimals with a true minus sign; ``–`` when there is none."""
    if value is None or not math.isfinite(value):
        return "–"
    text = f"{value:.{digits}f}"
    return text.replace("-", "−") if not re.fullmatch(r"-0\.0*", text) else text[1:]


def _spread(value: float | None, digits: int) -> str:
    """A spread to ``digits`` decimals, or to one significant figure where it is smaller."""
    if value is not None and 0 < abs(value) < 0.5 * 10.0**-digits:
        return f"{value:.1g}"
    return _number(value, digits)


def _blend(weights: dict[str, float]) -> str:
    """``0.52 seed30 + 0.23 seed10 + …``: the weights shown to two decimals, largest first;
    a single base at weight 1 by its name alone."""
    shown = sorted(((w, k) for k, w in weights.items() if round(w, 2) > 0), reverse=True)
    if len(shown) == 1 and shown[0][0] == 1.0:
        return shown[0][1]
    return " + ".join(f"{w:.2f} {k}" for w, k in shown)


# -- the kinds --------------------------------------------------------------------------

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
    start_key = _blend(start["weights"])
    rows: list[tuple[object, ...]] = []
    for key, stats in designs.items():
        if key == "start":
            name = f"start ({start_key})"
        elif key == "optimised":
            name = f"**optimised** ({_blend(stats['weights'])})"
        else:
            name = key.removeprefix("base:")
        done = f"{stats['done']} of {stats['flights']}"
        mean = _number(stats["mean"], digits)
        rows.append(
            (
                name,
                f"**{mean}**" if key == "optimised" else mean,
                _spread(stats["spread"], digits),
                done if stats["done"] == stats["flights"] else f"**{done}**",
            )
        )
    header = ("design", f"mean loss ({label})", "spread (std)", "flights done")
    return _table(header, rows)


def paper_validation(report: dict[str, Any]) -> str:
    """A paper study's validation (``study.json``'s ``validation``): the designs flown again
    on the finer fidelity under the first of the same α."""
    label, digits = _loss_label(report)
    check = report["validation"]
    grid, flights = check["lattice"]["grid"], check["reflights"]
    rows: list[tuple[object, ...]] = []
    for key, stats in check["evaluation"]["designs"].items():
        name = key.removeprefix("base:")
        if key == "start":
            name = f"start ({_blend(stats['weights'])})"
        rows.append(
            (
                name,
                _number(stats["mean"], digits),
                _spread(stats["spread"], digits),
                f"{stats['done']} of {stats['flights']}",
            )
        )
    header = (
        "design",
        f"mean loss at {grid}³ ({label}, {flights} flights)",
        "spread (std)",
        "flights done",
    )
    return _table(header, rows)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _p_value(p: float | None) -> str:
    """``3 × 10⁻⁷``: a p-value to one significant figure; ``–`` where there is none."""
    if p is None or not math.isfinite(p):
        return "–"
    if p >= 0.01:
        return f"{p:.2f}"
    mantissa, exponent = f"{p:.0e}".split("e")
    return f"{mantissa} × 10{str(int(exponent)).translate(_SUPERSCRIPT)}"


def _percent(x: float | None) -> str:
    return "–" if x is None else _number(100 * x, 1) + " %"


def paper_comparison(report: dict[str, Any]) -> str:
    """A paper study's paired comparison (``study.json``'s ``comparison``): the optimised
    design against the best base and against the start over the launches both finished."""
    comparison = report["comparison"]
    rows: list[tuple[object, ...]] = []
    for name, c in (
        (f"the best base ({comparison['best_base']})", comparison),
        ("the start", comparison["start"]),
    ):
        low, high = c["ci95"] if c["ci95"] is not None else (None, None)
        rows.append(
            (
                name,
                c["pairs"],
                _percent(c["relative_change"]),
                f"{_percent(low)} to {_percent(high)}",
                _p_value(c["p_value"]),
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
    return _table(header, rows)


OPTIMISER_NAMES: dict[str, str] = {
    "zerograds": "ZeroGrads",
    "zerograds_replay": "ZeroGrads with replay",
    "cmaes": "CMA-ES",
    "tpe": "TPE",
    "random": "random search",
}
"""How the optimiser variants are named in a table."""


def optimiser_comparison(report: dict[str, Any]) -> str:
    """``samara study optimizers``'s report: per variant the median, best and worst of its
    runs' re-flown means and their spread; the start's own re-flown mean above them."""
    rows: list[tuple[object, ...]] = []
    start = report["start"]
    rows.append(
        (
            f"start ({_blend(start['weights'])})",
            f"{_number(start['mean'], 3)} (one design; std {_spread(start['spread'], 3)} "
            f"over its {start['done']} flights)",
            "",
            "",
            "",
        )
    )
    for name, row in report["optimizers"].items():
        rows.append(
            (
                OPTIMISER_NAMES.get(name, name),
                *(_number(row[k], 3) for k in ("median", "best", "worst", "spread")),
            )
        )
    runs = len(report["seeds"])
    header = (
        "optimiser",
        f"median of the {runs} runs' re-flown means ({report['kind']} loss)",
        "best run",
        "worst run",
        "std over runs",
    )
    return _table(header, rows)


def fidelity_study(summary: dict[str, Any]) -> str:
    """``samara study fidelity``'s ``summary.json``: each seed's tail figures, its motion
    pattern and whether it autorotates (``shared.sim.motion``)."""
    rows: list[tuple[object, ...]] = []
    for s in summary["seeds"]:
        if s["diverged"] is not None:
            rows.append((s["key"], "–", "–", "–", "–", "–", s["pattern"], "no"))
            continue
        rows.append(
            (
                s["key"],
                _number(s["descent_speed"], 2),
                _number(s["spin_rate"], 1),
                "yes" if s["spin_sign_held"] else "no",
                _number(s["lateral_sway"], 2),
                _number(s["axis_offset"], 2),
                s["pattern"],
                "**yes**" if s["autorotates"] else "no",
            )
        )
    header = (
        "seed",
        "descent (m/s)",
        "spin \\|ω_z\\| (rad/s)",
        "sense held",
        "sway (m/s)",
        "axis offset",
        "pattern",
        "autorotates",
    )
    return _table(header, rows)


def _read_json(source: Path) -> Any:
    return json.loads(source.read_text())


def divergence_sweep(sweep: dict[str, Any]) -> str:
    """``docs/data/divergence/collect.py``'s ``sweep.json``: each flight of the sweep, its
    outcome, the steps it ran, the highest lattice Mach number, and its tail's descent and
    mean |ω_z| where it flew."""
    rows: list[tuple[object, ...]] = []
    for f in sweep["flights"]:
        flew = f["outcome"] == "flew"
        outcome = "flew" if flew else f"{f['outcome']}: {f.get('message') or ''}".strip(": ")
        rows.append(
            (
                f"`{f['mass_model']}`",
                f["seed"],
                outcome.replace("|", "\\|"),
                f.get("steps", "–"),
                _number(f.get("max_mach"), 3),
                _number(f.get("descent"), 2),
                _number(f.get("spin"), 1),
            )
        )
    header = (
        "mass model",
        "seed",
        "outcome",
        "steps",
        "highest lattice Mach",
        "descent (m/s)",
        "mean abs ω_z over the tail (rad/s)",
    )
    return _table(header, rows)


@dataclass(frozen=True)
class TableKind:
    """One kind of generated table: what it is made from and how."""

    name: str
    source: str
    render: Callable[[Any], str]
    read: Callable[[Path], Any] = _read_json
    """What the marker's path holds, as the renderer takes it (one JSON file by default)."""


TABLE_KINDS: dict[str, TableKind] = {
    k.name: k
    for k in (
        TableKind("paper-evaluation", "a paper study's study.json", paper_evaluation),
        TableKind("paper-validation", "a paper study's study.json", paper_validation),
        TableKind("paper-comparison", "a paper study's study.json", paper_comparison),
        TableKind("optimizers", "samara study optimizers' report", optimiser_comparison),
        TableKind("fidelity", "samara study fidelity's summary.json", fidelity_study),
        TableKind("divergence-sweep", "docs/data/divergence/collect.py's JSON", divergence_sweep),
        TableKind(
            "peer",
            "tools/peer/run.py's folder of flight records",
            peer.peer_tables,
            read=peer.load_peer_folder,
        ),
    )
}
"""The registry of table kinds a marker may name."""


# -- the pages --------------------------------------------------------------------------


def render(kind: str, source: Path) -> str:
    """The table of ``kind`` from ``source`` (its JSON file or folder). InvalidInput for an
    unknown kind, a missing or unreadable source."""
    if kind not in TABLE_KINDS:
        raise InvalidInput(f"unknown table kind {kind!r}; known: {', '.join(TABLE_KINDS)}")
    try:
        data = TABLE_KINDS[kind].read(source)
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"table {kind!r}: cannot read {source}: {exc}") from exc
    return TABLE_KINDS[kind].render(data)


def regenerate(text: str, root: Path) -> str:
    """``text`` (a markdown page) with every generated block rebuilt from its JSON."""

    def rebuilt(match: re.Match[str]) -> str:
        table = _indented(render(match["kind"], root / match["source"]), match["indent"])
        return match["indent"] + match["open"] + table + match["indent"] + match["close"]

    return BLOCK.sub(rebuilt, text)


def _indented(table: str, indent: str) -> str:
    return "".join(indent + line for line in table.splitlines(keepends=True))


@dataclass(frozen=True)
class Block:
    """One generated block of a page as it stands and as its JSON gives it."""

    page: Path
    kind: str
    source: str
    written: str
    generated: str


def blocks(page: Path, root: Path) -> list[Block]:
    """The generated blocks of ``page``, each with its text and its JSON's table."""
    return [
        Block(
            page,
            m["kind"],
            m["source"],
            m["body"],
            _indented(render(m["kind"], root / m["source"]), m["indent"]),
        )
        for m in BLOCK.finditer(page.read_text())
    ]


def pages(root: Path) -> list[Path]:
    """The markdown pages of ``PAGES`` under ``root``, in a fixed order."""
    found: list[Path] = []
    for entry in PAGES:
        path = root / entry
        found.extend(sorted(path.rglob("*.md")) if path.is_dir() else [path])
    return [p for p in found if p.is_file()]


def stale(root: Path) -> list[Block]:
    """The blocks, over every page, whose text is not what their JSON gives."""
    return [b for page in pages(root) for b in blocks(page, root) if b.written != b.generated]


def regenerate_pages(root: Path) -> list[Path]:
    """Rewrite every page whose generated blocks are stale; return the pages rewritten."""
    changed = []
    for page in pages(root):
        text = page.read_text()
        new = regenerate(text, root)
        if new != text:
            page.write_text(new)
            changed.append(page)
    return changed
