"""The CPU simulation kernels in C (``lbm.c``, ``levels.c``, ``cut.c``), built on first use
and cached.

Same physics and the same storage layout as the Taichi kernels of
:mod:`shared.sim.backends.taichi` (see :mod:`shared.sim.backends.taichi.stream` for the
arrays); the C versions exist because Taichi's
CPU backend leaves the vector units idle in the stream–collide loop, and because a Taichi
launch from Python costs tens of microseconds, several times per step. Arrays are numpy,
C-contiguous, and passed by pointer; every function here checks dtypes and sizes first.
"""

from __future__ import annotations

import ctypes
import weakref
from pathlib import Path

import numpy as np

from shared.errors import ConfigurationError
from shared.native import NativeLibrary
from shared.sim.lattice import LINE_TABLE, VELOCITIES

SOURCE_DIR = Path(__file__).resolve().parent
"""Where the C sources live."""

COMPILE_FLAGS: tuple[str, ...] = (
    # No finite-math flags: the health kernel must see NaN and infinity as they are.
    "-fno-trapping-math",
    "-fno-math-errno",
    "-ffp-contract=fast",
)
"""gcc flags of the simulation library, beyond :data:`shared.native.BASE_FLAGS`."""

_ptr, _i32, _f32 = ctypes.c_void_p, ctypes.c_int, ctypes.c_float


def _declare(lib: ctypes.CDLL) -> None:
    for sfx in ("f16", "f32"):
        fn = getattr(lib, f"samara_lbm_stream_{sfx}")
        fn.argtypes = [_i32, _i32, _ptr, _ptr, _ptr, _ptr, _ptr, _f32, _f32, _i32, _f32, _i32]
        fn.argtypes += [_i32, _i32]
        fn.restype = _i32
        fn = getattr(lib, f"samara_level_ghosts_{sfx}")
        fn.argtypes = [_i32, _i32, _ptr, _ptr, _ptr, _ptr, _f32, _f32, _i32, _i32, _ptr, _ptr]
        fn.argtypes += [_f32, _ptr, _f32, _f32, _i32, _i32]
        fn.restype = _i32
        fn = getattr(lib, f"samara_level_restrict_{sfx}")
        fn.argtypes = [_i32, _i32, _ptr, _ptr, _i32, _i32, _ptr, _ptr, _ptr, _ptr, _f32, _f32]
        fn.argtypes += [_ptr, _f32, _i32, _i32, _i32]
        fn.restype = _i32
        fn = getattr(lib, f"samara_level_flux_{sfx}")
        fn.argtypes = [_i32, _i32, _ptr, _ptr, _i32, _i32, _i32, _f32, _f32, _ptr, _i32]
        fn.restype = _i32
        fn = getattr(lib, f"samara_lbm_walls_{sfx}")
        fn.argtypes = [_i32, _i32, _ptr, _ptr, _ptr, _ptr, _ptr, _i32, _ptr, _ptr, _ptr]
        fn.argtypes += [_i32, _f32, _f32, _i32, _f32, _i32, _i32, _ptr]
        fn.restype = _i32
    lib.samara_level_reflux.argtypes = [_i32, _i32, _ptr, _i32, _i32, _ptr, _ptr, _i32]
    lib.samara_level_flux_sum.argtypes = [_i32, _i32, _ptr, _ptr]
    lib.samara_lbm_health.argtypes = [_i32, _i32, _ptr, _ptr]
    lib.samara_lbm_velocity.argtypes = [_i32, _ptr]
    lib.samara_cut_links.argtypes = [_i32, _i32, _ptr, _ptr, _ptr, _ptr, _ptr, _i32, _ptr]
    lib.samara_cut_links.argtypes += [_ptr, _i32, _ptr, _ptr, _ptr, _ptr, _i32, _ptr]
    lib.samara_cut_work_new.restype = _ptr
    lib.samara_cut_work_new.argtypes = []
    lib.samara_cut_work_free.restype = None
    lib.samara_cut_work_free.argtypes = [_ptr]
    lib.samara_cut_line.argtypes = [_i32, _ptr]
    lib.samara_cut_slots.argtypes = [_i32, _i32, _ptr, _ptr, _ptr, _ptr, _i32, _i32, _ptr]
    lib.samara_cut_slots.argtypes += [_ptr, _ptr, _ptr]
    # The C velocity table must be the Python one: cut masks index it bit by bit.
    out = np.zeros(3, np.int32)
    for i, c in enumerate(VELOCITIES):
        lib.samara_lbm_velocity(i, out.ctypes.data)
        if tuple(int(v) for v in out) != c:
            raise ConfigurationError(f"native velocity {i} is {tuple(out)}, expected {c}")
    # The C line table is compiled in (its projections fold); it must be the Python one.
    row = np.zeros(7, np.int32)
    for li, line in enumerate(LINE_TABLE):
        lib.samara_cut_line(li, row.ctypes.data)
        if tuple(int(v) for v in row) != line:
            raise ConfigurationError(f"native line {li} is {tuple(row)}, expected {line}")


