"""The peer comparison: the paper's public code and samara fly the same shot meshes.

One flight is one JSON record (``docs/data/peer/<key>.json`` for the public code, written by
``tools/peer/run.py``): the settings, the versions, the mesh flown, a summary of the tail and
the samples at fixed times. Both solvers' flights are summarised by :func:`summarise_flight`
from the same samples, so the figures compare like with like; :func:`peer_tables` turns the
records into the generated block of ``docs/studies/peer.md`` (``services.doc_tables``'s
kind ``peer``).

Record layout (SI units, world frame, z up; arrays are lists)::

    key, solver, steps, record_every, settings{...}, versions{...},
    mesh{library, vertices, faces, sha256}, wall_seconds, max_lattice_mach,
    summary{descent_m_s, spin_rad_s, spin_sign, spin_sign_held, lateral_sway_m_s,
            coning_deg, drop_m, tail_from_s, autorotates},
    samples{t (n,), position (n, 3), velocity (n, 3), angular_velocity (n, 3),
            coning_deg (n,)}
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.sim.motion import TailMotion, autorotates, motion_of
from shared.sim.trajectory import TAIL_FRACTION

SAMPLE_DIGITS = 6
"""Significant digits kept in the recorded samples (float32 solvers: about 7 are real)."""

SAMPLE_NAMES = ("t", "position", "velocity", "angular_velocity", "coning_deg")
"""The recorded samples, in the order :func:`summarise_flight` takes them."""


@dataclass(frozen=True)
class TailSummary:
    """What a flight did over its last ``TAIL_FRACTION`` of time."""

    descent_m_s: float
    """Mean −v_z over the tail."""
    spin_rad_s: float
    """Mean |ω_z| over the tail."""
    spin_sign: int
    """The sign of ω_z if it kept one over the tail (+1 anticlockwise seen from above), else 0."""
    spin_sign_held: bool
    lateral_sway_m_s: float
    """Norm of the standard deviations of v_x and v_y over the tail."""
    coning_deg: float
    """Mean angle of the nut-to-tip axis above the horizontal over the tail (positive: the
    tip above the nut)."""
    drop_m: float
    """Height lost by the centre of mass from release to the last sample."""
    tail_from_s: float

    @property
    def motion(self) -> TailMotion:
        """The tail as :mod:`shared.sim.motion` reads a flight's."""
        return TailMotion(
            descent_speed=self.descent_m_s,
            spin_rate=self.spin_rad_s,
            spin_sign_held=self.spin_sign_held,
            lateral_sway=self.lateral_sway_m_s,
        )

    @property
    def autorotates(self) -> bool:
        """:mod:`shared.sim.motion`'s criterion on this tail."""
        return autorotates(self.motion)


def coning_angles(rotation: np.ndarray, vertices: np.ndarray, nut: np.ndarray) -> np.ndarray:
    """Angle (degrees) above the horizontal of the axis from the nut to the vertex farthest
    from it, at each sample. ``rotation`` (n, 3, 3) body-to-world, ``vertices`` (v, 3) and
    ``nut`` (3,) in the shape's coordinates as released; returns (n,)."""
    tip = vertices[np.argmax(np.linalg.norm(vertices - nut, axis=1))] - nut
    axis = rotation @ tip
    return np.degrees(np.arcsin(np.clip(axis[:, 2] / np.linalg.norm(tip), -1.0, 1.0)))


def summarise_flight(
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    coning_deg: np.ndarray,
) -> TailSummary:
    """The tail figures from samples: ``t`` (n,) s, ``position`` and ``velocity`` (n, 3),
    ``angular_velocity`` (n, 3) rad/s, ``coning_deg`` (n,). The tail is the samples at or past
    ``(1 − TAIL_FRACTION)`` of the last sample's time, whatever the sampling (a record that
    starts at t = 0 and one that does not give the same tail)."""
    t = np.asarray(t, np.float64)
    tail_from = (1.0 - TAIL_FRACTION) * float(t[-1])
    tail = t >= tail_from - 1e-9
    omega = np.asarray(angular_velocity, np.float64)[tail]
    motion = motion_of(np.asarray(velocity, np.float64)[tail], omega)
    return TailSummary(
        descent_m_s=motion.descent_speed,
        spin_rad_s=motion.spin_rate,
        spin_sign=int(np.sign(omega[0, 2])) if motion.spin_sign_held else 0,
        spin_sign_held=motion.spin_sign_held,
        lateral_sway_m_s=motion.lateral_sway,
        coning_deg=float(np.asarray(coning_deg)[tail].mean()),
        drop_m=float(-np.asarray(position)[-1, 2]),
        tail_from_s=tail_from,
    )


