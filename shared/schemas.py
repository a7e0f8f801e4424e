"""The contracts: pydantic models shared by the REST API, the job payloads and the store.

Units are SI unless a field says otherwise: angles in rad, velocities in m/s, angular
momentum in kg·m²/s, lengths in m. Every float field refuses NaN and infinities, and every
refusal names the field.

The contracts validate the form of data and know no registry: they sit below everything
that imports them. Checks that need outside knowledge run when a validation context supplies
it (:func:`validation_context`): the seed keys of a library, the configured limits, and the
names the registries above hold (a :class:`Vocabulary`: the task kinds of
``shared.tasks.catalog``, the mass models of ``shared.sim.masses``)::

    TaskSpec.model_validate(data, context=validation_context(keys, settings.limits, vocabulary))

Where a spec enters the system (the API's request bodies, task files, the CLI's options, a
job's payload) its entry point supplies the vocabulary (``shared.tasks.vocabulary``); a spec
read back from the store was checked when it entered and is read by its form alone. The
optimiser's part of a spec is in :mod:`shared.optimizer_spec`, the base types in
:mod:`shared.contract`.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Any, Literal, Protocol

from pydantic import AfterValidator, Field, ValidationInfo, field_validator, model_validator

from shared.contract import Contract, Finite, Vec3
from shared.errors import InvalidInput
from shared.nesting import MAX_LEVELS, nest, refined_cells, spec_updates
from shared.optimizer_spec import OptimizerSpec

Arch = Literal["cpu", "cuda", "auto"]
"""Where a flight runs: the CPU, a CUDA device, or ``auto`` (a CUDA device where one
answers, else the CPU). Which kernels run there is a backend's choice
(:mod:`shared.sim.backends`)."""

WallRule = Literal["bounce_back", "regularised"]
"""How a cell fills a pull along a cut link (docs/fidelity.md §1, "walls"):
``bounce_back``, half-way moving-wall bounce-back (the cell's own outgoing f_ī plus the
wall-velocity term); ``regularised``, f_i rebuilt from the cell's own ρ and
non-equilibrium stress P at the wall's velocity at the hit point (the public code's rule:
no-slip imposed at the cell, the stress kept)."""

ARBITRARY_WEIGHT_SUM_MAX = 2.0
"""The paper's "arbitrary combination": each weight in [0, 1], their sum at most 2 (the
default cap; a task may set its own, as the paper's Sec. 9.3–9.5 do)."""

WEIGHT_SUM_CEILING = 64.0
"""The largest cap of an arbitrary weight sum accepted: the most bases a task may name."""


class Vocabulary(Protocol):
    """The names the registries above the contracts hold, for a validation context.

    Each method returns quietly for a known name and raises a ValueError (an
    :class:`~shared.errors.UnknownKey`) naming the known ones otherwise, so that a refusal
    reads as before wherever the spec entered."""

    def check_task_kind(self, kind: str) -> None:
        """A design task's kind (``shared.tasks.catalog.TASKS``)."""
        ...

    def check_mass_model(self, name: str) -> None:
        """A mass model's name (``shared.sim.masses.MASS_MODELS``)."""
        ...


def _vocabulary(info: ValidationInfo | None) -> Vocabulary | None:
    context = info.context if info is not None else None
    return (context or {}).get("vocabulary")


def _at_default_sum(cap: float) -> bool:
    return cap == ARBITRARY_WEIGHT_SUM_MAX


WeightSumCap = Annotated[
    Finite,
    # Left out of dumps at the default, so that stored and sent weights and specs read as
    # before (and the optimiser state's fingerprint stays).
    Field(gt=0, le=WEIGHT_SUM_CEILING, exclude_if=_at_default_sum),
]
"""The cap of an arbitrary weight sum."""


class WeightMode(StrEnum):
    """How the weights of the bases combine their momenta (paper Sec. 5.4)."""

    barycentric = "barycentric"
    arbitrary = "arbitrary"


