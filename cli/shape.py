"""``samara shape shoot`` (Exp*) and ``samara shape fit`` (Log*)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import typer

from cli.apps import shape_app
from cli.output import command_errors, emit, note, objective_progress, progress, settings
from shared.errors import InvalidInput
from shared.schemas import WeightMode

EXIT_INVALID_SHAPE = 3
"""Exit status of ``shape shoot`` when the shape it wrote is not valid (it meets itself, or
has degenerate or non-manifold elements): the mesh and the JSON are still written."""


def load_raw_momentum(path: Path, n_vertices: int) -> np.ndarray:
    """An (N, 3) float momentum from a ``.npy`` file (never unpickled), checked."""
    from shared.shapes.library import check_momentum

    if not path.is_file():
        raise InvalidInput(f"{path}: no such momentum file")
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InvalidInput(f"{path}: not a readable .npy array ({exc})") from None
    if not isinstance(array, np.ndarray):
        raise InvalidInput(f"{path}: expected a single .npy array, not an archive")
    return check_momentum(array, n_vertices, str(path))


def _quality(mesh: Any) -> dict[str, Any]:
    from shared.shapes.quality import quality_report

    return quality_report(mesh).to_dict()


@shape_app.command("shoot")
def shoot(
    out: Path = typer.Option(..., "--out", help="mesh to write (.ply .obj .glb .stl)"),
    library: str | None = typer.Option(None, "--library", help="builtin, a name, or a folder"),
    weights: str | None = typer.Option(None, "--weights", help="seed00=0.5,seed40=0.5"),
    mode: WeightMode = typer.Option(WeightMode.arbitrary, "--mode", help="weight mode"),
    template: Path | None = typer.Option(None, "--template", help="template mesh (raw mode)"),
    momentum: Path | None = typer.Option(None, "--momentum", help="(N, 3) .npy (raw mode)"),
    png: Path | None = typer.Option(None, "--png", help="also render a PNG here"),
    backend: str = typer.Option("auto", "--backend", help="auto, native, keops, torch"),
    no_unfold: bool = typer.Option(
        False, "--no-unfold", help="keep the template's own mesh (no refinement of folds)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Exp*: shoot a weighted blend of library seeds, or a raw momentum on a template.

    The shot mesh is refined where it meets itself (unless --no-unfold); a shape still
    invalid after that is written and reported, and the command exits with status 3.
    """
    with command_errors():
        from shared.shapes.mesh_io import load_mesh, save_mesh
        from shared.shapes.seed import UNFOLD, shoot_momentum

        if (template is None) != (momentum is None):
            raise InvalidInput("raw mode needs both --template and --momentum")
        if template is not None and momentum is not None:
            if weights is not None or library is not None:
                raise InvalidInput("give either --library/--weights or --template/--momentum")
            base = load_mesh(template)
            p = load_raw_momentum(momentum, base.n_vertices)
            source: dict[str, Any] = {"template": str(template), "momentum": str(momentum)}
        else:
            from shared.shapes.library import load_library
            from shared.shapes.weights import combine_momenta, parse_weights

            if weights is None:
                raise InvalidInput("give --weights key=w,... (with --library) or --momentum")
            lib = load_library(library or "builtin", settings().library_dirs)
            w = parse_weights(weights, mode)
            base, p = lib.template, combine_momenta(lib, w)
            source = {"library": lib.name, "weights": w.coefficients(), "mode": w.mode.value}
        start = time.perf_counter()
        shape = shoot_momentum(base, p, backend=backend, unfolding=None if no_unfold else UNFOLD)
        seconds = time.perf_counter() - start
        save_mesh(shape.mesh, out)
        if png is not None:
            from shared.shapes.render import render_png

            render_png(shape.mesh, png, nut=shape.nut)
        quality = _quality(shape.mesh)
        payload = {
            **source,
            "out": str(out),
            "png": str(png) if png else None,
            "seconds": seconds,
            "vertices": shape.mesh.n_vertices,
            "faces": shape.mesh.n_faces,
            "template_faces": base.n_faces,
            "refinement_rounds": shape.refinement_rounds,
            "nut": shape.nut.tolist(),
            "self_intersections": quality["self_intersections"],
            "valid": quality["valid"],
            "quality": quality,
        }
        emit(payload, as_json, human=_shoot_summary(payload))
    if not quality["valid"]:
        typer.echo(
            f"warning: the shape is not valid ({quality['self_intersections']} pairs of faces "
            f"meet, {quality['degenerate_faces']} degenerate faces, "
            f"{quality['nonmanifold_edges']} non-manifold edges); a task would record it "
            "as infeasible",
            err=True,
        )
        raise typer.Exit(EXIT_INVALID_SHAPE)


def _shoot_summary(payload: dict[str, Any]) -> str:
    lines = [
        f"wrote {payload['out']}" + (f" and {payload['png']}" if payload["png"] else ""),
        f"Exp*: {payload['seconds']:.3f} s, {payload['vertices']} vertices, "
        f"{payload['faces']} faces ({payload['refinement_rounds']} rounds of refinement)",
        f"self-intersections: {payload['self_intersections']}",
        f"nut at {np.round(payload['nut'], 4).tolist()}",
    ]
    return "\n".join(lines)


LIBRARY_AUTO = "auto"
"""``shape fit --library`` default: the template's own folder, when it holds a library."""

LIBRARY_NONE = "none"
"""``shape fit --library none``: start Log* from zero momentum."""


