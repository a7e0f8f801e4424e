"""The leading-edge vein sweep of docs/studies/autorotation.md: the built-in maple-like
single wing (`shared.shapes.procedural`, DESIGN masses otherwise: 0.5 g, 30 % in the nut at
the template origin) with a share of its shell's mass moved onto its +x leading edge,
released from rest for 1 s at the default lattice; the same wing with the vein on its −x
edge; and the 0.3 share on the lattice twice as fine. One JSON object on stdout:

    PYTHONPATH=. nice -n 10 .venv/bin/python docs/data/autorotation/vein.py \
        [--store FLIGHTS.jsonl] > docs/data/autorotation/vein.json

With ``--store`` each flight's row is appended to that file as it lands and a flight whose
row is there already is not flown again, so a run that stops resumes where it was.

Every figure is `shared.sim.motion`'s, over the flight's last 0.3 s; the tilt is the angle of
the wing's normal (the template's z) from the world's +z, averaged over the same tail. Timings depend on the
machine and its load (recorded).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from shared.schemas import InitialCondition, SimulationSpec
from shared.shapes.procedural import leading_edge, procedural_targets
from shared.sim import FlightItem, Trajectory, simulate_batch
from shared.sim.motion import autorotates, tail_motion

SHARES = (0.0, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)
"""Shares of the shell's mass on the +x vein, at the default lattice."""


def _tilt_deg(traj: Trajectory, normal: np.ndarray) -> float:
    """Mean angle (°) of the wing's body-frame ``normal`` from the world's +z over the tail:
    above 90° the wing flies upside down."""
    tail = traj.tail()
    world = np.einsum("nij,j->ni", traj.rotation[tail], normal)
    return float(np.degrees(np.arccos(np.clip(world[:, 2], -1.0, 1.0))).mean())


def _row(
    label: str,
    side: float,
    share: float,
    spec: SimulationSpec,
    traj: Any,
    seconds: float,
    normal: np.ndarray,
) -> dict[str, Any]:
    row: dict[str, Any] = {
        "flight": label,
        "edge": "+x" if side > 0 else "-x",
        "vein_fraction": share,
        "grid": spec.grid,
        "steps": spec.steps,
        "dx_m": spec.dx,
        "dt_s": spec.dt,
        "wall_s": round(seconds, 1),
    }
    if not isinstance(traj, Trajectory):
        return {**row, "diverged": str(traj)}
    motion = tail_motion(traj)
    spin_z = traj.angular_velocity[traj.tail(), 2]
    return {
        **row,
        **{
            k: round(v, 4) if isinstance(v, float) else v
            for k, v in dataclasses.asdict(motion).items()
        },
        "mean_omega_z_rad_s": round(float(spin_z.mean()), 3),
        "tilt_deg": round(_tilt_deg(traj, normal), 1),
        "autorotates": autorotates(motion),
    }


def _fly(
    spec: SimulationSpec,
    flights: list[tuple[str, float, float]],
    wing: Any,
    normal: np.ndarray,
    store: Path | None,
) -> list[dict[str, Any]]:
    kept = {}
    if store is not None and store.exists():
        kept = {r["flight"]: r for r in map(json.loads, store.read_text().splitlines())}
    rows = []
    # one flight a run: the vein's share is a spec setting, shared by a batch's flights
    for label, side, share in flights:
        if label in kept:
            rows.append(kept[label])
            continue
        start = time.monotonic()
        item = FlightItem(wing, np.zeros(3), InitialCondition(), leading_edge(wing, side=side))
        flown = spec.model_copy(update={"vein_fraction": share})
        (traj,) = simulate_batch([item], flown)
        rows.append(_row(label, side, share, flown, traj, time.monotonic() - start, normal))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)  # progress
        if store is not None:
            with store.open("a") as out:
                out.write(json.dumps(rows[-1]) + "\n")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", type=Path, help="a JSONL file of the flights flown so far")
    store = parser.parse_args().store
    wing = procedural_targets()["single_wing"]
    # the wing is laid in the template's plane: its normal in the body frame is z
    normal = np.array([0.0, 0.0, 1.0])
    base = SimulationSpec(steps=10_000, record_every=50)
    flights = [(f"+x {s}", 1.0, s) for s in SHARES] + [("-x 0.3", -1.0, 0.3)]
    rows = _fly(base, flights, wing, normal, store)
    rows += _fly(base.refined(2), [("+x 0.3, twice as fine", 1.0, 0.3)], wing, normal, store)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    print(
        json.dumps(
            {
                "command": "PYTHONPATH=. .venv/bin/python docs/data/autorotation/vein.py",
                "commit": commit,
                "load_average": os.getloadavg(),
                "flights": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