def _check_seed_keys(names: Any, seed_keys: Any) -> None:
    """:class:`InvalidInput` (a ValueError) naming ``names`` outside ``seed_keys``."""
    if seed_keys is None:
        return
    unknown = sorted(set(names) - set(seed_keys))
    if unknown:
        raise InvalidInput(f"unknown seed keys: {', '.join(unknown)}")


class ShapeWeights(Contract):
    """A point of the shape space: weights over named library seeds."""

    weights: dict[str, Finite] = Field(min_length=1, description="seed key -> weight")
    mode: WeightMode = WeightMode.arbitrary
    sum_max: WeightSumCap = Field(
        ARBITRARY_WEIGHT_SUM_MAX, description="arbitrary mode: the cap of the weights' sum"
    )

    @model_validator(mode="after")
    def _check_bounds(self, info: ValidationInfo) -> ShapeWeights:
        values = list(self.weights.values())
        if self.mode is WeightMode.barycentric:
            if any(w < 0 for w in values):
                raise ValueError("barycentric weights must be >= 0")
            if sum(values) <= 0:
                raise ValueError("barycentric weights must not all be zero")
        else:
            if any(w < 0 or w > 1 for w in values):
                raise ValueError("arbitrary weights must each lie in [0, 1]")
            if sum(values) > self.sum_max + 1e-9:
                raise ValueError(f"arbitrary weights must sum to at most {self.sum_max:g}")
        self.check_keys((info.context or {}).get("seed_keys") if info else None)
        return self

    def check_keys(self, seed_keys: Any) -> None:
        """Refuse weights on seeds the library lacks (None: no library to check against)."""
        _check_seed_keys(self.weights, seed_keys)

    def coefficients(self) -> dict[str, float]:
        """The factors applied to each base's momentum (barycentric ones normalised)."""
        if self.mode is WeightMode.barycentric:
            total = sum(self.weights.values())
            return {k: w / total for k, w in self.weights.items()}
        return dict(self.weights)


class InitialCondition(Contract):
    """α: the seed's state at release, in SI units."""

    euler: Vec3 = (0.0, 0.0, 0.0)
    """Orientation as intrinsic x-y-z Euler angles, rad."""
    velocity: Vec3 = (0.0, 0.0, 0.0)
    """Linear velocity of the centre of mass, m/s."""
    angular_momentum: Vec3 = (0.0, 0.0, 0.0)
    """Angular momentum about the centre of mass, kg·m²/s (world frame)."""


LIBRARY_NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,199}$"
"""A seed library's name: one path component, never ``.``, ``..`` or a hidden file, so that a
name from a request can only select a library inside the search folders."""

LibraryName = Annotated[str, Field(min_length=1, max_length=200, pattern=LIBRARY_NAME_PATTERN)]

LIBRARY_REF_PATTERN = r"^(sha256:[0-9a-f]{64}|[A-Za-z0-9_][A-Za-z0-9_.\-]{0,199})$"
"""A library reference: a name (:data:`LIBRARY_NAME_PATTERN`), or ``sha256:`` and the
digest of a library registered by content (``samara library push``;
``shared.shapes.archive``)."""

LibraryRef = Annotated[str, Field(min_length=1, max_length=200, pattern=LIBRARY_REF_PATTERN)]

DISPLAY_NAME_PATTERN = r"^[^\x00-\x1f\x7f]+$"
"""A label shown to people: any text but control characters (Postgres refuses NUL in text)."""

MAX_DX_M = 1.0
"""Largest lattice spacing accepted: a metre-sized cell is past any seed."""

MAX_DT_S = 1.0
"""Largest time step accepted, s."""


class PrototypeMasses(Contract):
    """The masses of a built prototype (mass model ``prototype``): a nut of clay, a paper
    wing and a steel wire along its leading edge, in SI units; points in template units of
    the shot shape's own frame. The seed's mass is their sum, not ``seed_mass``."""

    nut_mass: Finite = Field(gt=0, description="the nut, a point, kg")
    nut_at: Vec3 = Field((0.0, 0.0, 0.0), description="where the nut is, template units")
    leaf_density: Finite = Field(
        ge=0, description="areal density of the wing (its surface area, one side), kg/m²"
    )
    wire_from: Vec3 = Field((0.0, 0.0, 0.0), description="one end of the wire, template units")
    wire_to: Vec3 = Field((0.0, 0.0, 0.0), description="its other end, template units")
    wire_density: Finite = Field(0.0, ge=0, description="the wire's mass per length, kg/m")


