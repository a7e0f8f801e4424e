# mypy: disable-error-code="valid-type"
"""Cut cells: which lattice links the seed's triangles cross, recomputed every step.

Each of the 13 lattice line directions d has its lines indexed by two integers (the line's
coordinates across d). A triangle is projected along d onto those two coordinates; every
integer point inside the projected triangle is a lattice line that crosses it, and where
along the line it crosses gives the cut link and its wall fraction q. Work is therefore
proportional to the number of triangles (times the handful of lines each one touches),
never to cells × triangles.

Seams: the inside test uses edge functions evaluated with the edge's two vertices in a
canonical order (lower vertex index first), so a line through the edge shared by two
triangles gets bit-identical values in both and lands in at least one of them; a point on
the edge itself counts for both (a link marked twice is still one cut link).

A cut link between nodes A and B = A + d is blocked for both: at B the pull along d, at A
the pull along −d (an open shell blocks from both sides).

Arrays (lattice units, grid coordinates):

- ``verts_body``: (V, 3) float32 body-frame vertices relative to the centre of mass
- ``vert_batch``/``face_batch``: (V,)/(T,) int32 simulation index of a vertex / face
- ``rot``: (B, 3, 3) float32 body-to-world rotations; ``params`` as in ``stream``
- ``verts_grid``: (V, 3) float32 vertices in grid coordinates (output of ``place_vertices``)
- ``faces``: (T, 3) int32 global vertex indices
- ``slot`` (B·n³,) int32 (flat cell index), ``slot_cell`` (S, 4) int32 (b, x, y, z), ``slot_mask`` (S,)
  int32, ``slot_q`` (S, 27) float32: the cut cells, see ``stream``
- ``link_cell`` (L, 4) int32, ``link_dir`` (L,) int32, ``link_q`` (L,) float32: the cut
  links found this step, one record per blocked pull
- ``counters``: (4,) int32: slots used, links used, slot overflow, link overflow
"""

import taichi as ti

from shared.sim.lattice import LINE_TABLE, N_LINES

_LINES = [list(row) for row in LINE_TABLE]

_UNCLAIMED_MASK = 0x7FFFFFFF
"""atomic_and with this turns −1 (no slot) into a positive marker: a test-and-set."""


@ti.kernel
def place_vertices(
    verts_body: ti.types.ndarray(),
    vert_batch: ti.types.ndarray(),
    rot: ti.types.ndarray(),
    params: ti.types.ndarray(),
    verts_grid: ti.types.ndarray(),
):
    for v in range(verts_body.shape[0]):
        b = vert_batch[v]
        for r in ti.static(range(3)):
            verts_grid[v, r] = (
                params[b, 9 + r]
                + rot[b, r, 0] * verts_body[v, 0]
                + rot[b, r, 1] * verts_body[v, 1]
                + rot[b, r, 2] * verts_body[v, 2]
            )


@ti.func
def _flat(b, x, y, z, n):
    return ((b * n + x) * n + y) * n + z


@ti.kernel
def clear_slots(
    slot: ti.types.ndarray(), slot_cell: ti.types.ndarray(), counters: ti.types.ndarray(), n: ti.i32
):
    used = ti.min(counters[0], slot_cell.shape[0])
    for s in range(used):
        slot[_flat(slot_cell[s, 0], slot_cell[s, 1], slot_cell[s, 2], slot_cell[s, 3], n)] = -1
    counters[0] = 0
    counters[1] = 0


@ti.kernel
def reset_all_slots(slot: ti.types.ndarray(), counters: ti.types.ndarray()):
    """Dense reset, used only after an overflow (capacities are then grown)."""
    for c in slot:
        slot[c] = -1
    for k in range(4):
        counters[k] = 0


@ti.func
def _edge(au, aw, bu, bw, pu, pw):
    return (bu - au) * (pw - aw) - (bw - aw) * (pu - au)


@ti.func
def _oriented_edge(ia, au, aw, ib, bu, bw, pu, pw):
    """Edge function of a → b at p, evaluated in the canonical vertex order."""
    return _edge(au, aw, bu, bw, pu, pw) if ia < ib else -_edge(bu, bw, au, aw, pu, pw)


@ti.func
def _claim(
    b,
    x,
    y,
    z,
    n,
    slot: ti.template(),
    slot_cell: ti.template(),
    slot_mask: ti.template(),
    slot_q: ti.template(),
    counters: ti.template(),
):
    c = _flat(b, x, y, z, n)
    old = ti.atomic_and(slot[c], _UNCLAIMED_MASK)
    if old == -1:
        s = ti.atomic_add(counters[0], 1)
        if s < slot_cell.shape[0]:
            slot[c] = s
            slot_cell[s, 0] = b
            slot_cell[s, 1] = x
            slot_cell[s, 2] = y
            slot_cell[s, 3] = z
            slot_mask[s] = 0
            for i in range(27):
                slot_q[s, i] = 2.0
        else:
            counters[2] = 1


