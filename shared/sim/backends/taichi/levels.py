# mypy: disable-error-code="valid-type"
"""The coupling of nested lattice levels in Taichi (the geometry: :mod:`shared.nesting`; the
scheme: :mod:`shared.sim.levels`; docs/studies/refinement.md): a finer level's ghost layer
from its parent, the parent's covered nodes from the finer level, and the refluxing that
makes the interface conservative. The same arithmetic as the C kernels of the native
backend, written for Taichi; each level is stored as :mod:`.stream` stores a lattice (B·m³
nodes of edge m, component-major). A finer level of K covered parent nodes has
m = 2K + 2, node j at parent coordinate lo − 3/4 + j/2.

Every kernel writes each node from one thread and sums in a fixed order (the refluxing's
totals in serial loops), so a run is repeatable on any thread count.

Arrays beyond those of :mod:`.stream`:

- ``shift``: (B, 3) float32: added to v* from one level to the other (the change of the
  half-step body force)
- ``flux``: (B, S, S, S, 4) float64, S = K + 2: the interface's exchange of mass and
  momentum of one parent step, per parent node X of the shell around the block (entry
  X − lo + 1; the block's own entries stay 0), parent cells
- ``took``: (B, S, S, 4) float64, ``want``, ``carry``: (B, 4) float64: the refluxing's work
"""

import taichi as ti

from shared.sim.backends.taichi.stream import _deviation, _load
from shared.sim.lattice import OPPOSITE, VELOCITIES, WEIGHTS


@ti.func
def _parent_of(j, lo):
    """The parent node X nearest fine node j and the quadratic Lagrange weights of parent
    nodes X − 1, X, X + 1 at the node's offset s = ∓1/4 from X."""
    k = j - 1  # node j is child k mod 2 of parent lo + ⌊k/2⌋
    x = lo - 1
    if k >= 0:
        x = lo + k // 2
    s = -0.25
    if k & 1:
        s = 0.25
    return x, ti.Vector([0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)])


@ti.func
def _gather(s32: ti.template(), s16: ti.template(), c, w, wp, p_inv, m: ti.template()):
    """m += w · (ρ, ρv*) and wp · P of flat node c."""
    total = s32.shape[0] // 4
    r = s32[c]
    m[0] += w * r
    for k in ti.static(range(1, 4)):
        m[k] += w * r * s32[k * total + c]
    if wp != 0.0:
        for k in ti.static(range(6)):
            m[4 + k] += wp * ti.cast(s16[k * total + c], ti.f32) * p_inv


@ti.func
def _put(
    d32: ti.template(),
    d16: ti.template(),
    c,
    m,
    shift: ti.template(),
    b,
    ratio,
    p_scale,
    p_dtype: ti.template(),
):
    """Node c from m = (ρ, ρv*, P): v* = (ρv*) / ρ + shift, P · ratio."""
    total = d32.shape[0] // 4
    inv = 1.0 / m[0]
    d32[c] = m[0]
    for k in ti.static(range(1, 4)):
        d32[k * total + c] = m[k] * inv + shift[b, k - 1]
    for k in ti.static(range(6)):
        d16[k * total + c] = ti.cast(m[4 + k] * ratio * p_scale, p_dtype)


@ti.func
def _interpolate(
    a32: ti.template(),
    a16: ti.template(),
    b32: ti.template(),
    b16: ti.template(),
    b,
    nc,
    px,
    py,
    pz,
    wx,
    wy,
    wz,
    wa,
    wb,
    with_p: ti.template(),
    p_inv,
):
    """(ρ, ρv*, P) of the parent at the point of quadratic weights wx, wy, wz about parent
    node (px, py, pz) of simulation b, its states a and b mixed as wa, wb (P left 0 unless
    ``with_p``)."""
    m = ti.Vector([0.0] * 10)
    for i, k, h in ti.static(ti.ndrange(3, 3, 3)):
        w = wx[i] * wy[k] * wz[h]
        c = ((b * nc + px - 1 + i) * nc + py - 1 + k) * nc + pz - 1 + h
        if ti.static(with_p):
            _gather(a32, a16, c, w * wa, w * wa, p_inv, m)
            if wb != 0.0:
                _gather(b32, b16, c, w * wb, w * wb, p_inv, m)
        else:
            _gather(a32, a16, c, w * wa, 0.0, p_inv, m)
            if wb != 0.0:
                _gather(b32, b16, c, w * wb, 0.0, p_inv, m)
    return m