_Block = Annotated[int, Field(ge=2)]
"""A finer level's block: nodes of its parent along an edge."""


class SimulationSpec(Contract):
    """Physical and numerical settings of one flight simulation (docs/architecture.md §5 defaults)."""

    grid: int = Field(41, ge=8, le=512, description="lattice edge in cells (cubic grid)")
    steps: int = Field(10_000, ge=1, le=10_000_000, description="lattice steps to run")
    dx: Finite = Field(0.005, gt=0, le=MAX_DX_M, description="lattice spacing, m")
    dt: Finite = Field(1e-4, gt=0, le=MAX_DT_S, description="time step, s")
    air_density: Finite = Field(1.29, gt=0, description="kg/m³")
    viscosity: Finite = Field(1.5e-5, gt=0, description="kinematic viscosity, m²/s")
    gravity: Finite = Field(9.8, ge=0, description="m/s² along -z")
    seed_mass: Finite = Field(5e-4, gt=0, description="total mass of the seed, kg")
    nut_fraction: Finite = Field(0.3, ge=0, le=1, description="share of the mass in the nut")
    vein_fraction: Finite = Field(
        0.0,
        ge=0,
        lt=1,
        description="share of the shell's mass on its leading-edge vein, for seeds that "
        "name one (0: the uniform shell of docs/architecture.md §5)",
    )
    cells_per_unit: Finite = Field(3.0, gt=0, description="lattice cells per template unit")
    record_every: int = Field(100, ge=1, description="trajectory sample every k steps")
    mach_limit: Finite = Field(0.4, gt=0, le=1, description="refuse/abort above this Mach")
    smagorinsky: Finite = Field(
        0.0,
        ge=0,
        le=1,
        description="Smagorinsky constant of the lattice's subgrid eddy viscosity (0: none, "
        "the molecular viscosity everywhere; docs/studies/mass-models.md)",
    )
    positivity: bool = Field(
        False,
        description="positivity limiter: scale a cell's non-equilibrium stress down where a "
        "distribution rebuilt from it would be negative (no effect where none would be; "
        "docs/studies/mass-models.md)",
    )
    wall: WallRule = Field(
        "regularised",
        description="how a cut link's pull is filled: regularised (the cell's own density and "
        "stress at the wall's velocity, the public code's rule; the default: bounce-back "
        "leaves cells in sub-cell creases undamped, docs/studies/divergence.md) or "
        "bounce_back (half-way, moving wall; docs/fidelity.md §1)",
    )
    mass_model: str = Field(
        "shell",
        max_length=64,
        description="how the mass is spread over the shape: shell, paper, natural or "
        "prototype (shared.sim.masses)",
    )
    prototype: PrototypeMasses | None = Field(
        None, description="the masses of the prototype mass model (only with it)"
    )
    arch: Arch = "cpu"
    levels: int = Field(
        1,
        ge=1,
        le=MAX_LEVELS,
        description="nested lattice levels: each one past the first halves the spacing and "
        "time step over a centred cube (shared.nesting, docs/studies/refinement.md)",
    )
    level_cells: _Block | tuple[_Block, ...] | Literal["fit"] | None = Field(
        None,
        description="nodes of its parent each finer level covers along an edge, even: one "
        "number for every finer level, or one a finer level, coarsest first (None: the "
        "largest even number up to half the grid; fit: the finest the fewest that hold the "
        "seed by the size rule at launch, each coarser one the fewest that hold its child, "
        "docs/studies/refinement.md §1.1, §3.3)",
    )

    @field_validator("mass_model")
    @classmethod
    def _known_mass_model(cls, name: str, info: ValidationInfo) -> str:
        vocabulary = _vocabulary(info)
        if vocabulary is not None:
            vocabulary.check_mass_model(name)  # UnknownKey (a ValueError) naming the models
        return name

    @model_validator(mode="after")
    def _prototype_masses_with_their_model(self) -> SimulationSpec:
        if self.mass_model == "prototype" and self.prototype is None:
            raise InvalidInput(
                "the prototype mass model needs prototype masses: nut_mass, leaf_density "
                "and optionally a wire (wire_from, wire_to, wire_density)"
            )
        if self.mass_model != "prototype" and self.prototype is not None:
            raise InvalidInput(
                f"prototype masses go with the prototype mass model, not {self.mass_model!r}"
            )
        return self

    @model_validator(mode="after")
    def _levels_fit(self) -> SimulationSpec:
        # InvalidInput naming what does not fit; fit: the least it gives (a margin of 2 a side)
        nest(self.grid, self.levels, 4 if self.level_cells == "fit" else self.level_cells)
        return self

    @model_validator(mode="after")
    def _check_limits(self, info: ValidationInfo) -> SimulationSpec:
        self.check_limits((info.context or {}).get("limits") if info else None)
        return self

    def check_limits(self, limits: Any) -> None:
        """Refuse a grid, steps or cost past the configured limits (None: no limits)."""
        if limits is None:
            return
        if self.grid > limits.max_grid:
            raise InvalidInput(f"grid {self.grid} exceeds the limit {limits.max_grid}")
        if self.steps > limits.max_steps:
            raise InvalidInput(f"steps {self.steps} exceed the limit {limits.max_steps}")
        if self.cost > limits.max_cost:
            raise InvalidInput(
                f"cost (cell updates) {self.cost:.3g} exceeds the limit {limits.max_cost:.3g}"
            )

    @property
    def cost(self) -> float:
        """The cell updates one run of this spec performs (fit: the largest blocks it takes)."""
        return float(spec_updates(self.grid, self.levels, self.level_cells)) * self.steps

    def refined(self, factor: float, limits: Any = None) -> SimulationSpec:
        """The same flight on a lattice ``factor`` times finer in space and time.

        The box, the seed's size, the flight's duration and the sampling times stay; dx and
        dt shrink together, so lattice velocities (the Mach number) stay too, while
        τ − 0.5 grows by ``factor``. The cost grows by ``factor``⁴. A factor that is not a
        whole number (1.5: 41³ → 61³) must still give whole numbers of cell gaps, steps and
        steps between samples. ``limits`` as for validation.
        """
        if not (math.isfinite(factor) and factor >= 1):
            raise InvalidInput(f"refinement factor {factor} must be at least 1")
        counts = {
            "grid": (self.grid - 1) * factor,
            "steps": self.steps * factor,
            "record_every": self.record_every * factor,
        }
        for name, value in counts.items():
            if abs(value - round(value)) > 1e-9:
                raise InvalidInput(
                    f"refinement factor {factor} gives {value:g} for {name} "
                    f"({getattr(self, name)} × {factor}); it must give a whole number"
                )
        finer = self.model_dump() | {
            "grid": round(counts["grid"]) + 1,
            "dx": self.dx / factor,
            "dt": self.dt / factor,
            "cells_per_unit": self.cells_per_unit * factor,
            "steps": round(counts["steps"]),
            "record_every": round(counts["record_every"]),
            "level_cells": refined_cells(self.level_cells, factor),
        }
        return SimulationSpec.model_validate(finer, context={"limits": limits})


