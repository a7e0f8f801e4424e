# mypy: disable-error-code="valid-type"
"""Fused stream–collide of the moment-encoded D3Q27 lattice, with moving walls.

Each step, each cell pulls f_i from x − c_i, rebuilt from that neighbour's ten
stored moments (:mod:`shared.sim.lattice`); a link cut by the seed instead takes the
wall's value by the wall rule (``wall_rule``, an index of ``lattice.WALL_RULES``: the
cell's own outgoing f_ī bounced back with the moving-wall term, or f_i rebuilt from the
cell's own ρ and P at the wall's velocity) and adds its momentum exchange to the body's
force and torque; a pull from outside the domain takes the far-field
equilibrium (ρ = 1, u = u_far). Then the regularised collision with second-order (Guo)
forcing of the frame's body force −ρa, and the ten post-collision moments go to ``dst``.

Array arguments (B simulations of n³ cells, lattice units):

- ``src32``/``dst32``: (4·N,) float32, N = B·n³: ρ, v*x, v*y, v*z, component-major
  (component k of flat cell c = ((b·n + x)·n + y)·n + z at k·N + c; the CPU kernels of
  :mod:`shared.sim.backends.native` vectorise along z over this layout)
- ``src16``/``dst16``: (6·N,) float16 (P × P_SCALE) or float32 (P × 1): P_xx, P_yy, P_zz,
  P_xy, P_xz, P_yz, component-major likewise
- ``params``: (B, 12) float32: frame acceleration a (3), far-field velocity (3),
  angular velocity ω (3), centre of mass in grid coordinates (3)
- ``slot``: (B·n³,) int32: cut-cell slot of the cell or −1 (flat cell index)
- ``slot_mask``: (S,) int32: bit i set when the pull along c_i is cut
- ``slot_q``: (S, 27) float32: wall fraction of the cut link x − c_i → x, from x
- ``wall_load``: (B, 6) int64: force and torque on the body, fixed point (FORCE_SCALE)
"""

import math

import taichi as ti

from shared.sim.lattice import OPPOSITE, VELOCITIES, WEIGHTS

FORCE_SCALE = 2.0**36
"""Fixed-point scale of the momentum-exchange sums: integer atomics make them independent
of the thread schedule, so a run is bit-for-bit repeatable."""

_H2_DIAG = tuple(tuple(4.5 * (c[a] * c[a] - 1.0 / 3.0) for a in range(3)) for c in VELOCITIES)
_H2_OFF = tuple((9.0 * c[0] * c[1], 9.0 * c[0] * c[2], 9.0 * c[1] * c[2]) for c in VELOCITIES)


@ti.func
def _dot_c(i: ti.template(), x, y, z):
    """c_i · (x, y, z) with c_i's components folded at compile time."""
    r = 0.0
    if ti.static(VELOCITIES[i][0] == 1):
        r += x
    if ti.static(VELOCITIES[i][0] == -1):
        r -= x
    if ti.static(VELOCITIES[i][1] == 1):
        r += y
    if ti.static(VELOCITIES[i][1] == -1):
        r -= y
    if ti.static(VELOCITIES[i][2] == 1):
        r += z
    if ti.static(VELOCITIES[i][2] == -1):
        r -= z
    return r