LIBRARY = NativeLibrary(
    "sim",
    SOURCE_DIR,
    ("lbm.c", "levels.c", "cut.c"),
    ("kernels.h", "rebuild.h", "convert.h", "per_type.h", "lbm_body.h", "levels_body.h"),
    COMPILE_FLAGS,
    _declare,
)
"""The simulation kernel library."""


def available() -> bool:
    """Whether the kernels can be built and loaded here."""
    return LIBRARY.available()


def _p(a: np.ndarray, dtype: type, size: int | None = None) -> int:
    """Pointer of a contiguous array of this dtype (and size), else a ConfigurationError."""
    if a.dtype != dtype or not a.flags.c_contiguous or (size is not None and a.size < size):
        raise ConfigurationError(
            f"native kernel argument: need contiguous {np.dtype(dtype).name}"
            + (f" of at least {size} values" if size is not None else "")
            + f", got {a.dtype.name} {a.shape}"
        )
    return int(a.ctypes.data)


def _ok(status: int, what: str) -> None:
    if status != 0:
        raise MemoryError(f"native {what} kernel could not allocate its work buffers")


StateArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(src32, src16, dst32, dst16, params): one step's read and write state and parameters."""


class LatticeArgs:
    """The fixed arguments of one lattice (sizes, relaxation, storage) for the C calls."""

    def __init__(
        self,
        batch: int,
        n: int,
        tau: float,
        smag: float,
        positivity: bool,
        wall_rule: int,
        p_scale: float,
        half: bool,
        periodic: bool,
        threads: int | None,
        border: int = 0,
    ) -> None:
        self.batch, self.n, self.tau, self.smag, self.p_scale = batch, n, tau, smag, p_scale
        self.positivity, self.wall_rule = int(positivity), int(wall_rule)
        self.p_dtype: type = np.float16 if half else np.float32
        self.periodic, self.threads = int(periodic), int(threads or 0)
        self.border = int(border)
        """Rows at each edge of x and y that :meth:`stream` leaves alone (a finer level's
        ghost layer, filled by :class:`CouplingArgs`)."""
        self.total = batch * n**3
        self.sfx = "f16" if half else "f32"
        lib = LIBRARY.load()
        self._stream = getattr(lib, f"samara_lbm_stream_{self.sfx}")
        self._walls = getattr(lib, f"samara_lbm_walls_{self.sfx}")
        self._health = lib.samara_lbm_health

    def bind(self, arrays: StateArrays) -> tuple[int, ...]:
        """The leading arguments of every lattice kernel for these arrays: sizes, then
        checked pointers. Bind once and reuse while the arrays live: the checks cost more
        than a small kernel call."""
        src32, src16, dst32, dst16, params = arrays
        t, pd = self.total, self.p_dtype
        return (
            self.batch,
            self.n,
            _p(src32, np.float32, 4 * t),
            _p(src16, pd, 6 * t),
            _p(dst32, np.float32, 4 * t),
            _p(dst16, pd, 6 * t),
            _p(params, np.float32, 12 * self.batch),
        )

    def stream(self, bound: tuple[int, ...]) -> None:
        """Stream–collide every cell of the :meth:`bind`-ed state, walls ignored (then
        :meth:`walls` for the cut cells)."""
        status = self._stream(
            *bound,
            self.tau,
            self.smag,
            self.positivity,
            self.p_scale,
            self.periodic,
            self.border,
            self.threads,
        )
        _ok(status, "stream")

    def walls(
        self,
        bound: tuple[int, ...],
        n_slots: int,
        slot_cell: np.ndarray,
        slot_mask: np.ndarray,
        slot_q: np.ndarray,
        wall_load: np.ndarray,
    ) -> None:
        """Redo the ``n_slots`` cut cells by the wall rule; add their load to ``wall_load``."""
        status = self._walls(
            *bound,
            n_slots,
            _p(slot_cell, np.int32, 4 * n_slots),
            _p(slot_mask, np.int32, n_slots),
            _p(slot_q, np.float32, 27 * n_slots),
            self.wall_rule,
            self.tau,
            self.smag,
            self.positivity,
            self.p_scale,
            self.periodic,
            self.threads,
            _p(wall_load, np.float64, 6 * self.batch),
        )
        _ok(status, "wall")

    def health(self, m32: np.ndarray, out: np.ndarray) -> None:
        """out (B, 4) float64: min ρ, max ρ, max |v|², count of non-finite cells."""
        self._health(
            self.batch,
            self.n**3,
            _p(m32, np.float32, 4 * self.total),
            _p(out, np.float64, 4 * self.batch),
        )