class UniformBox(Contract):
    """A uniform distribution over an axis-aligned box of 3-vectors."""

    low: Vec3 = (0.0, 0.0, 0.0)
    high: Vec3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _ordered(self) -> UniformBox:
        for axis, (lo, hi) in enumerate(zip(self.low, self.high, strict=True)):
            if lo > hi:
                raise ValueError(f"low[{axis}] = {lo} is above high[{axis}] = {hi}")
        return self


class AlphaDistribution(Contract):
    """p(α): independent uniform boxes for Euler angles, velocity and angular momentum."""

    euler: UniformBox = UniformBox()
    velocity: UniformBox = UniformBox()
    angular_momentum: UniformBox = UniformBox()


def _known_task_kind(kind: str, info: ValidationInfo) -> str:
    vocabulary = _vocabulary(info)
    if vocabulary is not None:
        vocabulary.check_task_kind(kind)  # UnknownKey (a ValueError) naming the known kinds
    return kind


TaskKind = Annotated[str, Field(min_length=1, max_length=64), AfterValidator(_known_task_kind)]
"""A design task's name; a validation context's vocabulary checks it against the one
registry, ``shared.tasks.catalog.TASKS``."""


class LossTerm(Contract):
    """One term of a custom loss: a coefficient times a named quantity of the flight."""

    term: str = Field(min_length=1, max_length=64)
    coefficient: Finite = 1.0