@ti.func
def _record(
    b,
    x,
    y,
    z,
    direction,
    q,
    link_cell: ti.template(),
    link_dir: ti.template(),
    link_q: ti.template(),
    counters: ti.template(),
):
    k = ti.atomic_add(counters[1], 1)
    if k < link_dir.shape[0]:
        link_cell[k, 0] = b
        link_cell[k, 1] = x
        link_cell[k, 2] = y
        link_cell[k, 3] = z
        link_dir[k] = direction
        link_q[k] = q
    else:
        counters[3] = 1


@ti.kernel
def find_links(
    verts_grid: ti.types.ndarray(),
    faces: ti.types.ndarray(),
    face_batch: ti.types.ndarray(),
    n: ti.i32,
    slot: ti.types.ndarray(),
    slot_cell: ti.types.ndarray(),
    slot_mask: ti.types.ndarray(),
    slot_q: ti.types.ndarray(),
    link_cell: ti.types.ndarray(),
    link_dir: ti.types.ndarray(),
    link_q: ti.types.ndarray(),
    counters: ti.types.ndarray(),
):
    """Claim the slot of every cell a triangle's lines cut and record each cut link, then
    mark each recorded link in its slot (mask bit, smallest q): one launch a step."""
    lines = ti.Matrix(_LINES, ti.i32)
    for t in range(faces.shape[0]):
        b = face_batch[t]
        i0, i1, i2 = faces[t, 0], faces[t, 1], faces[t, 2]
        p0 = ti.Vector([verts_grid[i0, 0], verts_grid[i0, 1], verts_grid[i0, 2]])
        p1 = ti.Vector([verts_grid[i1, 0], verts_grid[i1, 1], verts_grid[i1, 2]])
        p2 = ti.Vector([verts_grid[i2, 0], verts_grid[i2, 1], verts_grid[i2, 2]])
        for li in range(N_LINES):
            vel, opp, k, a, c = lines[li, 0], lines[li, 1], lines[li, 2], lines[li, 3], lines[li, 4]
            da, dc = ti.cast(lines[li, 5], ti.f32), ti.cast(lines[li, 6], ti.f32)
            # line coordinates (u, w) and position s along the line of each vertex
            s0, s1, s2 = p0[k], p1[k], p2[k]
            u0 = p0[a] - da * s0
            u1 = p1[a] - da * s1
            u2 = p2[a] - da * s2
            w0 = p0[c] - dc * s0
            w1 = p1[c] - dc * s1
            w2 = p2[c] - dc * s2
            ulo = ti.cast(ti.ceil(ti.min(u0, u1, u2)), ti.i32)
            uhi = ti.cast(ti.floor(ti.max(u0, u1, u2)), ti.i32)
            wlo = ti.cast(ti.ceil(ti.min(w0, w1, w2)), ti.i32)
            whi = ti.cast(ti.floor(ti.max(w0, w1, w2)), ti.i32)
            for uu in range(ulo, uhi + 1):
                for ww in range(wlo, whi + 1):
                    pu, pw = ti.cast(uu, ti.f32), ti.cast(ww, ti.f32)
                    e0 = _oriented_edge(i1, u1, w1, i2, u2, w2, pu, pw)  # opposite vertex 0
                    e1 = _oriented_edge(i2, u2, w2, i0, u0, w0, pu, pw)  # opposite vertex 1
                    e2 = _oriented_edge(i0, u0, w0, i1, u1, w1, pu, pw)  # opposite vertex 2
                    total = e0 + e1 + e2
                    inside = (e0 >= 0 and e1 >= 0 and e2 >= 0) or (e0 <= 0 and e1 <= 0 and e2 <= 0)
                    if inside and total != 0.0:
                        sh = (e0 * s0 + e1 * s1 + e2 * s2) / total
                        lo = ti.cast(ti.floor(sh), ti.i32)
                        for side in range(2):
                            m = lo + side  # node parameter along the line
                            x = ti.Vector([0, 0, 0])
                            x[k] = m
                            x[a] = uu + lines[li, 5] * m
                            x[c] = ww + lines[li, 6] * m
                            # at B = A + d the pull along d is cut, at A the pull along −d
                            direction = vel if side == 1 else opp
                            q = ti.cast(m, ti.f32) - sh if side == 1 else sh - ti.cast(m, ti.f32)
                            if 0 <= x[0] < n and 0 <= x[1] < n and 0 <= x[2] < n:
                                _claim(
                                    b,
                                    x[0],
                                    x[1],
                                    x[2],
                                    n,
                                    slot,
                                    slot_cell,
                                    slot_mask,
                                    slot_q,
                                    counters,
                                )
                                _record(
                                    b,
                                    x[0],
                                    x[1],
                                    x[2],
                                    direction,
                                    q,
                                    link_cell,
                                    link_dir,
                                    link_q,
                                    counters,
                                )
    # then each cut link into its cell's slot (a second top-level loop: Taichi runs it after
    # the first has finished, so every slot is claimed by then)
    used = ti.min(counters[1], link_dir.shape[0])
    for k in range(used):
        s = slot[_flat(link_cell[k, 0], link_cell[k, 1], link_cell[k, 2], link_cell[k, 3], n)]
        if 0 <= s < slot_mask.shape[0]:
            i = link_dir[k]
            ti.atomic_or(slot_mask[s], 1 << i)
            ti.atomic_min(slot_q[s, i], link_q[k])
