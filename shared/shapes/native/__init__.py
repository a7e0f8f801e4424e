"""The compiled Gaussian-kernel sums (``gauss_field.c``), built on first use and cached
(see :mod:`shared.native`).

No numpy array crosses the boundary without being made contiguous structure-of-arrays
``(3, n)`` first; see :func:`field`, :func:`field_adjoint`, :func:`flow`, :func:`flow_adjoint`,
:func:`varifold`.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from shared.errors import ConfigurationError
from shared.native import DEFAULT_CACHE_DIR, NativeLibrary

SOURCE_DIR = Path(__file__).resolve().parent
"""Where ``gauss_field.c`` and its headers live."""

COMPILE_FLAGS: tuple[str, ...] = (
    # The kernels only ever see finite values (inputs are validated); these let gcc vectorise
    # the exp and the six reductions without licensing any change of rounding elsewhere.
    # -ffast-math itself is avoided: it would link crtfastmath and flush denormals to zero
    # for the whole process.
    "-fno-trapping-math",
    "-fno-math-errno",
    "-fassociative-math",
    "-fno-signed-zeros",
    "-ffinite-math-only",
    "-ffp-contract=fast",
)
"""gcc flags of the kernel library, beyond :data:`shared.native.BASE_FLAGS`."""

BLOCK = 256
"""Points per cache block of the pair loops (measured best of 128..1024 at n = 5000)."""

GROUPS = 32
"""Fixed partition of the block pairs; fixes the summation order whatever the threads."""


def _declare(lib: ctypes.CDLL) -> None:
    ptr, i32 = ctypes.c_void_p, ctypes.c_int
    for sfx, real in (("f32", ctypes.c_float), ("f64", ctypes.c_double)):
        fn = getattr(lib, f"samara_field_{sfx}")
        fn.argtypes = [i32, ptr, ptr, real, i32, i32, ptr]
        fn.restype = i32
        fn = getattr(lib, f"samara_field_adjoint_{sfx}")
        fn.argtypes = [i32, ptr, ptr, ptr, ptr, real, i32, i32, ptr]
        fn.restype = i32
        fn = getattr(lib, f"samara_flow_{sfx}")
        fn.argtypes = [i32, ptr, i32, ptr, ptr, real, ptr]
        fn.restype = i32
        fn = getattr(lib, f"samara_flow_adjoint_{sfx}")
        fn.argtypes = [i32, ptr, i32, ptr, ptr, ptr, real, ptr]
        fn.restype = i32
        fn = getattr(lib, f"samara_varifold_{sfx}")
        fn.argtypes = [i32, ptr, ptr, ptr, i32, ptr, ptr, ptr, real, real, ptr, ptr]
        fn.restype = i32


LIBRARY = NativeLibrary(
    "gauss_field",
    SOURCE_DIR,
    ("gauss_field.c",),
    ("gauss_field.h", "varifold.h"),
    COMPILE_FLAGS,
    _declare,
)
"""The Gaussian-kernel library."""


def build(cache_dir: Path = DEFAULT_CACHE_DIR) -> Path:
    """Compile the kernels (if not cached yet) and return the shared object's path."""
    return LIBRARY.build(cache_dir)


def load(cache_dir: Path = DEFAULT_CACHE_DIR) -> ctypes.CDLL:
    """The loaded kernel library (built on the first call); raises ConfigurationError."""
    return LIBRARY.load(cache_dir)


def available() -> bool:
    """Whether the kernels can be built and loaded here."""
    return LIBRARY.available()


def _soa(a: np.ndarray, dtype: np.dtype) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=dtype).T)


def _suffix(dtype: np.dtype) -> str:
    if dtype == np.float32:
        return "f32"
    if dtype == np.float64:
        return "f64"
    raise ConfigurationError(f"native kernels support float32 and float64, not {dtype}")


def _check(status: int) -> None:
    if status != 0:
        raise MemoryError("native kernel could not allocate its work buffers")


