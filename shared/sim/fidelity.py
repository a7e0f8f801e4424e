"""The fidelity study (paper Sec. 8.3, Fig. 8): natural seeds released from rest.

Each base seed of the natural library falls from rest for ``spec.steps`` steps; its flight
is summarised as a descent speed, a spin rate, a motion pattern and whether it autorotates
(``shared.sim.motion``), to be set beside measured samaras.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from shared.nesting import flown_cells
from shared.schemas import InitialCondition, SimulationSpec
from shared.shapes.mesh import TriangleMesh
from shared.sim.motion import (
    DEFAULT_CRITERIA,
    MotionCriteria,
    autorotates,
    axis_offset,
    pattern,
    tail_motion,
)
from shared.sim.trajectory import Trajectory

BASE_SEEDS: tuple[str, ...] = tuple(f"seed{k}0" for k in range(8))
"""The paper's base seeds: the first specimen of species 0–7."""

MEASURED: dict[str, tuple[float, float | None, str]] = {
    "Acer palmatum": (1.2, 131.0, "Lee, Lee & Sohn, Exp. Fluids 2014"),
    "sycamore (Acer pseudoplatanus)": (0.97, None, "Jung & Rezgui 2023"),
}
"""Measured samaras: descent speed (m/s), spin rate (rad/s, None: not given), source."""


@dataclass(frozen=True)
class FlightSummary:
    """What one release from rest did (SI units; ``shared.sim.motion`` for the criteria)."""

    key: str
    descent_speed: float
    """Mean −v_z over the tail of the flight, m/s."""
    spin_rate: float
    """Mean |ω_z| over the tail, rad/s."""
    spin_sign_held: bool
    """ω_z kept one sign over the whole tail (a steady spin, not a tumble)."""
    lateral_sway: float
    """Standard deviation of the horizontal velocity over the tail, m/s."""
    axis_offset: float
    """Distance of the centre of mass from the planform centre over the seed's radius."""
    pattern: str
    """One of ``shared.sim.motion.PATTERNS``, or ``diverged`` / ``infeasible``."""
    autorotates: bool
    """The autorotation criterion (``shared.sim.motion.autorotates``)."""
    final_z: float
    diverged: str | None = None
    level_cells: int | list[int] | None = None
    """The finer levels' blocks the seed flew in (``SimulationSpec.level_cells``, fitted to
    the seed with fit): one number where every finer level covers the same, else one a
    finer level, coarsest first (``shared.nesting.reported_cells``); None on one level or
    where it did not fly."""


def summarise(
    key: str,
    traj: Trajectory,
    mesh: TriangleMesh,
    center_of_mass: np.ndarray,
    criteria: MotionCriteria = DEFAULT_CRITERIA,
) -> FlightSummary:
    """Descent speed, spin, sway, pattern and autorotation of one flight
    (``center_of_mass`` (3,) in template units, as the mesh)."""
    motion = tail_motion(traj, criteria)
    offset = axis_offset(mesh.vertices, center_of_mass)
    return FlightSummary(
        key,
        motion.descent_speed,
        motion.spin_rate,
        motion.spin_sign_held,
        motion.lateral_sway,
        offset,
        pattern(motion, offset, criteria),
        autorotates(motion, criteria),
        float(traj.position[-1, 2]),
        level_cells=flown_cells(traj.diagnostics),
    )


