"""The backend seam: every registered backend keeps the contract, and a third one needs only
its own module and one registration line.

The third backend here, ``counted``, is such a module: its own backend class, fluid and cut
cells (the native kernels underneath, each call counted), registered by one line in the
``counted`` fixture. Nothing else in samara knows of it, and it flies through
``simulate``, ``Settings.kernels`` and a worker's job.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
import pytest

from shared.errors import ConfigurationError, UnknownKey
from shared.schemas import Arch, InitialCondition, SimulationSpec
from shared.sim.backends import BACKENDS, SimulatorBackend, check_kernels, register_backend
from shared.sim.backends.native import NativeBackend
from shared.sim.backends.native.cutcells import NativeCutCells
from shared.sim.backends.native.fluid import NativeFluid
from shared.sim.cutcells import CutCells, Surface
from shared.sim.fluid import Fluid
from shared.sim.testing import flat_plate, single_wing

# -- the third backend ------------------------------------------------------------------------


class CountedFluid(NativeFluid):
    """The native lattice, counting its steps."""

    backend = "counted"

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.steps = 0

    def _step(self, cuts: Any) -> None:
        self.steps += 1
        super()._step(cuts)


class CountedCutCells(NativeCutCells):
    """The native cut cells, counting their updates."""

    backend = "counted"

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.updates = 0

    def update(self, rotations: np.ndarray, params: object) -> None:
        self.updates += 1
        super().update(rotations, params)


class CountedBackend(SimulatorBackend):
    """A backend of its own: the native kernels, with every fluid and cut-cell set it makes
    and every arch it is prepared for kept in ``made`` and ``prepared``."""

    name = "counted"
    arches = ("cpu",)
    made: ClassVar[list[Any]] = []
    prepared: ClassVar[list[str]] = []

    def _missing(self) -> str | None:
        return NativeBackend().why_not("cpu")

    def _prepare(self, arch: Arch) -> str:
        self._refuse("cpu" if arch == "auto" else arch)
        self.prepared.append(arch)
        return "cpu"

    def make_fluid(self, n: int, batch: int = 1, **kw: Any) -> Fluid:
        fluid = CountedFluid(n, batch, threads=self.threads, **kw)
        self.made.append(fluid)
        return fluid

    def make_cut_cells(self, n: int, batch: int, surface: Surface, areas: np.ndarray) -> CutCells:
        cuts = CountedCutCells(n, batch, surface, areas, threads=self.threads)
        self.made.append(cuts)
        return cuts


@pytest.fixture
def counted() -> Iterator[type[CountedBackend]]:
    """The third backend, registered for one test (the one line a new backend adds)."""
    reason = NativeBackend().why_not("cpu")
    if reason is not None:
        pytest.skip(reason)
    register_backend(CountedBackend)
    CountedBackend.made.clear()
    CountedBackend.prepared.clear()
    yield CountedBackend
    BACKENDS.pop(CountedBackend.name)


def _made(kind: type) -> list[Any]:
    return [x for x in CountedBackend.made if isinstance(x, kind)]


def _fly(kernels: Any, steps: int = 30) -> Any:
    from shared.sim import simulate
    from shared.sim.simulator import RunOptions

    spec = SimulationSpec(grid=20, steps=steps, record_every=10)
    alpha = InitialCondition(euler=(0.3, 0.2, 0.1), velocity=(0.3, 0.0, -0.5))
    return simulate(single_wing(2.5), np.zeros(3), alpha, spec, options=RunOptions(kernels=kernels))


def test_a_third_backend_flies_by_name_once_registered(counted: type[CountedBackend]) -> None:
    assert check_kernels("counted") == "counted"
    mine, native = _fly("counted"), _fly("native")
    np.testing.assert_array_equal(mine.velocity, native.velocity)
    np.testing.assert_array_equal(mine.angular_velocity, native.angular_velocity)
    (fluid,), (cuts,) = _made(CountedFluid), _made(CountedCutCells)
    assert fluid.steps == cuts.updates == 30  # every step went through the seam
    assert counted.prepared == ["cpu"]


def test_a_backend_object_brings_its_own_options(counted: type[CountedBackend]) -> None:
    _fly(CountedBackend(threads=1), steps=5)
    (fluid,) = _made(CountedFluid)
    assert fluid.steps == 5 and fluid._args.threads == 1


def test_auto_takes_the_first_backend_that_runs_on_the_arch_in_use(taichi_cpu: str) -> None:
    from shared.sim.backends import resolve_kernels, select_backend

    chosen = select_backend("auto", "auto")  # Taichi, already on the CPU, answers for auto
    assert chosen.arch == taichi_cpu == "cpu"
    assert chosen.name == resolve_kernels("auto", "cpu")
    first_here = next(n for n, cls in BACKENDS.items() if cls().why_not("cpu") is None)
    assert chosen.name == first_here


def test_an_unregistered_backend_is_unknown_everywhere() -> None:
    from pydantic import ValidationError

    from shared.config import Settings

    with pytest.raises(UnknownKey, match="known: auto, native, taichi"):
        check_kernels("counted")
    with pytest.raises(ValidationError, match="unknown kernels"):
        Settings(kernels="counted")
    with pytest.raises(UnknownKey):
        _fly("counted", steps=1)


@pytest.mark.skipif(
    not __import__("shared.shapes.library", fromlist=["BUILTIN_DIR"])
    .BUILTIN_DIR.joinpath("momenta.npz")
    .exists(),
    reason="the built-in library is not built yet",
)
def test_a_workers_jobs_fly_on_its_kernels_and_threads(
    counted: type[CountedBackend], tmp_path: Any
) -> None:
    """``Settings.kernels`` and ``cpu_threads`` reach the simulator through the job path:
    ``WorkerContext.run_options`` → ``evaluate_sample`` → ``simulate``."""
    from shared.config import Settings
    from shared.schemas import DesignPoint, LossSpec, SampleSpec, ShapeWeights
    from shared.shapes.library import load_library
    from shared.spaces import sample_propeller
    from worker.context import WorkerContext
    from worker.jobs import simulate_sample

    settings = Settings(data_dir=tmp_path, kernels="counted", cpu_threads=1)
    ctx = WorkerContext(settings=settings, store=None)  # type: ignore[arg-type]
    drawn = sample_propeller(np.random.default_rng(4))
    key = load_library("builtin").keys[0]
    spec = SampleSpec(
        sample_id="s1",
        weights=ShapeWeights(weights={key: 1.0}, mode="barycentric"),
        design=DesignPoint(
            space="propeller", params={k: v for k, v in drawn.params.items() if k != "space"}
        ),
        alpha=InitialCondition(),
        simulation=SimulationSpec(grid=16, steps=20, record_every=10, dx=0.01, cells_per_unit=1.0),
        loss=LossSpec(kind="spin"),
    )
    result = simulate_sample(spec, ctx)
    assert result.status == "done", result.error
    (fluid,) = _made(CountedFluid)
    assert fluid.steps == 20 and fluid._args.threads == 1


def test_a_fluid_steps_only_its_own_backends_cut_cells(counted: type[CountedBackend]) -> None:
    plate = flat_plate(1.0, 1.0)
    surface = Surface(
        plate.vertices * 3, plate.faces, np.zeros(len(plate.vertices)), np.zeros(plate.n_faces)
    )
    fluid = NativeBackend().make_fluid(12, 1, tau=0.6)
    cuts = CountedBackend().make_cut_cells(12, 1, surface, np.array([36.0]))
    with pytest.raises(ConfigurationError, match="one backend"):
        fluid.step(cuts)


# -- the contract, on every registered backend that runs here --------------------------------


@pytest.fixture(params=[*BACKENDS, "counted"])
def backend(request: pytest.FixtureRequest) -> SimulatorBackend:
    """Each backend in turn, prepared for the CPU; skipped where it cannot run here."""
    if request.param == "counted":
        request.getfixturevalue("counted")
    chosen = BACKENDS[request.param]()
    reason = chosen.why_not("cpu")
    if reason is not None:
        pytest.skip(reason)
    assert chosen.prepare("cpu") == "cpu" and chosen.arch == "cpu"
    return chosen


def test_a_backend_says_where_it_cannot_run(backend: SimulatorBackend) -> None:
    assert BACKENDS[backend.name] is type(backend)
    assert set(backend.arches) <= {"cpu", "cuda"} and backend.arches
    assert "not on quantum" in (backend.why_not("quantum") or "")
    with pytest.raises(ConfigurationError, match="not on quantum"):
        type(backend)().prepare("quantum")  # type: ignore[arg-type]


def test_still_air_and_a_uniform_stream_stay_as_they_are(backend: SimulatorBackend) -> None:
    n = 12
    fluid = backend.make_fluid(n, 2, tau=0.6)
    assert fluid.backend == backend.name
    params = np.zeros((2, 12), np.float32)
    params[1, 3:6] = (0.02, 0.0, -0.01)  # the second simulation's far field streams
    params[:, 9:12] = (n - 1) / 2
    fluid.set_params(params)
    fluid.fill_uniform()
    for _ in range(5):
        fluid.step()
    rho, velocity = fluid.macroscopic()
    np.testing.assert_allclose(rho, 1.0, atol=1e-5)
    np.testing.assert_allclose(velocity[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(
        velocity[1], np.broadcast_to(params[1, 3:6], (n, n, n, 3)), atol=1e-5
    )
    np.testing.assert_array_equal(fluid.take_wall_load(), 0.0)
    health = fluid.health()
    assert health.shape == (2, 4) and not health[:, 3].any()


def test_a_held_plate_blocks_its_links_and_feels_the_stream(backend: SimulatorBackend) -> None:
    n = 16
    fluid = backend.make_fluid(n, 1, tau=0.6)
    params = np.zeros((1, 12), np.float32)
    params[0, 5] = 0.02  # a stream along +z, broadside on the plate
    params[0, 9:12] = n / 2 - 0.5
    fluid.set_params(params)
    fluid.fill_uniform()
    plate = flat_plate(4.0 / 3.0, 4.0 / 3.0)
    verts = plate.vertices * 3.0
    surface = Surface(verts, plate.faces, np.zeros(len(verts)), np.zeros(plate.n_faces))
    cuts = backend.make_cut_cells(n, 1, surface, np.array([64.0]))
    assert cuts.backend == backend.name
    cuts.update(np.eye(3)[None], fluid.params)
    table, mask = cuts.links(), cuts.blocked_mask()
    assert cuts.n_links == len(table.q) > 0 and cuts.n_slots == np.count_nonzero(mask)
    b, x, y, z = table.cells.T
    assert np.all(mask[b, x, y, z] >> table.directions & 1)  # every cut link is a blocked pull
    drag = 0.0
    for _ in range(8):
        fluid.step(cuts)
        drag += fluid.take_wall_load()[0, 2]
    assert drag > 0  # the stream pushes the plate along +z