LossForm = Literal["instant", "steady"]
"""Which loss of a paper task: ``instant``, the paper's (read at one instant of the flight,
e.g. |ω_z| at the end), or ``steady``, its average over the flight's tail (the mean |ω_z|
over the last 30 %), which one instant of a wobble does not swing."""


class LossSpec(Contract):
    """Which loss a sample's trajectory is scored with."""

    kind: TaskKind
    terms: list[LossTerm] = Field(default_factory=list, max_length=32)
    form: LossForm = "instant"


class TaskSpec(Contract):
    """A design task as submitted: bases, weight mode, p(α), simulation, loss, optimiser."""

    name: str = Field("task", min_length=1, max_length=200, pattern=DISPLAY_NAME_PATTERN)
    kind: TaskKind
    library: LibraryRef = "builtin"
    bases: list[str] = Field(min_length=1, max_length=64)
    mode: WeightMode = WeightMode.barycentric
    weight_sum_max: WeightSumCap = Field(
        ARBITRARY_WEIGHT_SUM_MAX,
        description="arbitrary mode: the cap of the weights' sum (the paper's 2 by default)",
    )
    initial_weights: dict[str, Finite] | None = None
    alpha: AlphaDistribution | None = Field(None, description="None: the task kind's default")
    simulation: SimulationSpec | None = Field(None, description="None: the task kind's default")
    loss_terms: list[LossTerm] = Field(default_factory=list, max_length=32)
    loss_form: LossForm = Field(
        "instant", description="a paper task's loss: the paper's instant one or its steady form"
    )
    optimizer: OptimizerSpec = Field(default_factory=OptimizerSpec)
    max_failures: int = Field(20, ge=0, description="failed samples tolerated before failing")

    @field_validator("bases")
    @classmethod
    def _unique_bases(cls, bases: list[str]) -> list[str]:
        if len(set(bases)) != len(bases):
            raise ValueError("bases must be unique")
        return bases

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> TaskSpec:
        _check_seed_keys(self.bases, (info.context or {}).get("seed_keys") if info else None)
        if self.initial_weights is not None:
            extra = sorted(set(self.initial_weights) - set(self.bases))
            if extra:
                raise ValueError(f"initial_weights name seeds not in bases: {', '.join(extra)}")
            ShapeWeights(weights=self.initial_weights, mode=self.mode, sum_max=self.weight_sum_max)
        if self.mode is WeightMode.barycentric and not _at_default_sum(self.weight_sum_max):
            raise ValueError("weight_sum_max applies to the arbitrary mode only")
        if self.kind == "custom" and not self.loss_terms:
            raise ValueError("a custom task needs at least one loss term")
        if self.kind != "custom" and self.loss_terms:
            raise ValueError("loss_terms are only allowed for kind 'custom'")
        if self.kind == "custom" and self.loss_form != "instant":
            raise ValueError(
                "loss_form applies to the paper's tasks; a custom task weighs its own terms"
            )
        if self.simulation is not None and self.simulation.vein_fraction > 0:
            # shape-space seeds are shot from momenta and name no vein vertices
            raise ValueError("simulation.vein_fraction must be 0: shape-space seeds have no vein")
        return self

    def check_library(self, seed_keys: Any) -> None:
        """Refuse bases the library lacks, as validation with ``seed_keys`` in its context
        does, for a spec already validated without it."""
        try:
            _check_seed_keys(self.bases, seed_keys)
        except InvalidInput as exc:
            raise InvalidInput(f"bases: {exc}") from None