@ti.kernel
def level_ghosts(
    a32: ti.types.ndarray(),
    a16: ti.types.ndarray(),
    b32: ti.types.ndarray(),
    b16: ti.types.ndarray(),
    theta: ti.f32,
    nc: ti.i32,
    f32: ti.types.ndarray(),
    f16: ti.types.ndarray(),
    nf: ti.i32,
    lo: ti.i32,
    ratio: ti.f32,
    shift: ti.types.ndarray(),
    p_scale: ti.f32,
    strain: ti.f32,
    every: ti.i32,
    p_dtype: ti.template(),
):
    """The ghost layer of a finer level (edge nf, block from parent node lo) from its parent
    (edge nc) at parent time t + theta: (a32, a16) the parent at t, (b32, b16) at t + 1
    (read only where theta > 0). ``every`` ≠ 0: every node of the finer level (a level
    started from its parent). ρ, ρv* and P are interpolated by the tensor product of
    three-point Lagrange weights about the nearest parent node, v* shifted by ``shift``, P
    scaled by ``ratio`` (the finer level's P over its parent's).

    Then, unless ``every`` or ``strain`` is 0, each face ghost's P gains the finer level's P
    of the strain of d = v* − I[v*] (the finer level's velocity less the parent's
    interpolant at the same place and time) at the ghost: at τ near ½ the stored stress is
    almost all the part that cancels the streaming's own diffusion, so it must agree with
    the strain the links between the ghosts and the finer level's nodes see. d is 0 on the
    ghost layer and beyond, so the normal derivative is ± d(inner neighbour) / 2 and the
    tangential ones vanish; ``strain`` is the finer level's P over ρS at a uniform strain
    rate S, 2 c_s² (1 − τ_f). Edge and corner ghosts keep the parent's P."""
    nb = shift.shape[0]
    p_inv = 1.0 / p_scale
    wa, wb = 1.0 - theta, theta
    for b, jx, jy in ti.ndrange(nb, nf, nf):
        # a row on the shell's faces is all ghosts; inside, only its two ends
        whole = every != 0 or jx == 0 or jx == nf - 1 or jy == 0 or jy == nf - 1
        step = 1 if whole else nf - 1
        count = nf if whole else 2
        px, wx = _parent_of(jx, lo)
        py, wy = _parent_of(jy, lo)
        for q in range(count):
            jz = q * step
            pz, wz = _parent_of(jz, lo)
            m = _interpolate(a32, a16, b32, b16, b, nc, px, py, pz, wx, wy, wz, wa, wb, True, p_inv)
            _put(
                f32, f16, ((b * nf + jx) * nf + jy) * nf + jz, m, shift, b, ratio, p_scale, p_dtype
            )
    inner = nf - 2
    if strain != 0.0 and every == 0:
        tf = f32.shape[0] // 4
        for b, face, u in ti.ndrange(nb, 6, inner):
            axis, high = face // 2, face % 2
            sign = 0.5  # ∂_n d = (d(j + 1) − d(j − 1)) / 2
            if high:
                sign = -0.5
            for v in range(1, inner + 1):
                # the ghost j on this face and its inner neighbour n1 along the normal
                j = ti.Vector([0, 0, 0])
                n1 = ti.Vector([0, 0, 0])
                for a in ti.static(range(3)):
                    if a == axis:
                        j[a] = nf - 1 if high else 0
                        n1[a] = nf - 2 if high else 1
                    elif a == (axis + 1) % 3:
                        j[a] = u + 1
                        n1[a] = u + 1
                    else:
                        j[a] = v
                        n1[a] = v
                g = ((b * nf + j[0]) * nf + j[1]) * nf + j[2]
                c1 = ((b * nf + n1[0]) * nf + n1[1]) * nf + n1[2]
                px, wx = _parent_of(n1[0], lo)
                py, wy = _parent_of(n1[1], lo)
                pz, wz = _parent_of(n1[2], lo)
                m = _interpolate(
                    a32, a16, b32, b16, b, nc, px, py, pz, wx, wy, wz, wa, wb, False, p_inv
                )
                # ρ S of the normal derivative alone: S_nn = ∂_n d_n, S_nc = ∂_n d_c / 2
                rs = strain * f32[g]
                dp = ti.Vector([0.0] * 6)
                for a in ti.static(range(3)):
                    if axis == a:
                        for k in ti.static(range(3)):
                            grad = sign * (f32[(k + 1) * tf + c1] - (m[k + 1] / m[0] + shift[b, k]))
                            if ti.static(k == a):
                                dp[k] += rs * grad
                            else:  # xy 3, xz 4, yz 5: the pair (a, k) indexes 2 + a + k
                                dp[ti.static(2 + a + k)] += 0.5 * rs * grad
                for k in ti.static(range(6)):
                    old = ti.cast(f16[k * tf + g], ti.f32)
                    f16[k * tf + g] = ti.cast(old + dp[k] * p_scale, p_dtype)