@ti.func
def _deviation(i: ti.template(), r, vx, vy, vz, v2, pxx, pyy, pzz, pxy, pxz, pyz):
    """f_i − w_i of a cell from its moments: the third-order Hermite equilibrium and the
    non-equilibrium P with the third-order coefficient it implies (v2 = |v|²). The streaming
    sums these small deviations, not f_i ≈ w_i, so that ρ − 1 and Π − I/3 keep their bits
    (see rebuild_q in backends/native/rebuild.h)."""
    e = _dot_c(i, vx, vy, vz)
    poly1 = e * (3.0 + e * (4.5 + 4.5 * e)) - v2 * (1.5 + 4.5 * e)
    hp = (
        ti.static(_H2_DIAG[i][0]) * pxx
        + ti.static(_H2_DIAG[i][1]) * pyy
        + ti.static(_H2_DIAG[i][2]) * pzz
    )
    if ti.static(_H2_OFF[i][0] != 0.0):
        hp += ti.static(_H2_OFF[i][0]) * pxy
    if ti.static(_H2_OFF[i][1] != 0.0):
        hp += ti.static(_H2_OFF[i][1]) * pxz
    if ti.static(_H2_OFF[i][2] != 0.0):
        hp += ti.static(_H2_OFF[i][2]) * pyz
    # the third-order non-equilibrium share, recursively regularised (see native/rebuild.h):
    # 4.5 H3(c_i):sym(v ⊗ P) = 4.5 (3 e H2(c_i):P − 2 c_i·P·v)
    cpv = _dot_c(
        i,
        pxx * vx + pxy * vy + pxz * vz,
        pxy * vx + pyy * vy + pyz * vz,
        pxz * vx + pyz * vy + pzz * vz,
    )
    hp = hp * (1.0 + 3.0 * e) - 9.0 * cpv
    r1 = r - 1.0
    return ti.static(WEIGHTS[i]) * (r1 + (1.0 + r1) * poly1 + hp)


@ti.func
def _rebuild(i: ti.template(), r, vx, vy, vz, v2, pxx, pyy, pzz, pxy, pxz, pyz):
    """f_i itself (the walls' exchange)."""
    return ti.static(WEIGHTS[i]) + _deviation(i, r, vx, vy, vz, v2, pxx, pyy, pzz, pxy, pxz, pyz)


@ti.func
def _load(src32: ti.template(), src16: ti.template(), c, p_inv):
    """The ten moments of flat cell index c (P unscaled to float32)."""
    total = src32.shape[0] // 4
    r = src32[c]
    vx = src32[total + c]
    vy = src32[2 * total + c]
    vz = src32[3 * total + c]
    pxx = ti.cast(src16[c], ti.f32) * p_inv
    pyy = ti.cast(src16[total + c], ti.f32) * p_inv
    pzz = ti.cast(src16[2 * total + c], ti.f32) * p_inv
    pxy = ti.cast(src16[3 * total + c], ti.f32) * p_inv
    pxz = ti.cast(src16[4 * total + c], ti.f32) * p_inv
    pyz = ti.cast(src16[5 * total + c], ti.f32) * p_inv
    return r, vx, vy, vz, pxx, pyy, pzz, pxy, pxz, pyz


@ti.func
def _accumulate(i: ti.template(), f, m: ti.template()):
    """Add f = f_i − w_i to the ten moments m = (ρ − 1, j, Π_xx − 1/3, Π_yy − 1/3,
    Π_zz − 1/3, Π_xy, Π_xz, Π_yz)."""
    cx, cy, cz = ti.static(VELOCITIES[i])
    m[0] += f
    if ti.static(cx != 0):
        m[1] += ti.static(float(cx)) * f
        m[4] += f
    if ti.static(cy != 0):
        m[2] += ti.static(float(cy)) * f
        m[5] += f
    if ti.static(cz != 0):
        m[3] += ti.static(float(cz)) * f
        m[6] += f
    if ti.static(cx * cy != 0):
        m[7] += ti.static(float(cx * cy)) * f
    if ti.static(cx * cz != 0):
        m[8] += ti.static(float(cx * cz)) * f
    if ti.static(cy * cz != 0):
        m[9] += ti.static(float(cy * cz)) * f


POSITIVITY_H2 = 4.5 * math.sqrt(66.0) / 3.0
"""Bound of |4.5 H2(c_i):P| / |P| over the 27 velocities (the corners' √66/3, times 4.5)."""

POSITIVITY_H3 = 9.0 * math.sqrt(3.0)
"""Bound of |9 c_i·P·v| / (|P| |v|₁) (|c_i| ≤ √3, |v| ≤ |v|₁): the third-order share."""


