"""What a paper study's flights took, from its store (``study.db`` in a study folder): per
study the flights done (the design task's and the evaluation's re-flights), the median and
quartiles of each flight's wall seconds on its worker (the job, and its Exp* and simulation
parts, as the worker times them: ``timings`` of each sample), their sum, and the span from the
first flight's start to the last one's end. One JSON object:

    .venv/bin/python docs/data/paper/flight_times.py NAME=STUDY_DIR ... > flight_times.json

A flight's wall time is what it took at the load its machine had then; the JSON says only
what the store holds, so the command that ran each study and its machine are stated where
the figures are used (docs/results.md).
"""

from __future__ import annotations

import json
import sqlite3
import sys
from pathlib import Path
from typing import Any

import numpy as np

PARTS = ("job", "shoot", "simulate")


def _summary(rows: list[dict[str, float]]) -> dict[str, Any]:
    out: dict[str, Any] = {"flights": len(rows)}
    for part in PARTS:
        x = np.array([r[part] for r in rows if part in r], float)
        if x.size:
            q1, med, q3 = np.percentile(x, [25, 50, 75])
            out[part] = {"median_s": med, "q1_s": q1, "q3_s": q3, "sum_s": float(x.sum())}
    return out


def study(folder: Path) -> dict[str, Any]:
    with sqlite3.connect(f"file:{folder / 'study.db'}?mode=ro", uri=True) as con:
        rows = con.execute(
            "SELECT task_id IS NOT NULL, timings, started_at, finished_at FROM samples "
            "WHERE status = 'done' AND timings IS NOT NULL"
        ).fetchall()
    task = [json.loads(t) for is_task, t, _, _ in rows if is_task]
    reflights = [json.loads(t) for is_task, t, _, _ in rows if not is_task]
    return {
        "task": _summary(task),
        "reflights": _summary(reflights),
        "span_s": max(r[3] for r in rows) - min(r[2] for r in rows) if rows else None,
    }


def main(args: list[str]) -> None:
    out = {name: study(Path(path)) for name, path in (a.split("=", 1) for a in args)}
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main(sys.argv[1:])