def fit_library(
    reference: str,
    template_path: Path,
    n_vertices: int,
    withhold: str | None,
    withhold_species: str | None = None,
) -> dict[str, np.ndarray] | None:
    """The momenta ``shape fit`` starts its blend from (None: from zero), less ``withhold``
    and every seed of ``withhold_species`` (by the library's species.csv)."""
    from shared.shapes.library import MOMENTA_FILE, load_library
    from shared.shapes.log_protocol import species_members

    if reference == LIBRARY_NONE:
        if withhold or withhold_species:
            raise InvalidInput("--withhold needs a library to withhold seeds from")
        return None
    if reference == LIBRARY_AUTO:
        folder = template_path.resolve().parent
        if not (folder / MOMENTA_FILE).is_file():
            if withhold or withhold_species:
                raise InvalidInput(f"--withhold: {folder} holds no library")
            return None
        lib = load_library(folder)
    else:
        lib = load_library(reference, settings().library_dirs)
    if lib.template.n_vertices != n_vertices:
        raise InvalidInput(
            f"library {lib.name!r} is on a {lib.template.n_vertices}-vertex template, "
            f"the fit's template has {n_vertices}"
        )
    momenta = dict(lib.momenta)
    for key in filter(None, (k.strip() for k in (withhold or "").split(","))):
        lib.momentum(key)  # UnknownKey for a seed the library lacks
        momenta.pop(key, None)
    if withhold_species is not None:
        for key in species_members(lib, withhold_species.strip()):
            momenta.pop(key, None)
    if not momenta:
        raise InvalidInput("--withhold leaves no seed in the library")
    return momenta


def run_fit(
    base: Any,
    goal: Any,
    momenta: dict[str, np.ndarray] | None,
    data_weight: float,
    backend: str,
    target_name: str,
) -> tuple[Any, Any]:
    """Check the target, then Log* with a progress bar: (FitResult, TargetReport).

    Warnings about the target (holes, components, scale) go to stderr before the fit.
    """
    from dataclasses import replace

    from shared.shapes.fit_settings import UNSEEN
    from shared.shapes.fit_target import check_fit_target
    from shared.shapes.fitting import fit_momentum

    if not np.isfinite(data_weight) or data_weight <= 0:
        raise InvalidInput(f"--data-weight must be a positive number, got {data_weight}")
    report = check_fit_target(goal, base, target_name)
    for warning in report.warnings:
        note(f"warning: {warning}")
    with progress("Log*") as update:
        result = fit_momentum(
            base,
            goal,
            replace(UNSEEN, data_weight=data_weight, backend=backend),
            library=momenta,
            progress=objective_progress(update),
        )
    return result, report


def fit_payload(result: Any, report: Any) -> dict[str, Any]:
    """The JSON of a fit: distances, time, the blend it started from, each stage."""
    from dataclasses import asdict

    return {
        "seconds": result.seconds,
        "cpu_seconds": result.cpu_seconds,
        "iterations": result.iterations,
        "data_term": result.data_term,
        "mean_distance": result.mean_distance,
        "relative_distance": result.relative_distance,
        "kinetic_energy": result.kinetic_energy,
        "vertices": result.shape.n_vertices,
        "blend": result.blend,
        "stages": [asdict(s) for s in result.stages],
        "target_warnings": report.warnings,
    }


@shape_app.command("fit")
def fit(
    template: Path = typer.Option(..., "--template", help="template mesh"),
    target: Path = typer.Option(..., "--target", help="target mesh (.ply .obj .stl .glb .off)"),
    out: Path | None = typer.Option(None, "--out", help="momentum to write (.npy, (N, 3) float32)"),
    shape_out: Path | None = typer.Option(None, "--shape", help="also write the fitted shape"),
    library: str = typer.Option(
        LIBRARY_AUTO,
        "--library",
        help="seeds to start from (their nearest blend): auto (the template's folder), "
        "none (zero momentum), a name or a folder",
    ),
    withhold: str | None = typer.Option(
        None, "--withhold", help="seed keys left out of the library: seed71,seed72"
    ),
    withhold_species: str | None = typer.Option(
        None, "--withhold-species", help="leave out every seed of this species (species.csv)"
    ),
    png: Path | None = typer.Option(
        None, "--png", help="figure: the fitted shape over the target, coloured by distance"
    ),
    data_weight: float = typer.Option(1e4, "--data-weight", help="λ of the varifold term"),
    backend: str = typer.Option("auto", "--backend", help="auto, native, keops, torch"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Log*: fit the momentum whose Exp* of the template matches the target.

    The fit starts from the blend of library seeds nearest the target (by default the
    library in the template's folder, if there is one), then fits the momentum coarse to
    fine, in the data term's width and in the control points that carry it, each stage
    running while the distance still falls. ``relative_distance`` is the mean distance
    between the fitted shape and the target (both ways) over the target's bounding-box
    diagonal; ``stages`` gives each stage's distance, iterations and time.
    """
    with command_errors():
        from shared.shapes.mesh_io import load_mesh, save_mesh

        base, goal = load_mesh(template), load_mesh(target)
        momenta = fit_library(library, template, base.n_vertices, withhold, withhold_species)
        result, report = run_fit(base, goal, momenta, data_weight, backend, str(target))
        if out is not None:
            np.save(out, result.momentum)
        if shape_out is not None:
            save_mesh(result.shape, shape_out)
        if png is not None:
            from shared.shapes.fit_figure import render_fit_png

            render_fit_png(result.shape, goal, png)
        payload = {
            "out": None if out is None else str(out),
            "png": None if png is None else str(png),
            **fit_payload(result, report),
        }
        emit(payload, as_json)
