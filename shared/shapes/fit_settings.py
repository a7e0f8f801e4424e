"""The knobs and the outcome of Log* (:func:`shared.shapes.fitting.fit_momentum`): the
settings of a fit with the presets that name them, and what a fit returns, stage by stage."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from shared.shapes.kernels import DEFAULT_SIGMA, KernelBackend
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import DEFAULT_STEPS

SMALL_PROBLEM_PAIRS = 4_000_000
"""Face pairs below which a fit runs torch on one thread: its ops are then too small to
share, and waking a second thread costs more than the op (much more on a loaded machine)."""

ProgressFn = Callable[[int, int, float], None]
"""progress(iteration, total iterations, objective) after each L-BFGS iteration."""


@dataclass(frozen=True)
class FitSettings:
    """Settings of Log*; widths are fractions of the target's bounding-box diagonal."""

    data_weight: float = 1e4
    """λ: weight of the normalised varifold term against the kinetic energy."""
    widths: tuple[float, ...] = (0.5, 0.2, 0.08, 0.03)
    """σ_x of the varifold kernel per stage, as fractions of the target's diagonal."""
    normal_sigma: float = 0.5
    """σ_n of the orientation kernel."""
    iterations: tuple[int, ...] = (20, 20, 30, 50)
    """L-BFGS iterations per stage."""
    history: int = 20
    """L-BFGS memory."""
    sigma: float = DEFAULT_SIGMA
    steps: int = DEFAULT_STEPS
    coarse_steps: int | None = None
    """Ralston steps of every stage but the last (None: ``steps``). A coarse stage only
    warm-starts the next one, so a shorter integration serves it at a fraction of the cost;
    the last stage, and so the answer, always shoots with ``steps``."""
    backend: str | KernelBackend = "auto"
    dtype: str = "float32"
    """Precision of the optimisation (the momenta are returned as float32 either way)."""
    blend_candidates: int = 6
    """Library seeds the starting blend is made of: those whose shots lie nearest the target."""
    blend_iterations: int = 15
    """L-BFGS iterations on the blend's weights (a few dimensions: cheap)."""
    blend_width: float = 0.1
    """σ_x of the varifold kernel while the blend's weights are fitted (fraction of the
    diagonal)."""
    blend_steps: int = 5
    """Ralston steps of the shots that rank and blend the library's seeds."""
    control_points: int | tuple[int | None, ...] | None = None
    """Template vertices that carry momentum (a farthest-point sample; None: all of them),
    one count for every stage or one per stage. The others ride the geodesic without any,
    so a step costs O(N·M) instead of O(N²); the answer is still an (N, 3) momentum, zero
    off the control points, which Exp* shoots to the same shape. The kernel is wide (σ
    spans the template), so a few hundred points carry the deformations of the natural
    seeds. Farthest-point samples are nested, so a stage with more points starts exactly
    where the last one ended (its new points with zero momentum)."""
    tolerance: float = 0.0
    """A stage ends once its data term fell by less than this fraction over its last
    ``window`` iterations (0: every stage runs its full ``iterations``, scipy's own
    convergence tests included). The fall is judged against the data term's value, not
    against the stage's fall so far: that rule ends the coarse first stage while it still
    moves the shape a lot, and a shorter first stage starts the finer ones in another basin. With a tolerance, scipy's tests are off and a stage that
    L-BFGS-B ends early (a failed line search) restarts from where it got to while the
    data term still falls."""
    window: int = 5
    """Iterations over which ``tolerance`` is judged."""
    cluster_factor: float = 0.0
    """Faces of the data term merge into ``cluster_factor`` / w² clusters at width w
    (fraction of the diagonal), where that is under half of them (0: every face counts
    at every width). A wide kernel cannot tell a cluster from its faces, and the data
    term's cost falls with the square of the count."""
    first_step: float = 0.0
    """How far, as a fraction of the stage's data-term width, L-BFGS-B's first step (and its
    first after each restart) may move the shape (0: a unit step in the momentum, scipy's
    own). A step beyond the width the data term resolves makes the line search fail."""
    reach_factor: float = 0.0
    """A stage's width is at least this multiple of the measured relative distance of the
    nearest shape so far (0: the widths as given). A Gaussian kernel pulls a part of the
    shape towards the target only from within about its width; with the mean distance at
    d, many parts lie further than d off, and a width under 2 d leaves them unseen while the
    data term refines the parts already close."""
    goal: float = 0.0
    """The fit ends after the first stage whose shape lies within this relative distance
    of the target (mean surface distance over the diagonal, both ways; 0: run every stage)."""