def _rounded(a: np.ndarray) -> list[Any]:
    return np.vectorize(lambda x: float(f"{x:.{SAMPLE_DIGITS}g}"))(np.asarray(a)).tolist()


def flight_record(
    *,
    key: str,
    solver: str,
    steps: int,
    record_every: int,
    settings: dict[str, Any],
    versions: dict[str, str],
    mesh: dict[str, Any],
    flight: Mapping[str, np.ndarray],
    vertices: np.ndarray,
    nut: np.ndarray,
    wall_seconds: float,
    max_lattice_mach: float,
) -> dict[str, Any]:
    """One flight as the JSON record of the module docstring: ``flight`` holds samara's
    trajectory arrays (``t`` (n,), ``position``, ``velocity``, ``angular_velocity`` (n, 3),
    ``rotation`` (n, 3, 3)); ``vertices`` (v, 3) and ``nut`` (3,) the shape's, template units."""
    samples = {k: _rounded(flight[k]) for k in SAMPLE_NAMES[:-1]}
    samples["coning_deg"] = _rounded(coning_angles(flight["rotation"], vertices, nut))
    # the summary of the samples as recorded, so that a reader recomputes it exactly
    summary = summarise_flight(*(np.asarray(samples[k]) for k in SAMPLE_NAMES))
    return {
        "key": key,
        "solver": solver,
        "steps": steps,
        "record_every": record_every,
        "settings": settings,
        "versions": versions,
        "mesh": mesh,
        "wall_seconds": round(wall_seconds, 1),
        "max_lattice_mach": round(max_lattice_mach, 4),
        "summary": {**asdict(summary), "autorotates": summary.autorotates},
        "samples": samples,
    }


def record_summary(record: dict[str, Any]) -> TailSummary:
    """The summary recomputed from a record's samples (what a reader can check)."""
    return summarise_flight(*(np.asarray(record["samples"][k]) for k in SAMPLE_NAMES))


def sample_at(record: dict[str, Any], name: str, t: float) -> np.ndarray:
    """The recorded sample ``name`` at time ``t`` (s); InvalidInput if no sample is there."""
    times = np.asarray(record["samples"]["t"])
    hit = np.flatnonzero(np.abs(times - t) < 1e-6)
    if not len(hit):
        raise InvalidInput(f"{record['key']}: no sample at t = {t} s")
    return np.asarray(record["samples"][name])[hit[0]]


def load_records(folder: Path) -> dict[str, dict[str, Any]]:
    """The flight records in ``folder`` (``<key>.json``), by key; InvalidInput for a JSON
    there that is not a flight record."""
    records = {}
    for path in sorted(folder.glob("*.json")):
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or not {"key", "solver", "steps"} <= set(record):
            raise InvalidInput(f"{path} is not a flight record (no key, solver or steps)")
        records[record["key"]] = record
    return records


def _seed_order(key: str) -> tuple[int, str]:
    digits = re.sub(r"\D", "", key)
    return (int(digits) if digits else -1, key)


