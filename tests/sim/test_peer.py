"""samara against the paper's public code on the same shot meshes (docs/studies/peer.md).

The public code's flights are recorded in ``docs/data/peer/<key>.json`` by
``tools/peer/run.py``; these tests fly samara on the same meshes, with the same masses
(``mass_model="paper"``) and lattice (41³, dx 5 mm, dt 0.1 ms, 3 cells a unit), and compare
the two through the same summary (``services.peer.summarise_flight``).

Tolerances. The two solvers are two discretisations of one model: both are moment-based
D3Q27 lattices with the same collision and, by default, the same wall rule (a cut link's
population rebuilt from the cell's own stress, samara's ``wall: regularised``). samara's
other rule, half-way moving-wall bounce-back, is an equally valid discretisation of the
no-slip wall, and on seed30's spin-up the two differ by 7 % in tail spin and 2 % in drop
(``docs/data/peer/samara*/seed30.json``, the differences table of docs/studies/peer.md); a
comparison cannot ask two solvers to agree more closely than one solver's two wall rules
agree with each other, so spin and drop are held to 10 %, the heights at fixed times to
10 % of the drop so far.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

from services.peer import (
    SAMARA_FOLDERS,
    TailSummary,
    coning_angles,
    load_peer_folder,
    record_summary,
    sample_at,
    summarise_flight,
)
from shared.schemas import InitialCondition, SimulationSpec

if TYPE_CHECKING:
    from shared.shapes.seed import SeedShape
    from shared.sim.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[2]
PEER = ROOT / "docs" / "data" / "peer"
SOLVER_SPREAD = 0.10
"""Relative tolerance between the solvers (module docstring)."""


def _record(key: str) -> dict[str, Any]:
    return json.loads((PEER / f"{key}.json").read_text())


REFINED_COUNT_SPREAD = 0.02
"""Relative spread allowed in the vertex and face counts of a shot mesh that was refined.
Unfolding subdivides the faces that fold, a decision on positions that Exp* gives to the
last digits of its arithmetic, which depend on the CPU's vector width: seed120's six
rounds give 14,149 vertices on one machine and 14,018 (0.9 % fewer) on another, with the
bounding boxes equal to 5e-6. A mesh refined in no round has the template's counts."""


def _same_mesh(seed: SeedShape, record: dict[str, Any]) -> None:
    """samara's shot mesh is the one the public code flew: the same bounding box, and the
    same counts (within :data:`REFINED_COUNT_SPREAD` where unfolding refined it)."""
    v = np.asarray(seed.mesh.vertices)
    spread = REFINED_COUNT_SPREAD if seed.refinement_rounds else 0.0
    for got, recorded in (
        (len(v), record["mesh"]["vertices"]),
        (len(seed.mesh.faces), record["mesh"]["faces"]),
    ):
        assert abs(got - recorded) <= spread * recorded, (got, recorded)
    np.testing.assert_allclose(v.min(axis=0), record["mesh"]["bbox_min"], atol=1e-4)
    np.testing.assert_allclose(v.max(axis=0), record["mesh"]["bbox_max"], atol=1e-4)


def _samara_summary(seed: SeedShape, flight: Trajectory):  # type: ignore[no-untyped-def]
    coning = coning_angles(flight.rotation, np.asarray(seed.mesh.vertices), np.zeros(3))
    return summarise_flight(
        flight.t, flight.position, flight.velocity, flight.angular_velocity, coning
    )


def test_the_summary_reads_the_last_30_percent_by_time_and_the_coning_by_the_tip() -> None:
    """A flight that turns at +2 rad/s, then at −12 rad/s from 0.7 s on, swaying along x at
    ±0.2 m/s: the tail is the spin of one sense, whether or not the record starts at t = 0,
    with the sway's standard deviation; a shape tilted tip-up by 30° about x cones at +30°."""
    t = np.linspace(0.0, 1.0, 101)
    omega = np.zeros((101, 3))
    omega[:, 2] = np.where(t >= 0.7 - 1e-9, -12.0, 2.0)
    velocity = np.tile([0.0, 0.0, -1.5], (101, 1))
    velocity[:, 0] = 0.2 * (-1.0) ** np.arange(101)  # std 0.2 over any even or odd count
    position = np.cumsum(velocity * 0.01, axis=0) - velocity[0] * 0.01
    vertices = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.2, 0.3, 0.0]])
    a = np.radians(30.0)
    tilt = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    coning = coning_angles(np.tile(tilt, (101, 1, 1)), vertices, np.zeros(3))
    np.testing.assert_allclose(coning, 30.0)
    for start in (0, 1):  # with and without the release sample
        s = summarise_flight(
            t[start:], position[start:], velocity[start:], omega[start:], coning[start:]
        )
        assert s.spin_rad_s == pytest.approx(12.0) and s.spin_sign == -1 and s.spin_sign_held
        assert s.descent_m_s == pytest.approx(1.5) and s.drop_m == pytest.approx(1.5)
        assert s.lateral_sway_m_s == pytest.approx(0.2, rel=0.01)
        assert s.autorotates  # 12 rad/s of one sense, 1.5 m/s down
    omega[-1, 2] = 3.0
    s = summarise_flight(t, position, velocity, omega, coning)
    assert not s.spin_sign_held and s.spin_sign == 0 and not s.autorotates