@ti.func
def _positive_share(r, vx, vy, vz, p):
    """The share of the post-collision stress ``p`` (xx, yy, zz, xy, xz, yz) a cell keeps
    so that every f_i rebuilt from (ρ, v*, P) stays non-negative: 1 wherever that already
    holds. Two bounds instead of 27 rebuilds: the non-equilibrium part of :func:`_rebuild`
    is at most (POSITIVITY_H2 (1 + 3s) + POSITIVITY_H3 s) |P|, s = |v*|₁, and the
    third-order equilibrium polynomial, increasing in e = c_i·v* below Mach 1, is least at
    e = −|v*|₁."""
    v2 = vx * vx + vy * vy + vz * vz
    s = ti.abs(vx) + ti.abs(vy) + ti.abs(vz)
    poly = 1.0 - s * (3.0 - s * (4.5 - 4.5 * s)) - v2 * (1.5 - 4.5 * s)
    room = r * ti.max(poly, 0.0)
    pn = (POSITIVITY_H2 * (1.0 + 3.0 * s) + POSITIVITY_H3 * s) * ti.sqrt(
        p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + 2.0 * (p[3] * p[3] + p[4] * p[4] + p[5] * p[5])
    )
    keep = 1.0
    if pn > room:
        keep = room / pn
    return keep


@ti.func
def _collide_store(
    m: ti.template(),
    gx,
    gy,
    gz,
    tau,
    smag,
    positivity,
    dst32: ti.template(),
    dst16: ti.template(),
    c,
    p_scale,
    p_dtype: ti.template(),
):
    """Regularised collision of raw moments m with body acceleration g; store the result.

    The relaxation time is τ plus a Smagorinsky eddy part from the local non-equilibrium
    stress (Hou et al. 1996): τ_eff = (τ + sqrt(τ² + 18·√2·C²·|Π_neq|/ρ)) / 2, C² = smag;
    with ``positivity`` non-zero the stored P is scaled by :func:`_positive_share`.
    """
    r1 = m[0]  # the moments of f_i − w_i (_accumulate)
    r = 1.0 + r1
    inv = 1.0 / r
    fx, fy, fz = r * gx, r * gy, r * gz
    ux = (m[1] + 0.5 * fx) * inv
    uy = (m[2] + 0.5 * fy) * inv
    uz = (m[3] + 0.5 * fz) * inv
    third = r1 / 3.0  # Π_aa − ρ/3 = (Π_aa − 1/3) − (ρ − 1)/3
    # non-equilibrium second moments, with the forcing's half-step share added back
    nxx = m[4] - third - r * ux * ux + ux * fx
    nyy = m[5] - third - r * uy * uy + uy * fy
    nzz = m[6] - third - r * uz * uz + uz * fz
    nxy = m[7] - r * ux * uy + 0.5 * (ux * fy + uy * fx)
    nxz = m[8] - r * ux * uz + 0.5 * (ux * fz + uz * fx)
    nyz = m[9] - r * uy * uz + 0.5 * (uy * fz + uz * fy)
    norm = ti.sqrt(nxx * nxx + nyy * nyy + nzz * nzz + 2.0 * (nxy * nxy + nxz * nxz + nyz * nyz))
    tau_eff = 0.5 * (tau + ti.sqrt(tau * tau + 25.455844 * smag * norm * inv))
    omega = 1.0 - 1.0 / tau_eff
    kforce = 1.0 - 0.5 / tau_eff
    # post-collision a2* = ρuu + (1 − 1/τ)·Π_neq + (1 − 1/2τ)·(uF + Fu), with Π_neq as above
    # minus its forcing share (the forcing term is then added with weight 1 − 1/2τ)
    axx = r * ux * ux + omega * (nxx - ux * fx) + kforce * 2.0 * ux * fx
    ayy = r * uy * uy + omega * (nyy - uy * fy) + kforce * 2.0 * uy * fy
    azz = r * uz * uz + omega * (nzz - uz * fz) + kforce * 2.0 * uz * fz
    axy = r * ux * uy + omega * (nxy - 0.5 * (ux * fy + uy * fx)) + kforce * (ux * fy + uy * fx)
    axz = r * ux * uz + omega * (nxz - 0.5 * (ux * fz + uz * fx)) + kforce * (ux * fz + uz * fx)
    ayz = r * uy * uz + omega * (nyz - 0.5 * (uy * fz + uz * fy)) + kforce * (uy * fz + uz * fy)
    # post-collision momentum j* = ρu + F/2
    vx = ux + 0.5 * gx
    vy = uy + 0.5 * gy
    vz = uz + 0.5 * gz
    p = ti.Vector(
        [
            axx - r * vx * vx,
            ayy - r * vy * vy,
            azz - r * vz * vz,
            axy - r * vx * vy,
            axz - r * vx * vz,
            ayz - r * vy * vz,
        ]
    )
    keep = 1.0
    if positivity != 0:
        keep = _positive_share(r, vx, vy, vz, p)
    total = dst32.shape[0] // 4
    dst32[c] = r
    dst32[total + c] = vx
    dst32[2 * total + c] = vy
    dst32[3 * total + c] = vz
    for k in ti.static(range(6)):
        dst16[k * total + c] = ti.cast(keep * p[k] * p_scale, p_dtype)


