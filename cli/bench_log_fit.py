"""``samara bench log-fit``: parses, runs :mod:`services.bench.log_fit`, prints."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from cli.apps import bench_app
from cli.output import command_errors, emit, note, settings


@bench_app.command("log-fit")
def bench_log_fit(
    library: str = typer.Option("natural5000", "--library", help="a library name or folder"),
    targets: str | None = typer.Option(
        None, "--targets", help="only these targets: seed120,random3 (default: every one)"
    ),
    out: Path | None = typer.Option(None, "--out", help="also write the report here (JSON)"),
    merge: bool = typer.Option(
        False, "--merge", help="put these targets into the report already at --out"
    ),
    markdown: Path | None = typer.Option(
        None, "--markdown", help="also write the docs page of the (merged) report here"
    ),
    render_only: str | None = typer.Option(
        None, "--from", help="fit nothing: merge these saved reports (a,b) into --out/--markdown"
    ),
    backend: str = typer.Option("auto", "--backend", help="auto, native, keops, torch"),
    workers: int = typer.Option(
        1, "--workers", help="fit in this many processes of one thread each, as a pool would"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Log*'s protocol: one seed of every species (its species withheld), five random
    shapes of the library's energy (two remeshed); each target's distance and time."""
    with command_errors():
        from services.bench.log_fit import log_fit_benchmark, markdown_page, merge_reports
        from shared.errors import InvalidInput
        from shared.shapes.library import load_library

        command = "samara bench log-fit " + " ".join(sys.argv[3:])
        if render_only is not None:
            if markdown is None and out is None:
                raise InvalidInput("--from needs --out or --markdown: what to write")
            paths = [Path(p.strip()) for p in render_only.split(",") if p.strip()]
            for path in paths:
                if not path.is_file():
                    raise InvalidInput(f"--from: {path}: no such report")
            reports = [json.loads(path.read_text()) for path in paths]
            report = reports[0]
            for other in reports[1:]:
                report = merge_reports(report, other)
            from shared.shapes.log_protocol import protocol_names

            report["protocol"] = protocol_names(load_library(library, settings().library_dirs))
            report["command"] = "; ".join(r.get("command", "") for r in reports) + f"; {command}"
            if out is not None:
                out.write_text(json.dumps(report, indent=1) + "\n")
            if markdown is not None:
                markdown.write_text(markdown_page(report, report["command"]))
            emit({"out": str(out), "markdown": str(markdown), **report["summary"]}, as_json)
            return
        if merge and (out is None or not out.is_file()):
            raise InvalidInput("--merge needs --out naming a report that exists")
        lib = load_library(library, settings().library_dirs)
        names = [t.strip() for t in targets.split(",") if t.strip()] if targets else None
        report = log_fit_benchmark(
            lib,
            names,
            backend,
            on_target=lambda n, i, k: note(
                f"[{i + 1}/{k}] {'fitting' if workers == 1 else 'fitted'} {n}"
            ),
            workers=workers,
        )
        report["command"] = command
        if merge and out is not None:
            old = json.loads(out.read_text())
            report = merge_reports(old, report)
            report["command"] = "; ".join(filter(None, [old.get("command"), command]))
        if out is not None:
            out.write_text(json.dumps(report, indent=1) + "\n")
        if markdown is not None:
            markdown.write_text(markdown_page(report, report["command"]))
        s = report["summary"]
        human = "\n".join(
            [
                f"{r['name']:<10} {r['kind']:<9} {100 * r['relative_distance']:6.2f} %  "
                f"{r['seconds']:6.1f} s"
                for r in report["targets"]
            ]
            + [
                f"median {100 * s['median_relative_distance']:.2f} %, worst "
                f"{100 * s['max_relative_distance']:.2f} %, slowest {s['max_seconds']:.1f} s"
            ]
        )
        emit(report, as_json, human=human)