@ti.kernel
def level_restrict(
    c32: ti.types.ndarray(),
    c16: ti.types.ndarray(),
    nc: ti.i32,
    lo: ti.i32,
    f32: ti.types.ndarray(),
    f16: ti.types.ndarray(),
    g32: ti.types.ndarray(),
    g16: ti.types.ndarray(),
    nf: ti.i32,
    p_mix: ti.f32,
    ratio: ti.f32,
    shift: ti.types.ndarray(),
    p_scale: ti.f32,
    order: ti.i32,
    stress: ti.i32,
    p_dtype: ti.template(),
):
    """The K³ covered nodes of a parent (edge nc, block from node lo) from the finer level
    (edge nf = 2K + 2) at the same time, its ghosts included: ρ and ρv*, v* shifted by
    ``shift``, each node keeping the P of the parent's own collision; ``stress`` 1: P too,
    scaled by ``ratio`` (the parent's over the finer level's) and mixed with ``p_mix`` of
    the finer level's earlier state (g32, g16). ``order`` 4: the tensor product of the cubic
    midpoint weights (−1, 9, 9, −1)/16 over the four finer nodes about the parent node on
    each axis, a filter that removes the finer level's shortest wave and keeps smooth
    fields to fourth order; 2: the mean of the 2³ children."""
    nb = shift.shape[0]
    p_inv = 1.0 / p_scale
    k_cells = (nf - 2) // 2
    own = 1.0 - p_mix
    if stress == 0:
        own = 0.0
    w4 = ti.Vector([-0.0625, 0.5625, 0.5625, -0.0625])
    if order == 2:
        w4 = ti.Vector([0.0, 0.5, 0.5, 0.0])
    for b, ix, iy, iz in ti.ndrange(nb, k_cells, k_cells, k_cells):
        m = ti.Vector([0.0] * 10)
        # node 2i + {0, 1, 2, 3}: the children 2i + 1, 2i + 2 and one beyond each
        for i, k, h in ti.ndrange(4, 4, 4):
            w = w4[i] * w4[k] * w4[h]
            if w != 0.0:
                f = ((b * nf + 2 * ix + i) * nf + 2 * iy + k) * nf + 2 * iz + h
                _gather(f32, f16, f, w, w * own, p_inv, m)
                if stress != 0 and p_mix != 0.0:
                    _gather(g32, g16, f, 0.0, w * p_mix, p_inv, m)
        c = ((b * nc + lo + ix) * nc + lo + iy) * nc + lo + iz
        if stress != 0:
            _put(c32, c16, c, m, shift, b, ratio, p_scale, p_dtype)
        else:
            total = c32.shape[0] // 4
            inv = 1.0 / m[0]
            c32[c] = m[0]
            for q in ti.static(range(1, 4)):
                c32[q * total + c] = m[q] * inv + shift[b, q - 1]


