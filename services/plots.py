"""The one picture of a flight: height over time, the spin (and descent speed when known)
over time, and the ground track, drawn by matplotlib (Agg) when a picture is asked for.

``samara simulate --png`` draws it from a whole trajectory, an embedded run's
``trajectory.png`` from the best sample's stored summary.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def trajectory_png(
    path: Path,
    t: Any,
    position: Any,
    *,
    velocity: Any = None,
    angular_velocity: Any = None,
) -> None:
    """Write the picture of a flight to ``path``.

    ``t`` (n,) s; ``position`` (n, 3) m, the centre of mass; ``velocity`` and
    ``angular_velocity`` (n, 3) in m/s and rad/s, each drawn when given and as long as ``t``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(t, dtype=np.float64)
    pos = np.asarray(position, dtype=np.float64).reshape(-1, 3)
    fig, (height, rates, track) = plt.subplots(1, 3, figsize=(11, 3.3))
    height.plot(t[: len(pos)], pos[:, 2])
    height.set(xlabel="t (s)", ylabel="z (m)", title="height of the centre of mass")
    for series, label, sign in (
        (velocity, "descent speed (m/s)", -1.0),
        (angular_velocity, "ω_z (rad/s)", 1.0),
    ):
        values = None if series is None else np.asarray(series, dtype=np.float64).reshape(-1, 3)
        if values is not None and len(values) == len(t) and len(t):
            rates.plot(t, sign * values[:, 2], label=label)
    rates.set(xlabel="t (s)")
    if rates.lines:
        rates.legend(fontsize=7)
    track.plot(pos[:, 0], pos[:, 1])
    track.plot(pos[:1, 0], pos[:1, 1], "o", color="C3")
    # Drift is tiny next to the fall: equal axes keep it honest instead of magnified.
    track.set_aspect("equal", adjustable="datalim")
    track.set(xlabel="x (m)", ylabel="y (m)", title="top view (start: dot)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