def peer_table(records: dict[str, dict[str, Any]]) -> str:
    """The markdown table of one solver's flights (``records`` by key): per flight its
    length, tail descent, tail spin (± where ω_z changed sign), coning, drop, the highest
    lattice Mach number and whether the autorotation criterion holds."""
    rows = [
        "| seed | flight (s) | descent (m/s) | mean \\|ω_z\\| (rad/s) | coning (°) | drop (m) "
        "| highest lattice Mach | autorotates |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key in sorted(records, key=_seed_order):
        record = records[key]
        if "refused" in record:  # samara refuses a diverged flight or one too big to fit
            reason = record["refused"].replace("|", "\\|")
            rows.append(f"| {key} | – | refused: {reason} | | | | | no |")
            continue
        s = record_summary(record)
        spin = f"{s.spin_rad_s:.1f}" + ("" if s.spin_sign_held else " ±")
        flight = record["samples"]["t"][-1]
        rows.append(
            f"| {key} | {flight:.1f} | {s.descent_m_s:.2f} | {spin} | {s.coning_deg:.0f} "
            f"| {s.drop_m:.3f} | {record['max_lattice_mach']:.2f} "
            f"| {'**yes**' if s.autorotates else 'no'} |"
        )
    return "\n".join(rows)


def samples_table(record: dict[str, Any], every_s: float = 0.1) -> str:
    """The markdown table of one flight's height (m) and ω_z (rad/s) every ``every_s``."""
    last = record["samples"]["t"][-1]
    times = [every_s * k for k in range(1, round(last / every_s) + 1)]
    z = [f"{sample_at(record, 'position', t)[2]:.3f}" for t in times]
    w = [f"{sample_at(record, 'angular_velocity', t)[2]:.2f}" for t in times]
    return "\n".join(
        [
            "| t (s) | " + " | ".join(f"{t:.1f}" for t in times) + " |",
            "| --- " * (len(times) + 1) + "|",
            "| z (m) | " + " | ".join(z) + " |",
            "| ω_z (rad/s) | " + " | ".join(w) + " |",
        ]
    )


SAMARA_FOLDERS = (
    ("samara", "samara"),
    ("samara-bounce-back", "samara with bounce-back walls"),
    ("samara-positivity", "samara with the positivity limiter"),
)
"""The sub-folders of samara's records of the same flights (the default wall rule; the
other wall rule; the positivity limiter), and their names on the page."""

SAMPLED = "seed30"
"""The flight whose samples the page tabulates (the spin-up the default suite compares)."""


def load_peer_folder(folder: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """The public code's records in ``folder`` (under ``""``) and samara's in each of its
    ``SAMARA_FOLDERS`` present, by sub-folder then key; InvalidInput if ``folder`` holds no
    public-code record."""
    public = load_records(folder) if folder.is_dir() else {}
    if not public:
        raise InvalidInput(f"{folder} holds no flight record of the public code")
    found = {"": public}
    for sub, _ in SAMARA_FOLDERS:
        if (folder / sub).is_dir():
            found[sub] = load_records(folder / sub)
    return found


def _relative(ours: float, theirs: float) -> str:
    return f"{100 * (ours / theirs - 1):+.1f} %".replace("-", "−")


def differences_table(pairs: list[tuple[str, dict[str, Any], str, dict[str, Any]]]) -> str:
    """The markdown table of each flight against the same flight of another solver:
    ``pairs`` of (name, records, reference's name, reference's records); per flight both
    recorded and flown, the relative differences of tail descent, tail mean |ω_z| and drop,
    and the largest height difference at every 0.1 s, over the reference's height there."""
    rows = [
        "| flights | against | seed | descent | mean \\|ω_z\\| | drop | largest height difference |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, records, reference_name, references in pairs:
        for key in sorted(set(records) & set(references), key=_seed_order):
            ours, theirs = records[key], references[key]
            if "refused" in ours or "refused" in theirs:
                continue
            a, b = record_summary(ours), record_summary(theirs)
            last = min(ours["samples"]["t"][-1], theirs["samples"]["t"][-1])
            heights = [
                abs(sample_at(ours, "position", t)[2] / sample_at(theirs, "position", t)[2] - 1)
                for t in (0.1 * k for k in range(1, round(last / 0.1) + 1))
            ]
            rows.append(
                f"| {name} | {reference_name} | {key} | {_relative(a.descent_m_s, b.descent_m_s)} "
                f"| {_relative(a.spin_rad_s, b.spin_rad_s)} | {_relative(a.drop_m, b.drop_m)} "
                f"| {100 * max(heights):.1f} % |"
            )
    return "\n".join(rows)


def peer_tables(folders: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The block of ``docs/studies/peer.md`` (a table kind of ``services.doc_tables``) from
    :func:`load_peer_folder`'s records: the public code's table, samara's beside it for each
    sub-folder recorded, each of samara's flights against the public code's (and samara's
    bounce-back walls against its default), then ``SAMPLED``'s heights and spins over time
    in each solver."""
    names = {"": "the public code", **dict(SAMARA_FOLDERS)}
    parts = ["The public code:\n\n" + peer_table(folders[""])]
    parts += [
        f"{names[sub]} on the same meshes:\n\n" + peer_table(folders[sub]) for sub in folders if sub
    ]
    pairs = [(names[sub], folders[sub], names[""], folders[""]) for sub in folders if sub]
    if "samara-bounce-back" in folders and "samara" in folders:  # one solver's two wall rules
        pairs.append(
            (
                names["samara-bounce-back"],
                folders["samara-bounce-back"],
                "samara",
                folders["samara"],
            )
        )
    parts.append(
        "Relative differences (the tail: the last 30 % of the flight):\n\n"
        + differences_table(pairs)
    )
    for sub, records in folders.items():
        if SAMPLED in records and "refused" not in records[SAMPLED]:
            parts.append(
                f"{SAMPLED} over time ({names[sub]}):\n\n" + samples_table(records[SAMPLED])
            )
    return "\n\n".join(parts) + "\n"