@ti.func
def _in_block(x, y, z, lo, k):
    return lo <= x < lo + k and lo <= y < lo + k and lo <= z < lo + k


@ti.func
def _pulled(i: ti.template(), s32: ti.template(), s16: ti.template(), c, p_inv):
    """f_i − w_i of flat node c, rebuilt as the streaming rebuilds it."""
    r, vx, vy, vz, pxx, pyy, pzz, pxy, pxz, pyz = _load(s32, s16, c, p_inv)
    v2 = vx * vx + vy * vy + vz * vz
    return _deviation(i, r, vx, vy, vz, v2, pxx, pyy, pzz, pxy, pxz, pyz)


@ti.func
def _link(i: ti.template(), s32: ti.template(), s16: ti.template(), c, p_inv):
    """(f_i − w_i, c_i f_i) of flat node c in float64: the mass and momentum a pull of f_i
    moves."""
    dev = _pulled(i, s32, s16, c, p_inv)
    full = ti.cast(dev + ti.static(WEIGHTS[i]), ti.f64)
    cx, cy, cz = ti.static(VELOCITIES[i])
    return ti.Vector(
        [ti.cast(dev, ti.f64), float(cx) * full, float(cy) * full, float(cz) * full], dt=ti.f64
    )


@ti.kernel
def level_flux(
    s32: ti.types.ndarray(),
    s16: ti.types.ndarray(),
    n: ti.i32,
    side: ti.i32,
    lo: ti.i32,
    k: ti.i32,
    weight: ti.f32,
    p_scale: ti.f32,
    flux: ti.types.ndarray(),
):
    """Add one side's exchange across a finer level's interface to ``flux``. ``side`` 0
    (the parent, state s at t, edge n): flux −= what the parent's stream moves from shell
    node X into the block, net; 1 (the finer level, state s of a half step, edge n): flux +=
    ``weight`` · what the finer level's stream moves from its ghosts within X's cell into
    its own nodes, net (in parent cells: ``weight`` 1/8)."""
    nb = flux.shape[0]
    sn = k + 2
    p_inv = 1.0 / p_scale
    for b, ix, iy in ti.ndrange(nb, sn, sn):
        inner = 0 < ix < sn - 1 and 0 < iy < sn - 1
        step = sn - 1 if inner else 1
        count = 2 if inner else sn
        for q in range(count):
            iz = q * step
            acc = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=ti.f64)
            if side == 0:
                x, y, z = lo - 1 + ix, lo - 1 + iy, lo - 1 + iz
                own = ((b * n + x) * n + y) * n + z
                for i in ti.static(range(1, 27)):
                    cx, cy, cz = ti.static(VELOCITIES[i])
                    if _in_block(x + cx, y + cy, z + cz, lo, k):  # the block pulls f_i of X
                        acc -= _link(i, s32, s16, own, p_inv)
                    if _in_block(x - cx, y - cy, z - cz, lo, k):  # X pulls f_i of the block
                        there = ((b * n + x - cx) * n + y - cy) * n + z - cz
                        acc += _link(i, s32, s16, there, p_inv)
            else:
                # the children of X in the finer level that exist (ghosts all: X is outside
                # the block): node 2(X − lo) + 1 + {0, 1} on each axis, within [0, n)
                for a in range(8):
                    gx = 2 * (ix - 1) + 1 + (a & 1)
                    gy = 2 * (iy - 1) + 1 + ((a >> 1) & 1)
                    gz = 2 * (iz - 1) + 1 + ((a >> 2) & 1)
                    if 0 <= gx < n and 0 <= gy < n and 0 <= gz < n:
                        ghost = ((b * n + gx) * n + gy) * n + gz
                        for i in ti.static(range(1, 27)):
                            cx, cy, cz = ti.static(VELOCITIES[i])
                            x, y, z = gx + cx, gy + cy, gz + cz
                            if 1 <= x <= n - 2 and 1 <= y <= n - 2 and 1 <= z <= n - 2:
                                # node x pulls f_i of the ghost; the ghost would pull f_ī of x
                                din = _pulled(i, s32, s16, ghost, p_inv)
                                node = ((b * n + x) * n + y) * n + z
                                dout = _pulled(ti.static(OPPOSITE[i]), s32, s16, node, p_inv)
                                both = din + dout + 2.0 * ti.static(WEIGHTS[i])
                                acc[0] += ti.cast(weight * (din - dout), ti.f64)
                                acc[1] += ti.cast(weight * ti.static(float(cx)) * both, ti.f64)
                                acc[2] += ti.cast(weight * ti.static(float(cy)) * both, ti.f64)
                                acc[3] += ti.cast(weight * ti.static(float(cz)) * both, ti.f64)
            for r in ti.static(range(4)):
                flux[b, ix, iy, iz, r] += acc[r]