def _summary_is_its_samples(key: str, record: dict[str, Any]) -> None:
    recomputed = record_summary(record)
    assert set(record["summary"]) == {f.name for f in fields(TailSummary)} | {"autorotates"}
    for name, value in record["summary"].items():
        if name == "autorotates":
            assert value == recomputed.autorotates, key
        else:
            assert getattr(recomputed, name) == pytest.approx(value, rel=1e-9), (key, name)


def test_every_peer_record_is_whole_and_its_summary_is_its_samples() -> None:
    """Each record of the public code names its commit and the versions it ran on, the
    settings, and carries samples from which its summary recomputes exactly; so does each of
    samara's, which names its commit and its SimulationSpec (wall rule and limiter as its
    folder says)."""
    folders = load_peer_folder(PEER)
    assert "seed30" in folders[""]  # the spin-up the default suite compares
    for key, record in folders[""].items():
        assert record["solver"] == "public code"
        versions = record["versions"]
        assert len(versions["public_code_commit"]) == 40
        assert versions["taichi"] and versions["numpy"]
        assert record["settings"]["grid"] == 41 and record["settings"]["nut_fraction"] == 0.3
        _summary_is_its_samples(key, record)
        t = np.asarray(record["samples"]["t"])
        assert t[-1] == pytest.approx(record["steps"] * record["settings"]["dt_s"])
    wall = {"samara": "regularised", "samara-bounce-back": "bounce_back"}
    for sub, records in folders.items():
        for key, record in records.items() if sub else ():
            assert record["solver"] == dict(SAMARA_FOLDERS)[sub]
            assert len(record["versions"]["samara_commit"]) == 40
            spec = record["settings"]
            assert spec["mass_model"] == "paper" and spec["grid"] == 41
            assert spec["positivity"] == (sub == "samara-positivity")
            assert sub not in wall or spec["wall"] == wall[sub]
            if "refused" not in record:
                _summary_is_its_samples(f"{sub}/{key}", record)


@pytest.mark.slow
def test_seed30_spins_up_as_in_the_public_code(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    """seed30, the start of the paper's spin task, released level from rest with the
    public code's masses for 0.8 s: its tail spin (mean |ω_z| over the last 30 %, one
    sense), its drop and its height at every 0.1 s match the public code's recorded flight
    of the same mesh, within the solvers' spread (module docstring)."""
    from shared.sim import simulate

    record = _record("seed30")
    seed = natural_seed("seed30")
    _same_mesh(seed, record)
    spec = SimulationSpec(steps=record["steps"], record_every=100, mass_model="paper")
    flight = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
    ours, theirs = _samara_summary(seed, flight), record_summary(record)
    assert theirs.spin_sign_held and ours.spin_sign_held
    assert ours.spin_sign == theirs.spin_sign
    assert ours.spin_rad_s == pytest.approx(theirs.spin_rad_s, rel=SOLVER_SPREAD)
    assert ours.drop_m == pytest.approx(theirs.drop_m, rel=SOLVER_SPREAD)
    for k in range(1, 9):
        t = 0.1 * k
        z_theirs = sample_at(record, "position", t)[2]
        z_ours = flight.position[np.flatnonzero(np.abs(flight.t - t) < 1e-6)[0], 2]
        assert z_ours == pytest.approx(z_theirs, abs=SOLVER_SPREAD * -z_theirs), t


@pytest.mark.slow
def test_seed70_falls_as_far_as_the_public_code_in_its_first_0_3_s(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    """seed70 with the public code's masses falls from rest for 0.3 s as far as the public
    code's recorded flight of the same mesh had fallen at 0.3 s, to the solvers' spread: the
    lattice, the cut cells and the coupling agree on a single wing's first fall."""
    from shared.sim import simulate

    if not (PEER / "seed70.json").exists():
        pytest.skip("the public code's seed70 is not recorded in docs/data/peer (peer.md)")
    record = _record("seed70")
    seed = natural_seed("seed70")
    _same_mesh(seed, record)
    spec = SimulationSpec(steps=3000, record_every=100, mass_model="paper")
    flight = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
    theirs = -sample_at(record, "position", 0.3)[2]
    assert -flight.position[-1, 2] == pytest.approx(theirs, rel=SOLVER_SPREAD)


SINGLE_WINGS = ("seed70", "seed80", "seed90", "seed100", "seed110", "seed120", "seed130")


@pytest.mark.long
def test_the_single_wings_autorotate_where_the_public_code_makes_them(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    """The seven single-winged species for 1 s with the public code's masses: samara (with
    the positivity limiter, which lets it fly the dives past the lattice's Mach range that
    the public code flies without a check) meets the autorotation criterion on exactly the
    recorded seeds the public code meets it on. A seed samara refuses as too big for the
    lattice (the public code flies it with its tip at the border) is left out, and said."""
    from shared.errors import InfeasibleDesign
    from shared.sim import simulate

    recorded = [k for k in SINGLE_WINGS if (PEER / f"{k}.json").exists()]
    if not recorded:
        pytest.skip("no single wing recorded in docs/data/peer (docs/studies/peer.md)")
    verdicts: dict[str, tuple[bool, bool]] = {}
    for key in recorded:
        record = _record(key)
        seed = natural_seed(key)
        _same_mesh(seed, record)
        spec = SimulationSpec(
            steps=record["steps"], record_every=100, mass_model="paper", positivity=True
        )
        try:
            flight = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
        except InfeasibleDesign:
            continue
        verdicts[key] = (
            _samara_summary(seed, flight).autorotates,
            record_summary(record).autorotates,
        )
    assert verdicts
    assert {k: v[0] for k, v in verdicts.items()} == {k: v[1] for k, v in verdicts.items()}
