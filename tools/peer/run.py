"""Fly shot natural seeds with the paper's public code; one JSON record per flight.

Run with samara's Python (it shoots the meshes and writes the records); each flight runs the
public code under its own interpreter (``--python``, an environment with the Taichi and NumPy
the public code pins) through ``tools/peer/public_code.py``::

    .venv/bin/python tools/peer/run.py --checkout PUBLIC --python PEER/bin/python \\
        --flights seed30:8000,seed70:10000 --work /tmp/peer --out docs/data/peer

For each ``key:steps``: the seed of ``natural5000`` is shot as samara shoots it (Exp*, then the
unfolding), written to ``WORK/<key>.ply`` and flown from rest, level, with the public code's
own masses (30 % of 0.5 g at the origin of the shape's coordinates, the rest on the vertices).
A flight whose record exists in ``--out`` is skipped, and a finished public-code run in
``WORK`` is reused when it flew the same mesh (its SHA-256) for the same steps, so an
interrupted batch resumes where it stopped. The table of ``docs/studies/peer.md`` is
generated from the records afterwards by ``samara report docs`` (its kind ``peer``).

``--solver samara`` flies the same meshes with samara instead (``mass_model="paper"``, the
default lattice and wall; ``--positivity`` for the limiter, ``--wall bounce_back`` for the
other wall rule) and writes the same records to ``OUT/samara/`` (``OUT/samara-positivity/``,
``OUT/samara-bounce-back/``: ``services.peer.SAMARA_FOLDERS``); a flight samara refuses (diverged, too big for
the lattice) is a record with ``refused`` and no samples.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from services.peer import SAMARA_FOLDERS, flight_record  # noqa: E402

DRIVER = Path(__file__).with_name("public_code.py")
LIBRARY = "natural5000"
RECORD_EVERY = 100


def parse_flights(text: str) -> list[tuple[str, int]]:
    flights = []
    for item in text.split(","):
        key, _, steps = item.partition(":")
        if not key or not steps.isdigit() or int(steps) < 1:
            raise SystemExit(f"--flights: {item!r} is not KEY:STEPS")
        flights.append((key, int(steps)))
    return flights


def shoot(key: str, seeds: Path, work: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    """The shot mesh written as ``WORK/<key>.ply``; its vertices (v, 3) and faces (f, 3)."""
    from shared.schemas import ShapeWeights
    from shared.shapes.library import load_library
    from shared.shapes.mesh_io import save_mesh
    from shared.shapes.seed import shoot_seed

    library = load_library(LIBRARY, search_dirs=[seeds])
    seed = shoot_seed(library, ShapeWeights(weights={key: 1.0}))
    path = save_mesh(seed.mesh, work / f"{key}.ply")
    return path, np.asarray(seed.mesh.vertices), np.asarray(seed.mesh.faces)


def mesh_facts(path: Path, vertices: np.ndarray, faces: np.ndarray) -> dict[str, object]:
    """What a record says of the mesh flown: enough to tell that another shot is the same."""
    return {
        "library": LIBRARY,
        "vertices": len(vertices),
        "faces": len(faces),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "bbox_min": vertices.min(axis=0).round(6).tolist(),
        "bbox_max": vertices.max(axis=0).round(6).tolist(),
    }


def fly_public(key: str, steps: int, mesh: Path, args: argparse.Namespace) -> dict[str, np.ndarray]:
    """The public code's run of ``mesh`` (reused from ``WORK`` if it flew the same mesh)."""
    raw = args.work / f"{key}.npz"
    sha = hashlib.sha256(mesh.read_bytes()).hexdigest()
    if raw.exists():
        with np.load(raw) as z:
            done = dict(z)
        if str(done["mesh_sha256"]) == sha and round(float(done["t"][-1]) / 1e-4) == steps:
            return done
    log = (args.work / f"{key}.log").open("w")
    cmd = ["nice", "-n", str(args.nice), str(args.python), str(DRIVER)]
    cmd += ["--checkout", str(args.checkout), "--mesh", str(mesh), "--steps", str(steps)]
    cmd += ["--record-every", str(RECORD_EVERY), "--out", str(raw)]
    subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=True)
    with np.load(raw) as z:
        return dict(z)


def samara_folder(args: argparse.Namespace) -> Path:
    """Where samara's records of this configuration go: one of ``SAMARA_FOLDERS``."""
    name = "samara" + ("-bounce-back" if args.wall == "bounce_back" else "")
    name += "-positivity" if args.positivity else ""
    if name not in dict(SAMARA_FOLDERS):
        raise SystemExit(f"--wall {args.wall} with --positivity: no records folder for it")
    return args.out / name