OptimizerRole = Literal["center", "probe"]
"""What a sample an optimiser asks for is: its iteration's centre, or a probe around it."""

SampleRole = Literal[OptimizerRole, "study", "oneoff"]
"""A sample's role: an optimiser's, a study's, or a one-off simulation's."""

DesignSpaceName = Literal["ffd", "propeller"]


class DesignPoint(Contract):
    """A shape of a baseline design space (paper Table 1) instead of the shape space.

    ``ffd``: the shape of the sample's weights moved by a cage (``cage_low`` (3,),
    ``cage_size``, ``displacements`` (n, n, n, 3), template units); ``propeller``: the CAD
    family's ``blades``, ``angle_of_attack`` (rad), ``major``, ``minor`` (the weights are
    then unused). ``shared.spaces`` makes them; the worker rebuilds the mesh from them.
    """

    space: DesignSpaceName
    params: dict[str, Any] = Field(default_factory=dict)


class SampleSpec(Contract):
    """The payload of one job: everything a worker needs to shoot and simulate a sample."""

    task_id: str | None = None
    sample_id: str
    iteration: int = Field(0, ge=0)
    role: SampleRole = "probe"
    library: str = Field(
        "builtin", description="builtin, or sha256:<digest> of a library registered by content"
    )
    weights: ShapeWeights
    alpha: InitialCondition
    simulation: SimulationSpec
    loss: LossSpec
    design: DesignPoint | None = Field(None, description="a baseline design space's shape")


class OneOffSimulation(Contract):
    """One flight of one shape, outside any task: what a one-off simulation asks for."""

    library: LibraryRef = "builtin"
    weights: ShapeWeights
    alpha: InitialCondition = InitialCondition()
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)
    loss: LossSpec = Field(default_factory=lambda: LossSpec(kind="descent"))


TaskStatus = Literal["pending", "running", "paused", "done", "failed", "cancelled"]
FINAL_TASK_STATUSES: frozenset[str] = frozenset({"done", "failed", "cancelled"})
"""A task in one of these states is never driven again."""

SampleStatus = Literal["queued", "running", "done", "diverged", "failed"]
FINAL_SAMPLE_STATUSES: frozenset[str] = frozenset({"done", "diverged", "failed"})
"""A sample in one of these states is never written again."""


class TrajectorySummary(Contract):
    """A down-sampled flight: times (s) and centre-of-mass positions (m)."""

    t: list[float] = Field(default_factory=list)
    position: list[tuple[float, float, float]] = Field(default_factory=list)
    angular_velocity: list[tuple[float, float, float]] = Field(default_factory=list)


INFEASIBLE_METRIC = "infeasible"
"""The metric (1.0) of a sample refused as an :class:`~shared.errors.InfeasibleDesign`: its
status is ``failed`` and its error the reason, yet like a diverged flight it tells about the
design, not about the system; optimisers see it as infeasible and the task's failure count
leaves it out."""

SHAPE_INFEASIBLE_METRIC = "infeasible_shape"
"""The metric (1.0) beside :data:`INFEASIBLE_METRIC` where the refusal is the shape's own (too
big for the lattice, self-intersecting), whatever the launch: the same design under another
launch is refused again. A launch above the Mach limit is not: another launch may fly."""


class SampleResult(Contract):
    """What a worker reports for one sample."""

    sample_id: str
    status: SampleStatus
    loss: float | None = None
    metrics: dict[str, float] = Field(default_factory=dict)
    trajectory: TrajectorySummary | None = None
    timings: dict[str, float] = Field(default_factory=dict, description="stage -> seconds")
    worker: str | None = None
    error: str | None = None


def validation_context(
    seed_keys: Any = None, limits: Any = None, vocabulary: Vocabulary | None = None
) -> dict[str, Any]:
    """The context dict that enables the library-, limit- and registry-aware checks."""
    ctx: dict[str, Any] = {}
    if seed_keys is not None:
        ctx["seed_keys"] = seed_keys
    if limits is not None:
        ctx["limits"] = limits
    if vocabulary is not None:
        ctx["vocabulary"] = vocabulary
    return ctx
