"""``samara library list | import | build | add | push``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import typer

from cli.apps import library_app
from cli.output import command_errors, emit, settings
from shared.errors import InvalidInput, NotFound


def _describe(lib: Any, with_keys: bool) -> dict[str, Any]:
    info: dict[str, Any] = {
        "name": lib.name,
        "path": str(lib.path) if lib.path else None,
        "vertices": lib.template.n_vertices,
        "faces": lib.template.n_faces,
        "seeds": len(lib.keys),
    }
    if with_keys:
        info["keys"] = lib.keys
        info["species"] = lib.species
    return info


@library_app.command("list")
def list_libraries(
    library: str | None = typer.Option(None, "--library", help="show one library's seeds"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The built-in library and those found in the configured library folders."""
    with command_errors():
        from shared.shapes.library import BUILTIN_NAME, MOMENTA_FILE, load_library

        dirs = settings().library_dirs
        if library is not None:
            lib = load_library(library, dirs)
            info = _describe(lib, with_keys=True)
            human = "\n".join(
                [f"{info['name']}: {info['seeds']} seeds on {info['vertices']} vertices"]
                + [f"  {k}  {lib.species.get(k, '')}" for k in lib.keys]
            )
            emit(info, as_json, human=human)
            return
        found = [_describe(load_library(BUILTIN_NAME), with_keys=False)]
        for base in dirs:
            if not Path(base).is_dir():
                continue
            for folder in sorted(Path(base).iterdir()):
                if (folder / MOMENTA_FILE).is_file():
                    found.append(_describe(load_library(folder), with_keys=False))
        human = "\n".join(
            f"{d['name']:<16} {d['seeds']:>4} seeds  {d['vertices']:>6} vertices  {d['path']}"
            for d in found
        )
        emit({"libraries": found}, as_json, human=human)