def run_fidelity(
    library_ref: str,
    search_dirs: Sequence[Path],
    spec: SimulationSpec,
    out: Path,
    keys: Sequence[str] = BASE_SEEDS,
    log: Callable[[str], None] | None = None,
) -> list[FlightSummary]:
    """Shoot and release each seed; write ``<key>.npz``, ``summary.json`` and figures.
    UnknownKey before anything flies if the library lacks one of ``keys``."""
    from shared.errors import InfeasibleDesign, SimulationDiverged
    from shared.schemas import ShapeWeights
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.sim.simulator import simulate

    library = load_library(library_ref, search_dirs=search_dirs)
    for key in keys:
        library.momentum(key)  # UnknownKey naming the seeds it has
    out.mkdir(parents=True, exist_ok=True)
    done = _finished_rows(out, spec)
    summaries: list[FlightSummary] = []
    trajectories: dict[str, Trajectory] = {}
    for key in keys:
        if key in done:  # flown by an earlier run of the same spec into this folder
            summaries.append(done[key])
            if (out / f"{key}.npz").exists():
                trajectories[key] = Trajectory.load_npz(out / f"{key}.npz")
            if log:
                log(f"{key}: kept from {out / 'summary.json'}")
            continue
        try:  # a folded shape, a seed too big for the lattice or a blow-up: a row that says so
            seed = shoot_seed(library, ShapeWeights(weights={key: 1.0}))
            traj = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
        except (SimulationDiverged, InfeasibleDesign) as exc:
            summaries.append(
                FlightSummary(
                    key,
                    float("nan"),
                    float("nan"),
                    False,
                    float("nan"),
                    float("nan"),
                    "diverged" if isinstance(exc, SimulationDiverged) else "infeasible",
                    False,
                    float("nan"),
                    str(exc),
                )
            )
            if log:
                log(f"{key}: {exc}")
            _write_summary(out, spec, summaries)
            continue
        traj.save_npz(out / f"{key}.npz")
        trajectories[key] = traj
        assert traj.mass_model is not None  # a simulated flight always carries its masses
        com = traj.mass_model.center / (spec.cells_per_unit * spec.dx)
        summary = summarise(key, traj, seed.mesh, com)
        summaries.append(summary)
        if log:
            log(
                f"{key}: descent {summary.descent_speed:.2f} m/s, spin {summary.spin_rate:.1f} "
                f"rad/s, {summary.pattern}{', autorotates' if summary.autorotates else ''} "
                f"({traj.diagnostics['mlups']:.1f} MLUPS"
                + ("" if summary.level_cells is None else f", level_cells {summary.level_cells}")
                + ")"
            )
        _write_summary(out, spec, summaries)
        plot_fidelity(trajectories, summaries, out)  # after each seed: partial results stay usable
    return summaries


def _finished_rows(out: Path, spec: SimulationSpec) -> dict[str, FlightSummary]:
    """The rows of ``out/summary.json`` by key where it was written for ``spec``; none where
    it is absent or holds another spec (a folder reused for another lattice starts over)."""
    import json

    path = out / "summary.json"
    if not path.exists():
        return {}
    payload = json.loads(path.read_text())
    if payload.get("spec") != json.loads(json.dumps(spec.model_dump())):
        return {}
    return {row["key"]: FlightSummary(**row) for row in payload["seeds"]}


def _write_summary(out: Path, spec: SimulationSpec, summaries: list[FlightSummary]) -> None:
    """``summary.json``: the spec, the motion criteria, a row per seed so far (diverged ones
    too), the measured seeds."""
    import json

    payload = {
        "spec": spec.model_dump(),
        "criteria": asdict(DEFAULT_CRITERIA),
        "seeds": [asdict(s) for s in summaries],
        "measured": {
            k: {"descent_speed": v[0], "spin_rate": v[1], "source": v[2]}
            for k, v in MEASURED.items()
        },
    }
    (out / "summary.json").write_text(json.dumps(payload, indent=2))


def plot_fidelity(
    trajectories: dict[str, Trajectory], summaries: Sequence[FlightSummary], out: Path
) -> list[Path]:
    """Figures: descent speed and spin over time, and the summary beside measured seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for key, tr in trajectories.items():
        axes[0].plot(tr.t, -tr.velocity[:, 2], label=key)
        axes[1].plot(tr.t, tr.angular_velocity[:, 2], label=key)
    for name, (speed, spin, _) in MEASURED.items():
        axes[0].axhline(speed, ls="--", lw=0.8, color="k")
        axes[0].annotate(name, (0, speed), fontsize=7, va="bottom")
        if spin is not None:
            axes[1].axhline(spin, ls="--", lw=0.8, color="k")
            axes[1].axhline(-spin, ls="--", lw=0.8, color="k")
    axes[0].set(xlabel="t (s)", ylabel="descent speed −v_z (m/s)")
    axes[1].set(xlabel="t (s)", ylabel="ω_z (rad/s)")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    paths.append(out / "fidelity_time.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    ok = [s for s in summaries if s.diverged is None]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for s in ok:
        ax.scatter(s.descent_speed, s.spin_rate, label=f"{s.key}: {s.pattern}")
    for name, (speed, spin, _) in MEASURED.items():
        if spin is None:
            ax.axvline(speed, ls="--", color="k", lw=0.8)
            ax.annotate(name, (speed, 0), fontsize=7, rotation=90, va="bottom")
        else:
            ax.scatter(speed, spin, marker="*", s=150, color="k")
            ax.annotate(name, (speed, spin), fontsize=7)
    ax.set(xlabel="descent speed (m/s)", ylabel="spin rate |ω_z| (rad/s)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    paths.append(out / "fidelity_summary.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for key, tr in trajectories.items():
        axes[0].plot(tr.position[:, 0], tr.position[:, 1], label=key)
        axes[1].plot(tr.t, tr.position[:, 2], label=key)
    axes[0].set(xlabel="x (m)", ylabel="y (m)", title="ground track")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[1].set(xlabel="t (s)", ylabel="z (m)", title="height")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    paths.append(out / "fidelity_paths.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
