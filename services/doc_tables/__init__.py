"""The docs' tables, generated from the committed JSON they report.

A table in a markdown page sits between two marker comments that name its kind and its
source, a path from the repository root::

    <!-- table: paper-evaluation docs/results/spin-9.2.json -->
    | design | ... |
    <!-- end table -->

The source is what the kind's ``read`` loads: one JSON file (most kinds), a folder of
records (``peer``), or an index that names other committed files, loaded with them
(``paper-overview``: the studies' ``study.json`` and the experiments' task files).
``regenerate`` rewrites every such block from its source; ``stale`` lists the blocks whose
text differs from what their source gives (``samara report docs --check``, and a
default-suite test). Call order: ``render`` (one table) ← ``regenerate`` (one page) ←
``regenerate_pages`` (a tree). A renderer reads only what its kind loaded: no number in a
generated table comes from anywhere else. The kinds live beside this module: the paper
studies' in :mod:`.paper`, the other studies' in :mod:`.studies`, the peer check's in
:mod:`services.peer`; every cell is written by :mod:`.cells`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services import peer
from services.doc_tables.paper import (
    paper_comparison,
    paper_evaluation,
    paper_overview,
    paper_validation,
    read_overview,
)
from services.doc_tables.studies import (
    convergence_counts,
    convergence_study,
    divergence_summary,
    divergence_sweep,
    fidelity_study,
    lbm_bench,
    mass_model_anatomy,
    optimiser_comparison,
    taylor_green_decay,
    vein_sweep,
)
from shared.errors import InvalidInput

BLOCK = re.compile(
    r"^(?P<indent>[ \t]*)(?P<open><!-- table: (?P<kind>[a-z-]+) (?P<source>\S+) -->\n)"
    r"(?P<body>.*?)"
    r"^(?P=indent)(?P<close><!-- end table -->)",
    re.DOTALL | re.MULTILINE,
)
"""A generated block: its opening marker (kind, source path), the table, the closing marker,
all at one indent (a table inside a list item is indented with it)."""

PAGES = ("README.md", "docs")
"""Where ``regenerate_pages`` looks for markdown (files, or folders searched recursively)."""


def read_json(source: Path, root: Path) -> Any:
    """One JSON file: the source of most kinds (``root`` is not needed)."""
    return json.loads(source.read_text())


def read_json_lines(source: Path, root: Path) -> Any:
    """A file of one JSON object a line (a benchmark's invocations)."""
    return [json.loads(line) for line in source.read_text().splitlines() if line.strip()]


def _read_peer_folder(source: Path, root: Path) -> Any:
    return peer.load_peer_folder(source)


@dataclass(frozen=True)
class TableKind:
    """One kind of generated table: what it is made from and how."""

    name: str
    source: str
    render: Callable[[Any], str]
    read: Callable[[Path, Path], Any] = read_json
    """``read(source, root)``: what the marker's path holds, as :attr:`render` takes it, with
    any file it names (a path from ``root``, the repository's root) loaded into it. OSError
    or ValueError where something cannot be read."""


TABLE_KINDS: dict[str, TableKind] = {
    k.name: k
    for k in (
        TableKind("paper-evaluation", "a paper study's study.json", paper_evaluation),
        TableKind("paper-validation", "a paper study's study.json", paper_validation),
        TableKind("paper-comparison", "a paper study's study.json", paper_comparison),
        TableKind(
            "paper-overview",
            "an index of the paper studies' study.json and task files",
            paper_overview,
            read=read_overview,
        ),
        TableKind("optimizers", "samara study optimizers' report", optimiser_comparison),
        TableKind("fidelity", "samara study fidelity's summary.json", fidelity_study),
        TableKind("divergence-sweep", "docs/data/divergence/collect.py's JSON", divergence_sweep),
        TableKind(
            "divergence-summary", "docs/data/divergence/collect.py's JSON", divergence_summary
        ),
        TableKind("convergence", "docs/data/convergence/collect.py's JSON", convergence_study),
        TableKind(
            "convergence-counts", "docs/data/convergence/collect.py's JSON", convergence_counts
        ),
        TableKind(
            "lbm-bench",
            "docs/data/performance/bench.sh's JSON lines",
            lbm_bench,
            read=read_json_lines,
        ),
        TableKind("vein-sweep", "docs/data/autorotation/vein.py's JSON", vein_sweep),
        TableKind(
            "mass-model-anatomy", "docs/data/mass-models/anatomy.py's JSON", mass_model_anatomy
        ),
        TableKind(
            "taylor-green-decay", "docs/data/mass-models/viscosity.py's JSON", taylor_green_decay
        ),
        TableKind(
            "peer",
            "tools/peer/run.py's folder of flight records",
            peer.peer_tables,
            read=_read_peer_folder,
        ),
    )
}
"""The registry of table kinds a marker may name."""


# -- the pages --------------------------------------------------------------------------


def render(kind: str, source: Path, root: Path) -> str:
    """The table of ``kind`` from ``source`` (its JSON file, folder or index; a path from
    ``root``, the repository's root, or an absolute one). InvalidInput for an unknown kind,
    a missing or unreadable source or file it names."""
    if kind not in TABLE_KINDS:
        raise InvalidInput(f"unknown table kind {kind!r}; known: {', '.join(TABLE_KINDS)}")
    path = root / source
    try:
        data = TABLE_KINDS[kind].read(path, root)
    except (OSError, ValueError) as exc:
        raise InvalidInput(f"table {kind!r}: cannot read {path}: {exc}") from exc
    return TABLE_KINDS[kind].render(data)


def _generated(match: re.Match[str], root: Path) -> str:
    """A block's table as its source gives it, at the block's indent."""
    table = render(match["kind"], Path(match["source"]), root)
    return "".join(match["indent"] + line for line in table.splitlines(keepends=True))


def regenerate(text: str, root: Path) -> str:
    """``text`` (a markdown page) with every generated block rebuilt from its source."""

    def rebuilt(match: re.Match[str]) -> str:
        table = _generated(match, root)
        return match["indent"] + match["open"] + table + match["indent"] + match["close"]

    return BLOCK.sub(rebuilt, text)


@dataclass(frozen=True)
class Block:
    """One generated block of a page as it stands and as its source gives it."""

    page: Path
    kind: str
    source: str
    written: str
    generated: str


def blocks(page: Path, root: Path) -> list[Block]:
    """The generated blocks of ``page``, each with its text and its source's table."""
    return [
        Block(page, m["kind"], m["source"], m["body"], _generated(m, root))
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
    """The blocks, over every page, whose text is not what their source gives."""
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