FROM_LIBRARY = FitSettings(
    widths=(0.1, 0.04, 0.015),
    iterations=(15, 15, 60),
    blend_candidates=10,
    control_points=400,
)
"""Stages after a library start: its blend already has the target's overall shape, so the
coarsest widths are left out. Withheld from the natural library, seed71 fits to 0.80 % in
43 s, but a shape far from every blend does not: seed120, whose species has no other seed
in the library, ends at 13.5 %. :data:`UNSEEN` is the fit for any shape."""

UNSEEN = FitSettings(
    widths=(0.5, 0.25, 0.12, 0.06, 0.03, 0.015),
    iterations=(40, 40, 60, 60, 80, 80),
    control_points=(16, 32, 64, 128, 256, 512),
    blend_candidates=10,
    tolerance=0.01,
    window=5,
    goal=0.003,
    cluster_factor=60.0,
    first_step=0.25,
    reach_factor=2.0,
)
"""Coarse to fine in both the data term's width and the momentum's resolution, from the
library's nearest blend or zero momentum, whichever ends the first stage lower (a blend of
other species can sit in another basin than the target's): a wide kernel on a few control
points sees the target's overall shape, where a fine one on hundreds of points would stall
in the first local minimum; each stage runs while its data term still falls, its first
step moving the shape by a quarter of the stage's width (a unit step in the momentum
flings it far past what the data term resolves, and the line search gives up with the
stage unmoved), and the fit ends after the first stage within 0.3 % of the target (a third
of the protocol's median bar): the finest stages cost the most and, once there, move the
shape by less than that. A stage's width is never under twice the measured distance of the
nearest shape so far, which the stage starts from, and the answer is the nearest stage's:
a kernel narrower than the parts still off refines the parts already close and can draw
the surfaces apart (withheld from the library, seed10 went 2.3 % → 2.6 % in its fifth
stage at 3 % of the diagonal)."""


@dataclass(frozen=True)
class FitResult:
    """Log*'s answer: ``momentum`` (N, 3) float32 and what it cost and achieved."""

    momentum: np.ndarray
    shape: TriangleMesh
    seconds: float
    iterations: int
    data_term: float
    """Normalised varifold distance e / ⟨T, T⟩ where the answer's stage ended, at its width
    (the last stage's, where stages are not measured: no tolerance and no goal)."""
    kinetic_energy: float
    mean_distance: float
    """Symmetric mean vertex-to-surface distance between the shape and the target."""
    history: list[float] = field(default_factory=list)
    relative_distance: float = float("nan")
    """``mean_distance`` over the target's bounding-box diagonal."""
    blend: dict[str, float] = field(default_factory=dict)
    """The library blend the fit started from (key -> weight); empty without a library."""
    cpu_seconds: float = float("nan")
    """Processor time of the fit, all threads together (on a loaded machine, ``seconds``
    counts the waits; ``cpu_seconds`` / threads is the time an idle machine would take)."""
    stages: list[StageReport] = field(default_factory=list)
    """Each stage's outcome (with a tolerance or a goal: the legacy fixed schedule skips
    the extra shots)."""


@dataclass(frozen=True)
class StageReport:
    """One stage of a fit: where it ended (shot with the full steps) and what it cost."""

    name: str
    width: float
    """σ_x of the data term, fraction of the target's diagonal."""
    control_points: int
    iterations: int
    seconds: float
    relative_distance: float
    """Mean surface distance (both ways) of the stage's shape over the target's diagonal."""
