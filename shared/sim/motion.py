"""What a flight did: the autorotation criterion and the motion pattern, read off its tail.

One place for both, so that a test, the fidelity study and the docs call a flight
"autorotating" or "spinning" by the same rule. Every threshold is set from the physics of
a falling wing or from measured samaras, never from the simulated seeds it classifies:

* ``tail_fraction`` (0.3): the window. A seed released from rest needs a few of its own
  revolutions to settle into a steady spin; at the criterion's least spin (10 rad/s, 1.6
  turns a second) the last 0.3 s of a 1-s flight starts after 1.1 turns and holds half a
  turn of steady flight. A convention of the window, not a boundary between seeds.
* ``spin_rad_s`` (10 rad/s): a spin driven by the air, not a tumble. Autorotation holds a
  wing's blade sections at a working angle of attack only where the tip speed is of the order
  of the descent speed (tip-speed ratio ωR/V ≳ 0.5; samaras fly at 1–3: Azuma & Yasuda,
  J. Exp. Biol. 1989; Lee, Lee & Sohn, Exp. Fluids 2014). The library's single wings reach
  R ≈ 6–8 cm from their centre of mass at the default lattice (docs/fidelity.md, the size
  rule) and a samara descends at about 1–1.5 m/s, so ωR/V = 0.5 needs
  0.5 · 1.5 / 0.075 = 10 rad/s. Measured maples turn
  at about 100–130 rad/s (``shared.sim.fidelity.MEASURED``), far above it.
* the sign held over the whole window: a steady spin turns one way; a tumbling or fluttering
  body reverses (Field et al., Nature 1997: falling disks flutter and tumble).
* ``descent_m_s`` (1.8 m/s): a samara's slow fall. Measured samaras descend at 0.9–1.2 m/s
  (Acer palmatum 1.2, Lee, Lee & Sohn 2014; sycamore 0.97, Jung & Rezgui 2023); 1.8 m/s is
  the fastest of them with 50 % margin for a lighter, smaller simulated seed. A wing diving
  edge-first or nut-down falls at 2–5 m/s and fails it.
* ``off_centre`` (0.25): a spin "around the seed" (the paper's Fig. 8 type a, asymmetric)
  rather than "about its own centre" (type b). A mirror-symmetric seed has its centre of
  mass at its planform centre (offset 0); a single-winged samara has it near the root, half
  its span from the planform centre, so half its radius (offset 0.5). 0.25 is halfway
  between the two geometries.
* ``sway_m_s`` (0.05 m/s): an oscillating descent (type c) rather than a steady one. A
  fluttering plate swings sideways at speeds of the order of its descent (Field et al.
  1997); 0.05 m/s is 3 % of a 1.5 m/s descent, a path angle swinging by under 2°, below
  which a path reads as straight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.sim.trajectory import TAIL_FRACTION, Trajectory

PATTERNS: tuple[str, ...] = (
    "spinning around the seed",
    "spinning about its own centre",
    "oscillating descent",
    "steady descent",
)
"""The motion patterns of the paper's Fig. 8 (types a, b, c) and a plain fall."""


@dataclass(frozen=True)
class MotionCriteria:
    """The thresholds of the criterion and the classifier (module docstring: why each)."""

    tail_fraction: float = TAIL_FRACTION
    """The last share of the flight every figure averages over."""
    spin_rad_s: float = 10.0
    """The least mean |ω_z| over the tail of a spinning seed, rad/s."""
    descent_m_s: float = 1.8
    """The fastest mean descent over the tail of an autorotating seed, m/s."""
    off_centre: float = 0.25
    """Centre-of-mass offset from the planform centre (share of the seed's radius) from which
    a spin is 'around the seed'."""
    sway_m_s: float = 0.05
    """Lateral speed swings (std, m/s) from which a descent that does not spin oscillates."""


DEFAULT_CRITERIA = MotionCriteria()
"""The criteria the tests, the fidelity study and the docs use."""


@dataclass(frozen=True)
class TailMotion:
    """A flight's mean motion over its tail (SI units)."""

    descent_speed: float
    """Mean −v_z, m/s."""
    spin_rate: float
    """Mean |ω_z|, rad/s."""
    spin_sign_held: bool
    """ω_z kept one sign over the whole tail."""
    lateral_sway: float
    """Norm of the standard deviations of v_x and v_y, m/s."""


def motion_of(velocity: np.ndarray, angular_velocity: np.ndarray) -> TailMotion:
    """The mean motion of a tail's samples: ``velocity`` (n, 3) m/s and ``angular_velocity``
    (n, 3) rad/s, world frame, z up. Every reader of a flight's tail (a trajectory here, a
    recorded flight of another solver in ``services.peer``) takes its figures from this."""
    velocity = np.asarray(velocity, np.float64)
    spin_z = np.asarray(angular_velocity, np.float64)[:, 2]
    return TailMotion(
        descent_speed=float(-velocity[:, 2].mean()),
        spin_rate=float(np.abs(spin_z).mean()),
        spin_sign_held=bool(np.all(spin_z > 0) or np.all(spin_z < 0)),
        lateral_sway=float(np.linalg.norm(velocity[:, :2].std(axis=0))),
    )


def tail_motion(traj: Trajectory, criteria: MotionCriteria = DEFAULT_CRITERIA) -> TailMotion:
    """The mean motion over the last ``criteria.tail_fraction`` of ``traj``."""
    tail = traj.tail(criteria.tail_fraction)
    return motion_of(traj.velocity[tail], traj.angular_velocity[tail])


def spins(motion: TailMotion, criteria: MotionCriteria = DEFAULT_CRITERIA) -> bool:
    """A steady spin about the vertical: fast enough, one sense over the whole tail."""
    return motion.spin_sign_held and motion.spin_rate >= criteria.spin_rad_s


def autorotates(motion: TailMotion, criteria: MotionCriteria = DEFAULT_CRITERIA) -> bool:
    """The autorotation criterion: a steady spin and a samara's slow descent."""
    return spins(motion, criteria) and motion.descent_speed <= criteria.descent_m_s


def axis_offset(vertices: np.ndarray, center_of_mass: np.ndarray) -> float:
    """Horizontal distance of the centre of mass from the planform centre (the middle of the
    bounding box) over the seed's radius about its centre of mass; ``vertices`` (V, 3) and
    ``center_of_mass`` (3,) in the same units."""
    planform = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    radius = float(np.linalg.norm(vertices - center_of_mass, axis=1).max())
    return float(np.linalg.norm((planform - center_of_mass)[:2]) / radius)


def pattern(motion: TailMotion, offset: float, criteria: MotionCriteria = DEFAULT_CRITERIA) -> str:
    """One of ``PATTERNS``: a spinning seed by where its axis lies (``offset`` as
    ``axis_offset`` gives it), the others by how much they sway."""
    if spins(motion, criteria):
        return PATTERNS[0] if offset >= criteria.off_centre else PATTERNS[1]
    return PATTERNS[2] if motion.lateral_sway >= criteria.sway_m_s else PATTERNS[3]
