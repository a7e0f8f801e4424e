"""``samara simulate`` (one flight), ``samara bench lbm`` and ``samara study fidelity``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import typer

from cli.apps import app, bench_app, study_app
from cli.output import command_errors, emit, progress, settings
from shared.errors import InvalidInput
from shared.nesting import flown_cells
from shared.schemas import WeightMode

if TYPE_CHECKING:
    from shared.schemas import Arch
    from shared.sim.backends import Kernels
    from shared.sim.rigid import MassModel


VEIN_HELP = "+x or -x: give a wing laid along y a leading-edge vein on that edge"
"""Help of ``--vein`` (see ``SimulationSpec.vein_fraction``, docs/studies/autorotation.md)."""

DEFAULT_VEIN_FRACTION = 0.3
"""Vein share of ``--vein`` without ``--vein-fraction``: the built-in wing's fastest steady spin
(docs/studies/autorotation.md)."""

KERNELS_HELP = "the simulator backend: auto, native (C, CPU) or taichi (default: the settings')"
"""Help of ``--kernels`` (``shared.sim.backends``; ``Settings.kernels``, auto by default)."""

MASS_MODEL_HELP = "how the mass is spread: shell, paper, natural or prototype (default: the spec's)"
"""Help of ``--mass-model`` (``shared.sim.masses``)."""

PROTOTYPE_HELP = "a JSON file of a built prototype's masses (SimulationSpec.prototype)"
"""Help of ``--prototype``: it implies ``--mass-model prototype``."""


def mass_fields(mass: str | None, prototype: Path | None) -> dict[str, Any]:
    """The SimulationSpec fields of ``--mass-model`` and ``--prototype`` (the file read here;
    the spec checks its fields and that it goes with the prototype model)."""
    import json

    fields: dict[str, Any] = {} if mass is None else {"mass_model": mass}
    if prototype is not None:
        try:
            fields["prototype"] = json.loads(prototype.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InvalidInput(f"--prototype {prototype}: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise InvalidInput(f"--prototype {prototype} is not valid JSON: {exc}") from None
        fields.setdefault("mass_model", "prototype")
    return fields


REFINE_HELP = "run the same flight on a lattice K times finer in space and time (K ≥ 1: 1.5, 2)"
"""Help of ``--refine``: --grid, --steps and --every count cells and steps at the default
resolution; the run uses K times as many."""

POSITIVITY_HELP = (
    "limit the stress where a distribution would go negative (docs/studies/mass-models.md)"
)
"""Help of ``--positivity`` (``SimulationSpec.positivity``)."""

WALL_HELP = "the wall rule on cut links: regularised (default) or bounce_back (docs/fidelity.md §1)"
"""Help of ``--wall`` (``SimulationSpec.wall``)."""

SIMULATE_LEVELS_HELP = (
    "nested lattice levels, each halving the spacing and time step over a cube about the seed, "
    "which lives on the finest (docs/studies/refinement.md)"
)
"""Help of ``samara simulate --levels`` (``SimulationSpec.levels``)."""

LEVEL_CELLS_HELP = (
    "nodes of its parent each finer level covers an edge, even: one number for every finer "
    "level or one a finer level, coarsest first (34,42); default: half the grid; fit: the "
    "finest the fewest that hold each seed, each coarser the fewest that hold its child "
    "(docs/studies/refinement.md §1.1, §3.3)"
)
"""Help of ``--level-cells`` (``SimulationSpec.level_cells``)."""

FIDELITY_HELP = (
    "a named lattice: optimise (the spec's own), validate (1.5× finer), nested2 or nested3 "
    "(one or two finer levels about the seed)"
)
"""Help of ``--fidelity`` (``shared.sim.fidelities``)."""


def parse_level_cells(text: str | None) -> int | tuple[int, ...] | str | None:
    """``--level-cells``: a whole number (every finer level), whole numbers joined by commas
    (one a finer level, coarsest first), ``fit`` or nothing (``SimulationSpec.level_cells``
    validates the numbers)."""
    if text is None or text.strip().lower() == "fit":
        return None if text is None else "fit"
    try:
        cells = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise InvalidInput(
            f"--level-cells takes an even number or fit, or even numbers joined by commas (one "
            f"a finer level, coarsest first), got {text!r}"
        ) from None
    return cells[0] if len(cells) == 1 and "," not in text else cells


def at_fidelity(spec: Any, refine: float, fidelity: str | None, limits: Any) -> Any:
    """``spec`` (a SimulationSpec) on the lattice of ``--refine`` or ``--fidelity`` (one of
    them, not both)."""
    if fidelity is None:
        return spec.refined(refine, limits)
    from shared.sim.fidelities import get_fidelity

    if refine != 1:
        raise InvalidInput("give --refine or --fidelity, not both")
    return get_fidelity(fidelity).apply(spec, limits)


def parse_vector(text: str | None, option: str) -> tuple[float, float, float]:
    """``"a,b,c"`` → three finite floats, or InvalidInput naming the option."""
    if text is None:
        return (0.0, 0.0, 0.0)
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InvalidInput(f"{option} must be three numbers like 0,0,1; got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InvalidInput(f"{option} must be three finite numbers like 0,0,1; got {text!r}")
    return values[0], values[1], values[2]


def _seed_shape(
    library: str | None, weights: str | None, mode: WeightMode, mesh: Path | None
) -> tuple[Any, np.ndarray, dict[str, Any]]:
    if (mesh is None) == (weights is None):
        raise InvalidInput("give either --library/--weights or --mesh")
    if mesh is not None:
        from shared.shapes.mesh_io import load_mesh

        if library is not None:
            raise InvalidInput("--library goes with --weights, not with --mesh")
        # a bare mesh: its nut is the template origin, as for a shot seed
        return load_mesh(mesh), np.zeros(3), {"mesh": str(mesh)}
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.shapes.weights import parse_weights

    lib = load_library(library or "builtin", settings().library_dirs)
    w = parse_weights(weights or "", mode)
    seed = shoot_seed(lib, w)
    return (
        seed.mesh,
        seed.nut,
        {"library": lib.name, "weights": w.coefficients(), "mode": w.mode.value},
    )


@app.command("simulate")
def simulate_command(
    out: Path = typer.Option(..., "--out", help="trajectory to write (.npz)"),
    library: str | None = typer.Option(None, "--library", help="builtin, a name, or a folder"),
    weights: str | None = typer.Option(None, "--weights", help="seed70=1 or seed00=0.5,..."),
    mode: WeightMode = typer.Option(WeightMode.arbitrary, "--mode", help="weight mode"),
    mesh: Path | None = typer.Option(None, "--mesh", help="a seed mesh file instead"),
    steps: int = typer.Option(10_000, "--steps", help="lattice steps (1e-4 s each)"),
    grid: int = typer.Option(41, "--grid", help="lattice edge in cells"),
    levels: int = typer.Option(1, "--levels", help=SIMULATE_LEVELS_HELP),
    level_cells: str | None = typer.Option(None, "--level-cells", help=LEVEL_CELLS_HELP),
    refine: float = typer.Option(1.0, "--refine", min=1.0, help=REFINE_HELP),
    fidelity: str | None = typer.Option(None, "--fidelity", help=FIDELITY_HELP),
    vein_edge: str | None = typer.Option(None, "--vein", help=VEIN_HELP),
    vein_fraction: float | None = typer.Option(
        None, "--vein-fraction", help="share of the shell's mass on the --vein edge (0.3)"
    ),
    mass: str | None = typer.Option(None, "--mass-model", help=MASS_MODEL_HELP),
    prototype: Path | None = typer.Option(None, "--prototype", help=PROTOTYPE_HELP),
    positivity: bool = typer.Option(False, "--positivity", help=POSITIVITY_HELP),
    wall: str | None = typer.Option(None, "--wall", help=WALL_HELP),
    euler: str | None = typer.Option(None, "--euler", help="Euler angles a,b,c (rad)"),
    velocity: str | None = typer.Option(None, "--velocity", help="launch velocity x,y,z (m/s)"),
    angular_momentum: str | None = typer.Option(
        None, "--angular-momentum", help="angular momentum x,y,z (kg·m²/s)"
    ),
    png: Path | None = typer.Option(None, "--png", help="also plot the trajectory here"),
    vtk: Path | None = typer.Option(
        None,
        "--vtk",
        help="write flow frames (.vti + .png) here; on nested levels one more of each finer level",
    ),
    every: int = typer.Option(500, "--every", help="steps between flow frames"),
    arch: str = typer.Option("cpu", "--arch", help="cpu, cuda or auto"),
    kernels: str | None = typer.Option(None, "--kernels", help=KERNELS_HELP),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Simulate one flight of a seed and write its trajectory."""
    with command_errors():
        from shared.schemas import InitialCondition, SimulationSpec
        from shared.sim.simulator import RunOptions, simulate
        from shared.tasks.vocabulary import entry_context

        cfg = settings()
        if vein_fraction is not None and vein_edge is None:
            raise InvalidInput("--vein-fraction needs --vein +x or --vein -x")
        if vein_edge is not None and vein_fraction is None:
            vein_fraction = DEFAULT_VEIN_FRACTION
        base = SimulationSpec.model_validate(
            {
                "grid": grid,
                "levels": levels,
                "level_cells": parse_level_cells(level_cells),
                "steps": steps,
                "arch": arch,
                "record_every": max(1, min(100, steps // 10)),
                "vein_fraction": vein_fraction or 0.0,
                **mass_fields(mass, prototype),
                "positivity": positivity,
                **({} if wall is None else {"wall": wall}),
            },
            context=entry_context(limits=cfg.limits),
        )
        spec = at_fidelity(base, refine, fidelity, cfg.limits)
        factor = spec.steps / base.steps  # the finer lattice's steps a step of the spec's
        initial = InitialCondition(
            euler=parse_vector(euler, "--euler"),
            velocity=parse_vector(velocity, "--velocity"),
            angular_momentum=parse_vector(angular_momentum, "--angular-momentum"),
        )
        if every < 1:
            raise InvalidInput(f"--every must be at least 1, got {every}")
        seed_mesh, nut, source = _seed_shape(library, weights, mode, mesh)
        vein = None if vein_edge is None else _leading_edge(seed_mesh, vein_edge)
        chosen = _kernels(kernels or cfg.kernels)
        options = RunOptions(threads=cfg.cpu_threads, kernels=chosen)
        writer = None
        if vtk is not None:
            from shared.sim.flow_output import FlowWriter

            writer = FlowWriter(vtk, spec.dx)
            options = RunOptions(
                threads=cfg.cpu_threads,
                kernels=chosen,
                flow_every=round(every * factor),
                on_flow=writer,
                on_level_flow=writer.finer,
            )
        with progress("simulate") as report:
            traj = simulate(
                seed_mesh, nut, initial, spec, progress=report, options=options, vein=vein
            )
        traj.save_npz(out)
        if png is not None:
            from services.plots import trajectory_png

            trajectory_png(
                png,
                traj.t,
                traj.position,
                velocity=traj.velocity,
                angular_velocity=traj.angular_velocity,
            )
        payload = {
            **source,
            "out": str(out),
            "png": str(png) if png else None,
            "flow_frames": [str(p) for p in writer.written] if writer else [],
            "vein": {"edge": vein_edge, "fraction": vein_fraction} if vein_edge else None,
            "mass_model": describe_mass_model(traj.mass_model, spec),
            "positivity": spec.positivity,
            "wall": spec.wall,
            "levels": spec.levels,
            "level_cells": flown_cells(traj.diagnostics),
            "level_cells_fit": spec.level_cells == "fit" and spec.levels > 1,
            "steps": int(traj.diagnostics["steps"]),
            "final_position": traj.final_position,
            "final_velocity": traj.velocity[-1],
            "final_angular_velocity": traj.final_angular_velocity,
            "diagnostics": traj.diagnostics,
        }
        emit(
            payload,
            as_json,
            human=(
                f"wrote {out}\nfinal position {np.round(traj.final_position, 4).tolist()} m\n"
                f"final ω {np.round(traj.final_angular_velocity, 2).tolist()} rad/s\n"
                f"{traj.diagnostics['mlups']:.1f} MLUPS, {traj.diagnostics['wall_seconds']:.1f} s"
            ),
        )


def describe_mass_model(model: MassModel | None, spec: Any) -> dict[str, Any] | None:
    """The JSON of a MassModel: name, nut and centre of mass (template units, the shape's
    own frame), inertia about the centre of mass (kg·m², the same axes), vein size."""
    if model is None:
        return None
    scale = spec.cells_per_unit * spec.dx
    return {
        "name": spec.mass_model,
        "mass": model.mass,
        "nut": ((model.nut + model.center) / scale).tolist(),
        "center_of_mass": (model.center / scale).tolist(),
        "inertia": model.inertia.tolist(),
        "vein_vertices": len(model.vein),
    }


def _leading_edge(mesh: Any, edge: str) -> np.ndarray:
    """The vein vertices of ``--vein +x`` or ``--vein -x``."""
    from shared.shapes.procedural import leading_edge

    sides = {"+x": 1.0, "-x": -1.0}
    if edge not in sides:
        raise InvalidInput(f"--vein must be +x or -x, got {edge!r}")
    return leading_edge(mesh, side=sides[edge])


def _arch(name: str) -> Arch:
    from typing import get_args

    from shared.schemas import Arch

    if name not in get_args(Arch):
        raise InvalidInput(f"--arch must be cpu, cuda or auto, got {name!r}")
    return name  # type: ignore[return-value]


def _kernels(name: str) -> Kernels:
    from shared.sim.backends import check_kernels

    try:
        return check_kernels(name)
    except InvalidInput as exc:
        raise InvalidInput(f"--kernels: {exc}") from None


LEVELS_HELP = (
    "nested lattice levels (SimulationSpec.levels); above 1 the air alone is timed, without "
    "a seed, against the uniform lattice of the finest spacing"
)


@bench_app.command("lbm")
def bench_lbm_command(
    grid: int = typer.Option(41, "--grid", help="lattice edge in cells"),
    steps: int = typer.Option(500, "--steps", help="coupled steps per run"),
    batch: int = typer.Option(1, "--batch", help="simulations advanced together"),
    repeats: int = typer.Option(3, "--repeats", help="runs; the median is reported"),
    arch: str = typer.Option("cpu", "--arch", help="cpu, cuda or auto"),
    mesh: Path | None = typer.Option(None, "--mesh", help="fly this mesh instead"),
    kernels: str | None = typer.Option(None, "--kernels", help=KERNELS_HELP),
    levels: int = typer.Option(1, "--levels", help=LEVELS_HELP),
    level_cells: str | None = typer.Option(
        None,
        "--level-cells",
        help="with --levels: nodes of its parent each finer level covers an edge, even (one "
        "number, or one a finer level joined by commas); default: half the grid",
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The full coupled step (lattice + cut cells + rigid body): MLUPS and ms per step."""
    with command_errors():
        from services.bench.lbm import bench_lbm

        parsed = parse_level_cells(level_cells)
        if isinstance(parsed, str):
            raise InvalidInput("--level-cells fit needs a seed; bench lbm --levels times the air")
        cells = parsed
        if levels != 1:
            from services.bench.levels import bench_levels

            emit(
                bench_levels(
                    grid,
                    levels,
                    cells,
                    steps,
                    repeats,
                    settings().cpu_threads,
                    _kernels(kernels or "native"),
                ),
                as_json,
            )
            return

        if cells is not None:
            raise InvalidInput("--level-cells needs --levels 2 or more")
        for name, value, low in (
            ("--grid", grid, 8),
            ("--steps", steps, 1),
            ("--batch", batch, 1),
            ("--repeats", repeats, 1),
        ):
            if value < low:
                raise InvalidInput(f"{name} must be at least {low}, got {value}")
        seed_mesh = None
        if mesh is not None:
            from shared.shapes.mesh_io import load_mesh

            seed_mesh = load_mesh(mesh)
        result = bench_lbm(
            grid,
            steps,
            batch,
            repeats,
            _arch(arch),
            settings().cpu_threads,
            seed_mesh,
            _kernels(kernels or settings().kernels),
        )
        emit(result, as_json)


@study_app.command("fidelity")
def fidelity_command(
    out: Path = typer.Option(Path("out/fidelity"), "--out", help="folder for results"),
    library: str = typer.Option("natural5000", "--library", help="the natural library"),
    steps: int = typer.Option(10_000, "--steps", help="lattice steps (1e-4 s each)"),
    grid: int = typer.Option(41, "--grid", help="lattice edge in cells"),
    refine: float = typer.Option(1.0, "--refine", min=1.0, help=REFINE_HELP),
    fidelity: str | None = typer.Option(None, "--fidelity", help=FIDELITY_HELP),
    seeds: str | None = typer.Option(None, "--seeds", help="keys, default seed00,...,seed70"),
    mass: str | None = typer.Option(None, "--mass-model", help=MASS_MODEL_HELP),
    prototype: Path | None = typer.Option(None, "--prototype", help=PROTOTYPE_HELP),
    positivity: bool = typer.Option(False, "--positivity", help=POSITIVITY_HELP),
    wall: str | None = typer.Option(None, "--wall", help=WALL_HELP),
    levels: int = typer.Option(1, "--levels", help=SIMULATE_LEVELS_HELP),
    level_cells: str | None = typer.Option(None, "--level-cells", help=LEVEL_CELLS_HELP),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """The 8 base natural seeds released from rest: descent, spin, motion pattern and
    whether each autorotates (``shared.sim.motion``). Run again into the same ``--out`` with
    the same lattice, it keeps the seeds already flown and flies the rest."""
    with command_errors():
        from dataclasses import asdict

        from shared.schemas import SimulationSpec
        from shared.sim.fidelity import BASE_SEEDS, MEASURED, run_fidelity
        from shared.sim.motion import DEFAULT_CRITERIA
        from shared.tasks.vocabulary import entry_context

        cfg = settings()
        spec = at_fidelity(
            SimulationSpec.model_validate(
                {
                    "grid": grid,
                    "levels": levels,
                    "level_cells": parse_level_cells(level_cells),
                    "steps": steps,
                    "record_every": max(1, min(50, steps // 20)),
                    **mass_fields(mass, prototype),
                    "positivity": positivity,
                    **({} if wall is None else {"wall": wall}),
                },
                context=entry_context(limits=cfg.limits),
            ),
            refine,
            fidelity,
            cfg.limits,
        )
        keys = tuple(k.strip() for k in seeds.split(",")) if seeds else BASE_SEEDS
        summaries = run_fidelity(
            library, cfg.library_dirs, spec, out, keys, log=lambda m: typer.echo(m, err=True)
        )
        payload = {
            "out": str(out),
            "mass_model": spec.mass_model,
            "lattice": {
                "grid": spec.grid,
                "levels": spec.levels,
                "level_cells": spec.level_cells,
                "dx": spec.dx,
                "dt": spec.dt,
                "steps": spec.steps,
            },
            "positivity": spec.positivity,
            "wall": spec.wall,
            "criteria": asdict(DEFAULT_CRITERIA),
            "seeds": [
                asdict(s) | {"descent": s.descent_speed, "spin": s.spin_rate} for s in summaries
            ],
            "measured": {
                k: {"descent_speed": v[0], "spin_rate": v[1], "source": v[2]}
                for k, v in MEASURED.items()
            },
        }
        emit(
            payload,
            as_json,
            human="\n".join(
                f"{s.key}: {s.descent_speed:.2f} m/s, {s.spin_rate:.1f} rad/s"
                f"{'' if s.spin_sign_held else ' (sign changes)'}, {s.pattern}"
                f"{', autorotates' if s.autorotates else ''}"
                for s in summaries
            ),
        )