LevelArrays = tuple[np.ndarray, np.ndarray]
"""(m32, m16): one stored state of a level."""


class CouplingArgs:
    """The coupling of a finer level (:class:`LatticeArgs` ``fine``, its block from parent
    node ``lo``) to its parent (``coarse``), for the C calls of ``levels.c``."""

    def __init__(self, coarse: LatticeArgs, fine: LatticeArgs, lo: int) -> None:
        if coarse.sfx != fine.sfx or coarse.batch != fine.batch:
            raise ConfigurationError("coupled levels need the same storage and batch")
        self.coarse, self.fine, self.lo = coarse, fine, int(lo)
        self.cells = (fine.n - 2) // 2
        lib = LIBRARY.load()
        self._ghosts = getattr(lib, f"samara_level_ghosts_{coarse.sfx}")
        self._restrict = getattr(lib, f"samara_level_restrict_{coarse.sfx}")
        self._flux = getattr(lib, f"samara_level_flux_{coarse.sfx}")
        self._reflux = lib.samara_level_reflux
        self._flux_sum = lib.samara_level_flux_sum
        shell = self.cells + 2
        self.flux = np.zeros((coarse.batch, shell, shell, shell, 4), np.float64)
        """The interface's exchange of one parent step, per parent node around the block
        (``levels.c``: samara_level_flux)."""
        self._sum, self._corr, self._applied, self._carry = (
            np.zeros((coarse.batch, 4), np.float64) for _ in range(4)
        )

    def _state(self, args: LatticeArgs, arrays: LevelArrays) -> tuple[int, int]:
        m32, m16 = arrays
        return _p(m32, np.float32, 4 * args.total), _p(m16, args.p_dtype, 6 * args.total)

    def ghosts(
        self,
        before: LevelArrays,
        after: LevelArrays,
        theta: float,
        fine: LevelArrays,
        ratio: float,
        shift: np.ndarray,
        every: bool = False,
        theta_p: float | None = None,
        strain: float = 0.0,
    ) -> None:
        """Fill the finer level's ghost layer (``every``: all its nodes) in ``fine`` from
        the parent at its time t + ``theta``, between ``before`` (t) and ``after`` (t + 1);
        its stress at t + ``theta_p`` (None: ``theta``). ``strain``: the finer level's P
        over ρS at a uniform strain rate, for the face ghosts' stress to follow the finer
        level's own velocities (``levels.c``; 0: the parent's stress alone)."""
        c, f = self.coarse, self.fine
        status = self._ghosts(
            c.batch,
            c.n,
            *self._state(c, before),
            *self._state(c, after),
            float(theta),
            float(theta if theta_p is None else theta_p),
            f.n,
            self.lo,
            *self._state(f, fine),
            float(ratio),
            _p(shift, np.float32, 3 * c.batch),
            c.p_scale,
            float(strain),
            int(every),
            c.threads,
        )
        _ok(status, "level ghost")

    def restrict(
        self,
        coarse: LevelArrays,
        fine: LevelArrays,
        ratio: float,
        shift: np.ndarray,
        earlier: LevelArrays | None = None,
        p_mix: float = 0.0,
        order: int = 4,
        stress: bool = True,
    ) -> None:
        """The parent's covered nodes in ``coarse`` from the finer level's nodes in ``fine``
        by the filter of ``order`` 4 (cubic, four nodes an axis) or 2 (the children's mean):
        ρ, ρv* and P, the stress scaled by ``ratio`` and mixed with ``p_mix`` of the finer
        level's ``earlier`` state; ``stress`` False: ρ and ρv* only, each node keeping the
        stress of the parent's own collision."""
        if order not in (2, 4):
            raise ConfigurationError(f"restriction order {order}: 2 or 4")
        c, f = self.coarse, self.fine
        status = self._restrict(
            c.batch,
            c.n,
            *self._state(c, coarse),
            f.n,
            self.lo,
            *self._state(f, fine),
            *self._state(f, fine if earlier is None else earlier),
            float(p_mix),
            float(ratio),
            _p(shift, np.float32, 3 * c.batch),
            c.p_scale,
            int(order),
            int(bool(stress)),
            c.threads,
        )
        _ok(status, "level restriction")

    def exchange(self, side: int, state: LevelArrays) -> None:
        """Add one side's exchange across the interface to :attr:`flux`: the parent's
        (``side`` 0, its state at t) or one half step of the finer level's (1)."""
        args = self.coarse if side == 0 else self.fine
        status = self._flux(
            args.batch,
            args.n,
            *self._state(args, state),
            int(side),
            self.lo,
            self.cells,
            1.0 if side == 0 else 0.125,
            args.p_scale,
            _p(self.flux, np.float64),
            args.threads,
        )
        _ok(status, "level flux")

    def reflux(self, coarse: LevelArrays) -> None:
        """Take :attr:`flux`, summed over the interface and spread evenly over the parent's
        nodes around the block, away from them (its state at t + 1) and clear it: the
        interface then moves as much mass and momentum out of the parent as the finer
        level takes in."""
        c = self.coarse
        shell = (self.cells + 2) ** 3 - self.cells**3
        sums = self._flux_sum(
            c.batch, self.cells, _p(self.flux, np.float64), _p(self._sum, np.float64)
        )
        _ok(sums, "level flux sum")  # flux is clear for the next step
        # what float32 could not take last time comes first (ρ ≈ 1 holds 10⁻⁷ a node: the
        # same rounding of the same small correction everywhere would add up)
        want = self._sum + self._carry
        self._corr[...] = want / shell
        status = self._reflux(
            c.batch,
            c.n,
            _p(coarse[0], np.float32, 4 * c.total),
            self.lo,
            self.cells,
            _p(self._corr, np.float64, 4 * c.batch),
            _p(self._applied, np.float64, 4 * c.batch),
            c.threads,
        )
        _ok(status, "level reflux")
        self._carry[...] = want - self._applied