@ti.func
def _wrap(x, n):
    r = x
    if r < 0:
        r += n
    if r >= n:
        r -= n
    return r


@ti.func
def _general_cell(
    b,
    x,
    y,
    z,
    s,
    src32: ti.template(),
    src16: ti.template(),
    dst32: ti.template(),
    dst16: ti.template(),
    params: ti.template(),
    slot_mask: ti.template(),
    slot_q: ti.template(),
    wall_load: ti.template(),
    wall_rule,
    n,
    tau,
    smag,
    positivity,
    p_inv,
    p_scale,
    periodic: ti.template(),
    p_dtype: ti.template(),
):
    """Stream–collide of a border or cut cell, with per-link checks (s: its slot or −1)."""
    c = ((b * n + x) * n + y) * n + z
    gx, gy, gz = -params[b, 0], -params[b, 1], -params[b, 2]
    fx0, fy0, fz0 = params[b, 3], params[b, 4], params[b, 5]
    far_v2 = fx0 * fx0 + fy0 * fy0 + fz0 * fz0
    mask = 0
    if s >= 0:
        mask = slot_mask[s]
    r0, vx0, vy0, vz0, qxx, qyy, qzz, qxy, qxz, qyz = _load(src32, src16, c, p_inv)
    own_v2 = vx0 * vx0 + vy0 * vy0 + vz0 * vz0
    wx, wy, wz = params[b, 6], params[b, 7], params[b, 8]
    ox, oy, oz = params[b, 9], params[b, 10], params[b, 11]
    load = ti.Vector([0.0] * 6)
    m = ti.Vector([0.0] * 10)
    for i in ti.static(range(27)):
        cx, cy, cz = ti.static(VELOCITIES[i])
        f = 0.0  # f_i − w_i
        blocked = False
        if ti.static(i != 0):
            blocked = (mask >> i) & 1 != 0
        if blocked:
            q = slot_q[s, i]
            hx = x - q * cx - ox
            hy = y - q * cy - oy
            hz = z - q * cz - oz
            # wall velocity at the hit point: ω × (hit − centre of mass)
            uwx = wy * hz - wz * hy
            uwy = wz * hx - wx * hz
            uwz = wx * hy - wy * hx
            f_out = _rebuild(
                ti.static(OPPOSITE[i]), r0, vx0, vy0, vz0, own_v2, qxx, qyy, qzz, qxy, qxz, qyz
            )
            if wall_rule == 1:
                # the cell's own ρ and stress at the wall's velocity (lattice.WALL_RULES)
                uw2 = uwx * uwx + uwy * uwy + uwz * uwz
                f = _rebuild(i, r0, uwx, uwy, uwz, uw2, qxx, qyy, qzz, qxy, qxz, qyz)
            else:
                f = f_out + 6.0 * ti.static(WEIGHTS[i]) * r0 * _dot_c(i, uwx, uwy, uwz)
            # momentum given to the wall (Galilean-invariant exchange, Wen et al. 2014)
            dpx = -ti.static(float(cx)) * (f_out + f) - uwx * (f_out - f)
            dpy = -ti.static(float(cy)) * (f_out + f) - uwy * (f_out - f)
            dpz = -ti.static(float(cz)) * (f_out + f) - uwz * (f_out - f)
            load += ti.Vector(
                [dpx, dpy, dpz, hy * dpz - hz * dpy, hz * dpx - hx * dpz, hx * dpy - hy * dpx]
            )
            f -= ti.static(WEIGHTS[i])
        else:
            xn, yn, zn = x - cx, y - cy, z - cz
            inside = True
            if ti.static(periodic):
                xn, yn, zn = _wrap(xn, n), _wrap(yn, n), _wrap(zn, n)
            else:
                inside = 0 <= xn < n and 0 <= yn < n and 0 <= zn < n
            if inside:
                r, vx, vy, vz, pxx, pyy, pzz, pxy, pxz, pyz = _load(
                    src32, src16, ((b * n + xn) * n + yn) * n + zn, p_inv
                )
                f = _deviation(
                    i, r, vx, vy, vz, vx * vx + vy * vy + vz * vz, pxx, pyy, pzz, pxy, pxz, pyz
                )
            else:
                f = _deviation(i, 1.0, fx0, fy0, fz0, far_v2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        _accumulate(i, f, m)
    if s >= 0:
        for k in ti.static(range(6)):
            ti.atomic_add(wall_load[b, k], ti.cast(load[k] * FORCE_SCALE, ti.i64))
    _collide_store(m, gx, gy, gz, tau, smag, positivity, dst32, dst16, c, p_scale, p_dtype)


@ti.kernel
def stream_bulk(
    src32: ti.types.ndarray(),
    src16: ti.types.ndarray(),
    dst32: ti.types.ndarray(),
    dst16: ti.types.ndarray(),
    params: ti.types.ndarray(),
    nb: ti.i32,
    n: ti.i32,
    tau: ti.f32,
    smag: ti.f32,
    positivity: ti.i32,
    p_scale: ti.f32,
    p_dtype: ti.template(),
):
    """Every interior cell as if no wall were near: branch-free, the hot loop.

    Cut cells are then recomputed by ``stream_cut`` (reading the same ``src``), borders by
    ``stream_border``; the three kernels together are one lattice step.
    """
    p_inv = 1.0 / p_scale
    nn = n * n
    for b, x, y in ti.ndrange(nb, (1, n - 1), (1, n - 1)):
        gx, gy, gz = -params[b, 0], -params[b, 1], -params[b, 2]
        row = ((b * n + x) * n + y) * n
        # a serial inner loop along z: index arithmetic is amortised over the row
        for z in range(1, n - 1):
            c = row + z
            m = ti.Vector([0.0] * 10)
            for i in ti.static(range(27)):
                cx, cy, cz = ti.static(VELOCITIES[i])
                r, vx, vy, vz, pxx, pyy, pzz, pxy, pxz, pyz = _load(
                    src32,
                    src16,
                    c - (ti.static(cx) * nn + ti.static(cy) * n + ti.static(cz)),
                    p_inv,
                )
                f = _deviation(
                    i, r, vx, vy, vz, vx * vx + vy * vy + vz * vz, pxx, pyy, pzz, pxy, pxz, pyz
                )
                _accumulate(i, f, m)
            _collide_store(m, gx, gy, gz, tau, smag, positivity, dst32, dst16, c, p_scale, p_dtype)


@ti.kernel
def stream_border(
    src32: ti.types.ndarray(),
    src16: ti.types.ndarray(),
    dst32: ti.types.ndarray(),
    dst16: ti.types.ndarray(),
    params: ti.types.ndarray(),
    slot: ti.types.ndarray(),
    slot_mask: ti.types.ndarray(),
    slot_q: ti.types.ndarray(),
    wall_load: ti.types.ndarray(),
    wall_rule: ti.i32,
    nb: ti.i32,
    n: ti.i32,
    tau: ti.f32,
    smag: ti.f32,
    positivity: ti.i32,
    p_scale: ti.f32,
    periodic: ti.template(),
    p_dtype: ti.template(),
):
    """The cells on the domain faces: far-field equilibrium (or periodic) pulls."""
    p_inv = 1.0 / p_scale
    for b, x, y in ti.ndrange(nb, n, n):
        edge_row = x == 0 or x == n - 1 or y == 0 or y == n - 1
        step = 1 if edge_row else n - 1
        count = n if edge_row else 2
        for k in range(count):
            z = k * step
            s = slot[((b * n + x) * n + y) * n + z]
            _general_cell(
                b,
                x,
                y,
                z,
                s,
                src32,
                src16,
                dst32,
                dst16,
                params,
                slot_mask,
                slot_q,
                wall_load,
                wall_rule,
                n,
                tau,
                smag,
                positivity,
                p_inv,
                p_scale,
                periodic,
                p_dtype,
            )


@ti.kernel
def stream_cut(
    src32: ti.types.ndarray(),
    src16: ti.types.ndarray(),
    dst32: ti.types.ndarray(),
    dst16: ti.types.ndarray(),
    params: ti.types.ndarray(),
    slot_cell: ti.types.ndarray(),
    slot_mask: ti.types.ndarray(),
    slot_q: ti.types.ndarray(),
    counters: ti.types.ndarray(),
    wall_load: ti.types.ndarray(),
    wall_rule: ti.i32,
    n: ti.i32,
    tau: ti.f32,
    smag: ti.f32,
    positivity: ti.i32,
    p_scale: ti.f32,
    p_dtype: ti.template(),
):
    """The interior cut cells: the wall rule on their cut links and momentum exchange."""
    p_inv = 1.0 / p_scale
    used = ti.min(counters[0], slot_cell.shape[0])
    for s in range(used):
        b, x, y, z = slot_cell[s, 0], slot_cell[s, 1], slot_cell[s, 2], slot_cell[s, 3]
        if 1 <= x < n - 1 and 1 <= y < n - 1 and 1 <= z < n - 1:
            _general_cell(
                b,
                x,
                y,
                z,
                s,
                src32,
                src16,
                dst32,
                dst16,
                params,
                slot_mask,
                slot_q,
                wall_load,
                wall_rule,
                n,
                tau,
                smag,
                positivity,
                p_inv,
                p_scale,
                False,
                p_dtype,
            )


@ti.kernel
def fill_uniform(
    dst32: ti.types.ndarray(),
    dst16: ti.types.ndarray(),
    params: ti.types.ndarray(),
    cells: ti.i32,
    p_dtype: ti.template(),
):
    """Every cell at ρ = 1, velocity = the far-field velocity of its simulation, P = 0."""
    total = dst32.shape[0] // 4
    for c in range(total):
        b = c // cells
        dst32[c] = 1.0
        for k in ti.static(range(3)):
            dst32[(1 + k) * total + c] = params[b, 3 + k]
        for k in ti.static(range(6)):
            dst16[k * total + c] = ti.cast(0.0, p_dtype)


@ti.func
def _non_finite(x):
    """NaN or ±inf, read off the exponent bits: Taichi compiles with fast math, under which
    the usual ``x != x`` test is folded away."""
    return (ti.bit_cast(x, ti.i32) & 0x7F800000) == 0x7F800000


@ti.kernel
def health(src32: ti.types.ndarray(), out: ti.types.ndarray(), cells: ti.i32):
    """Per simulation: out[b] = (min ρ, max ρ, max |v|², count of non-finite cells)."""
    nb = out.shape[0]
    for b in range(nb):
        out[b, 0] = 1e30
        out[b, 1] = -1e30
        out[b, 2] = 0.0
        out[b, 3] = 0.0
    total = src32.shape[0] // 4
    for c in range(total):
        b = c // cells
        r = src32[c]
        vx = src32[total + c]
        vy = src32[2 * total + c]
        vz = src32[3 * total + c]
        v2 = vx * vx + vy * vy + vz * vz
        if _non_finite(r) or _non_finite(v2) or ti.abs(r) > 1e30 or v2 > 1e30:
            ti.atomic_add(out[b, 3], 1.0)
        else:
            ti.atomic_min(out[b, 0], r)
            ti.atomic_max(out[b, 1], r)
            ti.atomic_max(out[b, 2], v2)