@library_app.command("import")
def import_library(
    sources: list[Path] = typer.Argument(..., help="release .pt files or folders of them"),
    template: Path = typer.Option(..., "--template", help="the release's template mesh"),
    out: Path = typer.Option(..., "--out", help="library folder to write"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Convert the paper's release (.pt tensors, loaded weights-only) into a library."""
    with command_errors():
        from shared.shapes.mesh_io import load_mesh
        from shared.shapes.release import import_release

        lib = import_release(sources, load_mesh(template), out)
        info = _describe(lib, with_keys=True)
        emit(info, as_json, human=f"wrote {out}: {len(lib.keys)} seeds ({', '.join(lib.keys)})")


def _build_folder(out: Path | None, replace_builtin: bool, builtin: Path) -> Path:
    """Where ``library build`` writes: ``out``, or the shipped library only when asked."""
    if replace_builtin:
        if out is not None and out.resolve() != builtin.resolve():
            raise InvalidInput("give either --out DIR or --replace-builtin, not both")
        return builtin
    if out is None:
        raise InvalidInput(
            "give --out DIR for the new library (or --replace-builtin to overwrite the shipped one)"
        )
    if out.resolve() == builtin.resolve():
        raise InvalidInput(
            f"{out} is the library shipped with samara; pass --replace-builtin to overwrite it"
        )
    return out


@library_app.command("build")
def build_library(
    out: Path | None = typer.Option(None, "--out", help="library folder to write"),
    replace_builtin: bool = typer.Option(
        False, "--replace-builtin", help="overwrite the library shipped with samara instead"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Build the built-in library (Log* of the procedural targets) into --out DIR."""
    with command_errors():
        from cli.output import objective_progress, progress
        from shared.shapes.builtin_build import build_builtin_library
        from shared.shapes.library import BUILTIN_DIR

        folder = _build_folder(out, replace_builtin, BUILTIN_DIR)
        bars: list[Any] = []

        def on_target(name: str, index: int, count: int) -> Any:
            while bars:
                bars.pop().__exit__(None, None, None)
            bar = progress(f"[{index + 1}/{count}] {name}")
            bars.append(bar)
            return objective_progress(bar.__enter__())

        try:
            results = build_builtin_library(folder, on_target=on_target)
        finally:
            while bars:
                bars.pop().__exit__(None, None, None)
        fits = {
            name: {
                "seconds": r.seconds,
                "iterations": r.iterations,
                "data_term": r.data_term,
                "mean_distance": r.mean_distance,
                "kinetic_energy": r.kinetic_energy,
            }
            for name, r in results.items()
        }
        human = "\n".join(
            f"{n:<14} {f['seconds']:7.1f} s  {f['iterations']:4d} it  "
            f"data {f['data_term']:.4f}  mean distance {f['mean_distance']:.4f}"
            for n, f in fits.items()
        )
        emit({"out": str(folder), "fits": fits}, as_json, human=f"wrote {folder}\n{human}")


ADD_MAX_DISTANCE = 0.02
"""``library add`` refuses a fit farther than this from its scan (mean surface distance over
the scan's diagonal) unless ``--force``: Log*'s protocol fits every target within it."""


@library_app.command("add")
def add_to_library(
    scan: Path = typer.Argument(..., help="the scan's mesh (.ply .obj .stl .glb .off)"),
    library: Path = typer.Option(..., "--library", help="your own copy of a library (a folder)"),
    key: str = typer.Option(..., "--key", help="the new seed's key"),
    species: str | None = typer.Option(None, "--species", help="its species (default: the key)"),
    max_distance: float = typer.Option(
        ADD_MAX_DISTANCE, "--max-distance", help="refuse a fit farther than this (relative)"
    ),
    force: bool = typer.Option(False, "--force", help="add the seed even past --max-distance"),
    png: Path | None = typer.Option(None, "--png", help="figure of the fit over the scan"),
    backend: str = typer.Option("auto", "--backend", help="auto, native, keops, torch"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Fit a scan by Log* and add it to a library as seed KEY (momentum, species, distance).

    The library must be a folder of your own (never the shipped or shared one); the fit
    starts from that library's nearest blend. A fit farther than --max-distance from the
    scan is refused (nothing written) unless --force.
    """
    with command_errors():
        from cli.shape import fit_payload, run_fit
        from shared.config import DEFAULT_NATURAL_LIBRARY
        from shared.shapes.library import add_seed, check_addable, load_library
        from shared.shapes.mesh_io import load_mesh

        if not np.isfinite(max_distance) or max_distance <= 0:
            raise InvalidInput(f"--max-distance must be a positive number, got {max_distance}")
        lib = load_library(library)
        # the refusals that need no fit come before it: a protected folder, a bad or taken key
        # the shared natural library (its folder of libraries) is never written to
        shared_libraries = [DEFAULT_NATURAL_LIBRARY.parent]
        check_addable(lib, key, species or key, shared_libraries)
        goal = load_mesh(scan)
        result, report = run_fit(lib.template, goal, dict(lib.momenta), 1e4, backend, str(scan))
        if png is not None:
            from shared.shapes.fit_figure import render_fit_png

            render_fit_png(result.shape, goal, png)
        payload = {"library": str(library), "key": key, **fit_payload(result, report)}
        if result.relative_distance > max_distance and not force:
            emit({**payload, "added": False}, as_json)
            raise InvalidInput(
                f"the fit lies {100 * result.relative_distance:.2f} % of the scan's diagonal "
                f"from it, beyond --max-distance {100 * max_distance:.2f} %: not added "
                "(--force adds it anyway)"
            )
        add_seed(
            lib,
            key,
            result.momentum,
            species or key,
            result.relative_distance,
            str(scan),
            shared_libraries,
        )
        emit({**payload, "added": True, "species": species or key}, as_json)


PUSH_TIMEOUT_S = 300.0
"""A push sends megabytes, and the server checks the library before it answers."""


@library_app.command("push")
def push_library(
    folder: Path = typer.Argument(..., help="the library folder (template.ply, momenta.npz)"),
    api: str = typer.Option(..., "--api", help="base URL of a samara server"),
    token: str = typer.Option(..., "--token", envvar="SAMARA_TOKEN", help="API token"),
    name: str | None = typer.Option(None, "--name", help="its label (default: the folder's name)"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Register a library with a server by content; a task then names it by the printed
    `library` (sha256:...), and the server's workers fetch it from there. A library the
    server has already is not sent twice."""
    with command_errors():
        from cli.service import api_request
        from shared.shapes.archive import digest_of, pack_library
        from shared.shapes.library import load_library

        library = load_library(folder)  # refused here, before anything is sent
        archive = pack_library(folder)
        digest = digest_of(archive)
        label = name or folder.resolve().name
        url = f"{api.rstrip('/')}/api/v1/libraries/{digest}"
        try:
            answer = api_request("GET", url, token)  # registered already: nothing to send
        except NotFound:
            answer = api_request(
                "PUT", url, token, content=archive, params={"name": label}, timeout_s=PUSH_TIMEOUT_S
            )
        state = "stored" if answer["stored"] else "registered already"
        human = (
            f"{answer['library']} ({label}: {len(library.keys)} seeds, {len(archive)} bytes): "
            f"{state}\nname it in a task as  library: {answer['library']}"
        )
        emit(answer, as_json, human=human)