def run_samara(key: str, steps: int, args: argparse.Namespace) -> str:
    """samara's flight of the same mesh with the same masses, as a record."""
    from shared.errors import InfeasibleDesign, SimulationDiverged
    from shared.schemas import InitialCondition, SimulationSpec
    from shared.shapes.mesh_io import load_mesh
    from shared.sim import simulate

    out = samara_folder(args) / f"{key}.json"
    if out.exists():
        return f"{key}: recorded already, skipped"
    mesh_path, vertices, faces = shoot(key, args.seeds, args.work)
    spec = SimulationSpec(
        steps=steps,
        record_every=RECORD_EVERY,
        mass_model="paper",
        positivity=args.positivity,
        **({"wall": args.wall} if args.wall else {}),
    )
    head = {
        "key": key,
        "solver": dict(SAMARA_FOLDERS)[samara_folder(args).name],
        "steps": steps,
        "record_every": RECORD_EVERY,
        "settings": spec.model_dump(mode="json"),
        "versions": {"samara_commit": _samara_commit()},
        "mesh": mesh_facts(mesh_path, vertices, faces),
    }
    try:
        mesh = load_mesh(mesh_path)
        flight = simulate(mesh, np.zeros(3), InitialCondition(), spec)
    except (SimulationDiverged, InfeasibleDesign) as exc:
        out.write_text(json.dumps({**head, "refused": str(exc)}, indent=1) + "\n")
        return f"{key}: refused: {exc}"
    arrays = ("t", "position", "rotation", "velocity", "angular_velocity")
    record = flight_record(
        **head,
        flight={k: getattr(flight, k) for k in arrays},
        vertices=vertices,
        nut=np.zeros(3),
        wall_seconds=float(flight.diagnostics.get("wall_seconds", 0.0)),
        max_lattice_mach=float(flight.diagnostics.get("max_mach", 0.0)),
    )
    out.write_text(json.dumps(record, indent=1) + "\n")
    s = record["summary"]
    return f"{key}: descent {s['descent_m_s']:.2f} m/s, spin {s['spin_rad_s']:.1f} rad/s"


def _samara_commit() -> str:
    out = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def run_one(key: str, steps: int, args: argparse.Namespace) -> str:
    if args.solver == "samara":
        return run_samara(key, steps, args)
    out = args.out / f"{key}.json"
    if out.exists():
        return f"{key}: recorded already, skipped"
    mesh, vertices, faces = shoot(key, args.seeds, args.work)
    run = fly_public(key, steps, mesh, args)
    record = flight_record(
        key=key,
        solver="public code",
        steps=steps,
        record_every=RECORD_EVERY,
        settings=json.loads(str(run["settings"])),
        versions={
            "public_code_commit": str(run["commit"]),
            "taichi": str(run["taichi"]),
            "numpy": str(run["numpy"]),
            "python": str(run["python"]),
        },
        mesh=mesh_facts(mesh, vertices, faces),
        flight=run,
        vertices=vertices,
        nut=run["nut"],
        wall_seconds=float(run["wall_seconds"]),
        max_lattice_mach=float(run["max_lattice_speed"]) * np.sqrt(3.0),
    )
    out.write_text(json.dumps(record, indent=1) + "\n")
    s = record["summary"]
    return (
        f"{key}: descent {s['descent_m_s']:.2f} m/s, spin {s['spin_rad_s']:.1f} rad/s "
        f"({'held' if s['spin_sign_held'] else 'changes sign'}), coning {s['coning_deg']:.0f}°"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkout", type=Path, help="the public code's files")
    parser.add_argument("--python", type=Path, help="the public code's Python")
    parser.add_argument("--flights", required=True, help="KEY:STEPS,KEY:STEPS,...")
    parser.add_argument("--seeds", type=Path, default=ROOT.parent / "shared" / "seeds")
    parser.add_argument("--work", type=Path, required=True, help="meshes and raw runs")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "peer")
    parser.add_argument("--jobs", type=int, default=2, help="flights at once")
    parser.add_argument("--nice", type=int, default=5)
    parser.add_argument("--solver", choices=("public", "samara"), default="public")
    parser.add_argument("--positivity", action="store_true", help="samara: the limiter")
    parser.add_argument("--wall", help="samara: the wall rule (default: SimulationSpec's)")
    args = parser.parse_args(argv)
    if args.solver == "public":
        if args.checkout is None or args.python is None:
            parser.error("the public code needs --checkout and --python")
        for name in ("LBM.py", "rigid.py"):
            if not (args.checkout / name).is_file():
                parser.error(f"{args.checkout} has no {name}: not a checkout of the public code")
    flights = parse_flights(args.flights)
    args.work.mkdir(parents=True, exist_ok=True)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.solver == "samara":
        samara_folder(args).mkdir(exist_ok=True)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for line in pool.map(lambda f: run_one(*f, args), flights):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