def field(q: np.ndarray, p: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and momentum force of the geodesic at (q, p).

    q, p: (n, 3) float32 or float64 (same dtype). Returns v = Σ_j K(q_i, q_j) p_j and
    f = dp/dt = -Σ_j ∇₁K(q_i, q_j) (p_i·p_j), both (n, 3) in the input dtype.
    """
    dtype = np.dtype(q.dtype)
    lib, n = load(), len(q)
    qs, ps = _soa(q, dtype), _soa(p, dtype)
    out = np.empty((6, n), dtype)
    fn = getattr(lib, f"samara_field_{_suffix(dtype)}")
    _check(fn(n, qs.ctypes.data, ps.ctypes.data, sigma, BLOCK, GROUPS, out.ctypes.data))
    return out[:3].T.copy(), out[3:].T.copy()


def field_adjoint(
    q: np.ndarray, p: np.ndarray, grad_v: np.ndarray, grad_f: np.ndarray, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Gradients of Σ_i grad_v_i·v_i + grad_f_i·f_i with respect to q and p.

    All arrays (n, 3) in one dtype (float32 or float64); returns (grad_q, grad_p), (n, 3).
    """
    dtype = np.dtype(q.dtype)
    lib, n = load(), len(q)
    arrays = [_soa(a, dtype) for a in (q, p, grad_v, grad_f)]
    out = np.empty((6, n), dtype)
    fn = getattr(lib, f"samara_field_adjoint_{_suffix(dtype)}")
    pointers = [a.ctypes.data for a in arrays]
    _check(fn(n, *pointers, sigma, BLOCK, GROUPS, out.ctypes.data))
    return out[:3].T.copy(), out[3:].T.copy()


def flow(x: np.ndarray, q: np.ndarray, p: np.ndarray, sigma: float) -> np.ndarray:
    """Velocity Σ_j K(x_k, q_j) p_j at passive points x (m, 3); q, p (n, 3); returns (m, 3)."""
    dtype = np.dtype(q.dtype)
    lib = load()
    xs, qs, ps = _soa(x, dtype), _soa(q, dtype), _soa(p, dtype)
    out = np.empty((3, len(x)), dtype)
    fn = getattr(lib, f"samara_flow_{_suffix(dtype)}")
    _check(
        fn(len(x), xs.ctypes.data, len(q), qs.ctypes.data, ps.ctypes.data, sigma, out.ctypes.data)
    )
    return out.T.copy()


def flow_adjoint(
    x: np.ndarray, q: np.ndarray, p: np.ndarray, grad_u: np.ndarray, sigma: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gradients of Σ_k grad_u_k·u_k (u from :func:`flow`) with respect to x, q and p.

    x, grad_u (m, 3); q, p (n, 3); one dtype. Returns (grad_x (m, 3), grad_q, grad_p (n, 3)).
    """
    dtype = np.dtype(q.dtype)
    lib, m, n = load(), len(x), len(q)
    arrays = [_soa(a, dtype) for a in (x, q, p, grad_u)]
    out = np.empty(3 * m + 6 * n, dtype)
    fn = getattr(lib, f"samara_flow_adjoint_{_suffix(dtype)}")
    xs, qs, ps, gs = (a.ctypes.data for a in arrays)
    _check(fn(m, xs, n, qs, ps, gs, sigma, out.ctypes.data))
    gx = out[: 3 * m].reshape(3, m).T.copy()
    gq = out[3 * m : 3 * m + 3 * n].reshape(3, n).T.copy()
    gp = out[3 * m + 3 * n :].reshape(3, n).T.copy()
    return gx, gq, gp


def varifold(
    s: tuple[np.ndarray, np.ndarray, np.ndarray],
    t: tuple[np.ndarray, np.ndarray, np.ndarray],
    space: float,
    normal: float,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Oriented varifold inner product ⟨S, T⟩ and its gradient on S's side.

    s, t: face measures (centres (m, 3), unit normals (m, 3), areas (m,)), float32 or
    float64 (one dtype); ``space`` σ_x, ``normal`` σ_n. Returns (⟨S, T⟩ summed in float64,
    d/dcentres (m1, 3), d/dnormals (m1, 3), d/dareas (m1,)) in the input dtype.
    """
    dtype = np.dtype(s[0].dtype)
    lib = load()
    m1, m2 = len(s[2]), len(t[2])
    c1, u1, c2, u2 = (_soa(a, dtype) for a in (s[0], s[1], t[0], t[1]))
    a1, a2 = (np.ascontiguousarray(a, dtype=dtype) for a in (s[2], t[2]))
    out = np.empty((7, m1), dtype)
    total = ctypes.c_double()
    fn = getattr(lib, f"samara_varifold_{_suffix(dtype)}")
    pointers = [a.ctypes.data for a in (c1, u1, a1)], [a.ctypes.data for a in (c2, u2, a2)]
    _check(
        fn(m1, *pointers[0], m2, *pointers[1], space, normal, out.ctypes.data, ctypes.byref(total))
    )
    return total.value, out[:3].T.copy(), out[3:6].T.copy(), out[6].copy()