class CutArgs:
    """One surface's arguments to the cut-cell kernels, checked and bound once (as for
    :class:`LatticeArgs`: the checks cost more than a cut-cell update may spend in Python);
    :meth:`bind_links` and :meth:`bind_slots` again whenever those arrays are replaced. Owns
    the cut-link kernel's C work buffers, kept from step to step so that a step allocates
    nothing once they have grown.

    ``rot`` (B, 3, 3) float32 is read at every :meth:`links`: the caller writes this step's
    rotations into it.
    """

    def __init__(
        self,
        n: int,
        batch: int,
        verts_body: np.ndarray,
        vert_batch: np.ndarray,
        verts_grid: np.ndarray,
        faces: np.ndarray,
        face_batch: np.ndarray,
        rot: np.ndarray,
        threads: int | None,
    ) -> None:
        lib = LIBRARY.load()
        self._cut_links, self._cut_slots = lib.samara_cut_links, lib.samara_cut_slots
        work = lib.samara_cut_work_new()
        if not work:
            raise MemoryError("native cut-link kernel could not allocate its work buffers")
        self._work = int(work)
        weakref.finalize(self, lib.samara_cut_work_free, self._work)
        self.n, self.batch, self.threads = int(n), int(batch), int(threads or 0)
        nv, nf = len(verts_body), len(faces)
        # the arrays stay referenced here: the bound pointers are theirs
        self._arrays: tuple[np.ndarray, ...] = (verts_body, vert_batch, verts_grid, faces)
        self._arrays += (face_batch, rot)
        self._verts = (
            nv,
            _p(verts_body, np.float32, 3 * nv),
            _p(vert_batch, np.int32, nv),
            _p(rot, np.float32, 9 * self.batch),
        )
        self._faces = (
            _p(verts_grid, np.float32, 3 * nv),
            nf,
            _p(faces, np.int32, 3 * nf),
            _p(face_batch, np.int32, nf),
        )
        self._params: tuple[np.ndarray | None, int] = (None, 0)
        self._count = ctypes.c_int(0)
        self._count_ref = ctypes.byref(self._count)
        self._links: tuple[int, ...] = ()
        self._slots: tuple[int, ...] = ()

    def bind_links(self, link_cell: np.ndarray, link_dir: np.ndarray, link_q: np.ndarray) -> None:
        """The cut-link arrays; their capacity is ``len(link_dir)``."""
        cap = len(link_dir)
        self._link_arrays = (link_cell, link_dir, link_q)
        self._links = (
            cap,
            _p(link_cell, np.int32, 4 * cap),
            _p(link_dir, np.int32, cap),
            _p(link_q, np.float32, cap),
        )

    def bind_slots(
        self, slot: np.ndarray, slot_cell: np.ndarray, slot_mask: np.ndarray, slot_q: np.ndarray
    ) -> None:
        """The dense slot index (B·n³,) and the slot arrays; their capacity is
        ``len(slot_mask)``."""
        cap = len(slot_mask)
        self._slot_arrays = (slot, slot_cell, slot_mask, slot_q)
        self._slots = (
            _p(slot, np.int32, self.batch * self.n**3),
            cap,
            _p(slot_cell, np.int32, 4 * cap),
            _p(slot_mask, np.int32, cap),
            _p(slot_q, np.float32, 27 * cap),
        )

    def links(self, params: np.ndarray) -> int:
        """Place the vertices and find every cut link; returns the number found (written
        only up to the capacity: a larger count means grow, bind and call again)."""
        if params is not self._params[0]:
            self._params = (params, _p(params, np.float32, 12 * self.batch))
        status = self._cut_links(
            self.n,
            *self._verts,
            self._params[1],
            *self._faces,
            *self._links,
            self._count_ref,
            self.threads,
            self._work,
        )
        _ok(status, "cut-link")
        return self._count.value

    def slots(self, n_links: int, prev_slots: int) -> int:
        """Release the previous ``prev_slots`` cut cells and claim those of the first
        ``n_links`` links; returns the number of slots needed (a count above the capacity
        means grow, bind and call again)."""
        slot, *rest = self._slots
        self._cut_slots(self.n, n_links, *self._links[1:], slot, prev_slots, *rest, self._count_ref)
        return self._count.value