@ti.kernel
def level_reflux(
    c32: ti.types.ndarray(),
    nc: ti.i32,
    lo: ti.i32,
    k: ti.i32,
    flux: ti.types.ndarray(),
    took: ti.types.ndarray(),
    want: ti.types.ndarray(),
    carry: ti.types.ndarray(),
):
    """Take ``flux``, summed over the interface with what float32 could not take last time
    (``carry``), away from the parent's nodes around the block in c32 (edge nc, its state at
    t + 1), spread evenly: ρ −= share, ρv* −= share; then clear ``flux`` and keep in
    ``carry`` what the float32 state did not take. Spread evenly, for the parent and the
    finer level carry the same link across the interface at different places near the
    block's edges and corners, so only the sums over the interface agree for a uniform
    stream. The sums run in serial loops: the same on any thread count."""
    nb = flux.shape[0]
    sn = k + 2
    shell = ti.cast(sn * sn * sn - k * k * k, ti.f64)
    ti.loop_config(serialize=True)
    for b in range(nb):
        for r in ti.static(range(4)):
            want[b, r] = carry[b, r]
        for ix, iy, iz in ti.ndrange(sn, sn, sn):
            for r in ti.static(range(4)):
                want[b, r] += flux[b, ix, iy, iz, r]
    total = c32.shape[0] // 4
    for b, ix, iy in ti.ndrange(nb, sn, sn):
        inner = 0 < ix < sn - 1 and 0 < iy < sn - 1
        step = sn - 1 if inner else 1
        count = 2 if inner else sn
        s = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=ti.f64)
        for q in range(count):
            iz = q * step
            c = ((b * nc + lo - 1 + ix) * nc + lo - 1 + iy) * nc + lo - 1 + iz
            rho = ti.cast(c32[c], ti.f64)
            rho_new = ti.cast(rho - want[b, 0] / shell, ti.f32)
            for a in ti.static(range(1, 4)):
                j = rho * ti.cast(c32[a * total + c], ti.f64)
                v = ti.cast((j - want[b, a] / shell) / ti.cast(rho_new, ti.f64), ti.f32)
                c32[a * total + c] = v
                s[a] += j - ti.cast(rho_new, ti.f64) * ti.cast(v, ti.f64)
            c32[c] = rho_new
            s[0] += rho - ti.cast(rho_new, ti.f64)
        for iz in range(sn):
            for r in ti.static(range(4)):
                flux[b, ix, iy, iz, r] = 0.0
        for r in ti.static(range(4)):
            took[b, ix, iy, r] = s[r]
    ti.loop_config(serialize=True)
    for b in range(nb):
        for r in ti.static(range(4)):
            carry[b, r] = want[b, r]
        for ix, iy in ti.ndrange(sn, sn):
            for r in ti.static(range(4)):
                carry[b, r] -= took[b, ix, iy, r]
