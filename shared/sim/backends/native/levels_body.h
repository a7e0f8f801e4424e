/* The kernels of levels.c for one element type PTYPE of the second-order moments; included
 * twice (suffix SFX = f16 or f32). */

#define LV_CAT2(a, b) a##_##b
#define LV_CAT(a, b) LV_CAT2(a, b)
#define LNAME(a) LV_CAT(a, SFX)

/* m += w · (ρ, ρv*) and wp · P of cell c. */
static inline void LNAME(gather)(const float *s32, const PTYPE *s16, size_t total, size_t c,
                                 float w, float wp, float p_inv, float *m) {
    const float r = s32[c];
    m[0] += w * r;
    for (int k = 1; k < 4; k++) m[k] += w * r * s32[k * total + c];
    if (wp != 0.0f)
        for (int k = 0; k < 6; k++) m[4 + k] += wp * (float)s16[k * total + c] * p_inv;
}

/* Cell c of a level from m = (ρ, ρv*, P): v* = (ρv*) / ρ + shift, P · ratio. */
static inline void LNAME(put)(float *d32, PTYPE *d16, size_t total, size_t c, const float *m,
                              const float *shift, float ratio, float p_scale) {
    const float inv = 1.0f / m[0];
    d32[c] = m[0];
    for (int k = 1; k < 4; k++) d32[k * total + c] = m[k] * inv + shift[k - 1];
    for (int k = 0; k < 6; k++) d16[k * total + c] = (PTYPE)(m[4 + k] * ratio * p_scale);
}

/* m += the parent's ρ, ρv* (weights wa, wb of its states a and b) and P (pa, pb) at the
 * point of quadratic weights wx, wy, wz about parent node (px, py, pz) of simulation b. */
static inline void LNAME(interpolate)(const float *a32, const PTYPE *a16, const float *b32,
                                      const PTYPE *b16, size_t tc, int b, int nc, int px,
                                      int py, int pz, const float *wx, const float *wy,
                                      const float *wz, float wa, float wb, float pa, float pb,
                                      float p_inv, float *m) {
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            for (int l = 0; l < 3; l++) {
                const float w = wx[i] * wy[k] * wz[l];
                const size_t c = (((size_t)b * nc + px - 1 + i) * nc + py - 1 + k) * nc + pz - 1 + l;
                if (wa != 0.0f || pa != 0.0f)
                    LNAME(gather)(a32, a16, tc, c, w * wa, w * pa, p_inv, m);
                if (wb != 0.0f || pb != 0.0f)
                    LNAME(gather)(b32, b16, tc, c, w * wb, w * pb, p_inv, m);
            }
}

/* The face ghosts' stress made consistent with the finer level's own velocities (called by
 * samara_level_ghosts once the ghosts hold the parent's ρ, v*, P). At τ near ½ the stored
 * stress P ≈ ρ c_s² S is almost all the part that cancels the streaming's own diffusion,
 * c_s²/2 against a viscosity c_s² (τ − ½): a node's P must agree with the strain its links
 * see to within (τ − ½) of itself, or the interface adds a viscosity of its own. The
 * parent's P agrees with the strain of the parent's field, interpolated; the finer level's
 * nodes next to the ghosts move apart from that interpolant (by the interpolation's error
 * and by what the finer level resolves better), and the links between them and the ghosts
 * carry the difference. Each face ghost's P therefore gains the finer level's P of the
 * strain of d = v* − I[v*] (the finer level's velocity less the parent's interpolant at the
 * same place and time), by centred differences over the ghost's neighbours along the face's
 * normal: d is 0 on the ghost layer (it holds the interpolant) and beyond it, so the
 * normal derivative is ± d(inner neighbour) / 2 and the tangential ones vanish; edge and
 * corner ghosts, whose neighbours along every axis are ghosts or beyond, keep the parent's
 * P. (a32, b32) the parent at t and t + 1, mixed as wa, wb (the ghosts' time). */
static void LNAME(strain_correction)(int nb, int nc, const float *a32, const float *b32,
                                     float wa, float wb, int nf, int lo, float *f32, PTYPE *f16,
                                     const float *shift, float p_scale, float strain,
                                     int threads) {
    const size_t tc = (size_t)nb * nc * nc * nc, tf = (size_t)nb * nf * nf * nf;
    const int inner = nf - 2, rows = nb * 6 * inner;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int row = 0; row < rows; row++) {
        const int b = row / (6 * inner), face = (row / inner) % 6, u = 1 + row % inner;
        const int axis = face / 2, high = face % 2;
        const float sign = high ? -0.5f : 0.5f; /* ∂_n d = (d(j + 1) − d(j − 1)) / 2 */
        for (int v = 1; v <= inner; v++) {
            int j[3], n1[3];
            j[axis] = high ? nf - 1 : 0;
            j[(axis + 1) % 3] = u;
            j[(axis + 2) % 3] = v;
            for (int a = 0; a < 3; a++) n1[a] = j[a];
            n1[axis] = high ? nf - 2 : 1;
            const size_t g = (((size_t)b * nf + j[0]) * nf + j[1]) * nf + j[2];
            const size_t c1 = (((size_t)b * nf + n1[0]) * nf + n1[1]) * nf + n1[2];
            /* the parent's interpolant of ρ and ρv* at the inner neighbour */
            float wx[3], wy[3], wz[3], m[10] = {0.0f};
            const int px = parent_of(n1[0], lo, wx), py = parent_of(n1[1], lo, wy);
            const int pz = parent_of(n1[2], lo, wz);
            LNAME(interpolate)(a32, NULL, b32, NULL, tc, b, nc, px, py, pz, wx, wy, wz, wa, wb,
                               0.0f, 0.0f, 0.0f, m);
            float grad[3]; /* ∂_n d_c */
            for (int k = 0; k < 3; k++)
                grad[k] = sign * (f32[(k + 1) * tf + c1] - (m[k + 1] / m[0] + shift[3 * b + k]));
            /* ρ S of the normal derivative alone: S_nn = ∂_n d_n, S_nc = ∂_n d_c / 2 */
            const float rs = strain * f32[g];
            float dp[6] = {0.0f};
            dp[axis] = rs * grad[axis];
            for (int k = 0; k < 3; k++)
                if (k != axis) dp[2 + axis + k] += 0.5f * rs * grad[k]; /* xy 3, xz 4, yz 5 */
            for (int k = 0; k < 6; k++)
                f16[k * tf + g] = (PTYPE)((float)f16[k * tf + g] + dp[k] * p_scale);
        }
    }
}

/* The ghost layer of a finer level (edge nf, block from parent node lo) from its parent
 * (edge nc) at parent time t + theta: (a32, a16) the parent at t, (b32, b16) at t + 1.
 * every != 0: every node of the finer level, not only its ghosts (a level started from its
 * parent). shift (B, 3): added to v*; ratio: the finer level's P over its parent's; strain:
 * the finer level's P over ρ S at a uniform strain rate S, 2 c_s² (1 − τ_f), for the face
 * ghosts' correction (LNAME(strain_correction); 0: none). */
int LNAME(samara_level_ghosts)(int nb, int nc, const float *a32, const PTYPE *a16,
                               const float *b32, const PTYPE *b16, float theta, float theta_p,
                               int nf, int lo, float *f32, PTYPE *f16, float ratio,
                               const float *shift, float p_scale, float strain, int every,
                               int threads) {
    const size_t tc = (size_t)nb * nc * nc * nc, tf = (size_t)nb * nf * nf * nf;
    const float p_inv = 1.0f / p_scale, wa = 1.0f - theta, wb = theta;
    const float pa = 1.0f - theta_p, pb = theta_p;
    const int rows = nb * nf * nf;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int row = 0; row < rows; row++) {
        const int b = row / (nf * nf), jx = (row / nf) % nf, jy = row % nf;
        /* a row on the shell's faces is all ghosts; inside, only its two ends */
        const int all = every || jx == 0 || jx == nf - 1 || jy == 0 || jy == nf - 1;
        float wx[3], wy[3], wz[3];
        const int px = parent_of(jx, lo, wx), py = parent_of(jy, lo, wy);
        const size_t row_f = (((size_t)b * nf + jx) * nf + jy) * nf;
        if (all) {
            /* a whole row: interpolate across x and y once for each parent z it reaches
             * (lo − 2 … lo + K + 1), then along z for each node */
            const int z0 = lo - 2, nz = nf / 2 + 3;
            float col[nz][10];
            for (int z = 0; z < nz; z++) {
                for (int q = 0; q < 10; q++) col[z][q] = 0.0f;
                for (int i = 0; i < 3; i++)
                    for (int k = 0; k < 3; k++) {
                        const float w = wx[i] * wy[k];
                        const size_t c = (((size_t)b * nc + px - 1 + i) * nc + py - 1 + k) * nc + z0 + z;
                        if (wa != 0.0f || pa != 0.0f)
                            LNAME(gather)(a32, a16, tc, c, w * wa, w * pa, p_inv, col[z]);
                        if (wb != 0.0f || pb != 0.0f)
                            LNAME(gather)(b32, b16, tc, c, w * wb, w * pb, p_inv, col[z]);
                    }
            }
            for (int jz = 0; jz < nf; jz++) {
                const int pz = parent_of(jz, lo, wz) - 1 - z0;
                float m[10];
                for (int q = 0; q < 10; q++)
                    m[q] = wz[0] * col[pz][q] + wz[1] * col[pz + 1][q] + wz[2] * col[pz + 2][q];
                LNAME(put)(f32, f16, tf, row_f + jz, m, shift + 3 * b, ratio, p_scale);
            }
            continue;
        }
        /* inside the shell: the two ends of the row only */
        for (int jz = 0; jz < nf; jz += nf - 1) {
            const int pz = parent_of(jz, lo, wz);
            float m[10] = {0.0f};
            LNAME(interpolate)(a32, a16, b32, b16, tc, b, nc, px, py, pz, wx, wy, wz, wa, wb, pa,
                               pb, p_inv, m);
            LNAME(put)(f32, f16, tf, row_f + jz, m, shift + 3 * b, ratio, p_scale);
        }
    }
    if (strain != 0.0f && !every)
        LNAME(strain_correction)(nb, nc, a32, b32, wa, wb, nf, lo, f32, f16, shift, p_scale,
                                 strain, threads);
    return 0;
}

/* The K³ covered nodes of a parent (edge nc, block from node lo) from the finer level (edge
 * nf = 2K + 2) at the same time, its ghosts included; shift (B, 3) added to v*, ratio: the
 * parent's P over the finer level's; P mixed with p_mix of the finer level's earlier state
 * (g32, g16). order 4: the tensor product of the cubic midpoint weights (−1, 9, 9, −1)/16
 * over the four finer nodes about the parent node on each axis, a filter that removes the
 * finer level's shortest wave (±1 from node to node) and keeps smooth fields to fourth
 * order; order 2: the mean of the 2³ children, which removes it too but damps a smooth
 * field by (kh)²/8 an axis, h the finer spacing (docs/studies/refinement.md). */
int LNAME(samara_level_restrict)(int nb, int nc, float *c32, PTYPE *c16, int nf, int lo,
                                 const float *f32, const PTYPE *f16, const float *g32,
                                 const PTYPE *g16, float p_mix, float ratio,
                                 const float *shift, float p_scale, int order, int threads) {
    static const float W4[4] = {-0.0625f, 0.5625f, 0.5625f, -0.0625f};
    static const float W2[4] = {0.0f, 0.5f, 0.5f, 0.0f};
    const float *W = order == 2 ? W2 : W4;
    const int first = order == 2 ? 1 : 0, last = order == 2 ? 3 : 4;
    const size_t tc = (size_t)nb * nc * nc * nc, tf = (size_t)nb * nf * nf * nf;
    const int k_cells = (nf - 2) / 2, rows = nb * k_cells * k_cells;
    const float p_inv = 1.0f / p_scale;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int row = 0; row < rows; row++) {
        const int b = row / (k_cells * k_cells), ix = (row / k_cells) % k_cells;
        const int iy = row % k_cells;
        for (int iz = 0; iz < k_cells; iz++) {
            float m[10] = {0.0f};
            /* node 2i + {0, 1, 2, 3}: the children 2i + 1, 2i + 2 and one beyond each */
            for (int i = first; i < last; i++)
                for (int k = first; k < last; k++)
                    for (int l = first; l < last; l++) {
                        const size_t f =
                            (((size_t)b * nf + 2 * ix + i) * nf + 2 * iy + k) * nf + 2 * iz + l;
                        const float w = W[i] * W[k] * W[l];
                        LNAME(gather)(f32, f16, tf, f, w, w * (1.0f - p_mix), p_inv, m);
                        if (p_mix != 0.0f) LNAME(gather)(g32, g16, tf, f, 0.0f, w * p_mix, p_inv, m);
                    }
            const size_t c = (((size_t)b * nc + lo + ix) * nc + lo + iy) * nc + lo + iz;
            LNAME(put)(c32, c16, tc, c, m, shift + 3 * b, ratio, p_scale);
        }
    }
    return 0;
}

/* The ten moments of cell c as rebuild_q takes them: ρ − 1, v*, |v*|², P, P v*, tr P. */
typedef struct {
    float r1, vx, vy, vz, v2, p[6], qx, qy, qz, tr;
} LNAME(cell);

static inline LNAME(cell) LNAME(load)(const float *s32, const PTYPE *s16, size_t total,
                                      size_t c, float p_inv) {
    LNAME(cell) m;
    for (int k = 0; k < 6; k++) m.p[k] = (float)s16[k * total + c] * p_inv;
    m.r1 = s32[c] - 1.0f;
    m.vx = s32[total + c];
    m.vy = s32[2 * total + c];
    m.vz = s32[3 * total + c];
    m.v2 = m.vx * m.vx + m.vy * m.vy + m.vz * m.vz;
    m.qx = m.p[0] * m.vx + m.p[3] * m.vy + m.p[4] * m.vz;
    m.qy = m.p[3] * m.vx + m.p[1] * m.vy + m.p[5] * m.vz;
    m.qz = m.p[4] * m.vx + m.p[5] * m.vy + m.p[2] * m.vz;
    m.tr = m.p[0] + m.p[1] + m.p[2];
    return m;
}

/* f_i − w_i (dev) and f_i (full) of a loaded cell, rebuilt as the streaming rebuilds it. */
static inline void LNAME(rebuilt)(const LNAME(cell) *m, int cx, int cy, int cz, float *dev,
                                  float *full) {
    *dev = rebuild_q(cx, cy, cz, m->r1, m->vx, m->vy, m->vz, m->v2, m->p[0], m->p[1], m->p[2],
                     m->p[3], m->p[4], m->p[5], m->qx, m->qy, m->qz, m->tr);
    *full = *dev + weight_of(cx, cy, cz);
}

/* The same from storage. */
static inline void LNAME(pull)(const float *s32, const PTYPE *s16, size_t total, size_t c,
                               int cx, int cy, int cz, float p_inv, float *dev, float *full) {
    const LNAME(cell) m = LNAME(load)(s32, s16, total, c, p_inv);
    LNAME(rebuilt)(&m, cx, cy, cz, dev, full);
}

/* acc (mass, momentum) += what the covered block gained from shell node (b, x, y, z) in
 * this level's stream from state s: the f_i it pulled from the block less those the block
 * pulled from it. */
static inline void LNAME(parent_exchange)(const float *s32, const PTYPE *s16, size_t total,
                                          int nc, int b, int x, int y, int z, int lo, int k,
                                          float p_inv, double *acc) {
#define IN_BLOCK(a, c, d) ((a) >= lo && (a) < lo + k && (c) >= lo && (c) < lo + k && \
                           (d) >= lo && (d) < lo + k)
    for (int i = 1; i < 27; i++) {
        const int cx = VEL[i][0], cy = VEL[i][1], cz = VEL[i][2];
        float dev, full;
        if (IN_BLOCK(x + cx, y + cy, z + cz)) { /* the block pulls f_i of this node */
            LNAME(pull)(s32, s16, total, (((size_t)b * nc + x) * nc + y) * nc + z, cx, cy, cz,
                        p_inv, &dev, &full);
            acc[0] += dev;
            acc[1] += cx * full;
            acc[2] += cy * full;
            acc[3] += cz * full;
        }
        if (IN_BLOCK(x - cx, y - cy, z - cz)) { /* this node pulls f_i of the block */
            const size_t c = (((size_t)b * nc + x - cx) * nc + y - cy) * nc + z - cz;
            LNAME(pull)(s32, s16, total, c, cx, cy, cz, p_inv, &dev, &full);
            acc[0] -= dev;
            acc[1] -= cx * full;
            acc[2] -= cy * full;
            acc[3] -= cz * full;
        }
    }
#undef IN_BLOCK
}

/* The exchange across a finer level's interface, to make it conservative (refluxing):
 * flux (B, S, S, S, 4) float64, S = K + 2, entry (X − lo + 1) for parent node X of the shell
 * around the block (the block's own entries stay 0), mass and momentum in parent cells.
 * side 0 (the parent, state s at t, edge n = nc): flux −= what the parent's stream moved
 * from X into the block, net; side 1 (the finer level, state s of a half step, edge
 * n = nf): flux += weight · what the finer level's stream moved from its ghosts within X's
 * cell into its own nodes, net. samara_level_reflux then takes flux away from X. */
int LNAME(samara_level_flux)(int nb, int n, const float *s32, const PTYPE *s16, int side,
                             int lo, int k, float weight, float p_scale, double *flux,
                             int threads) {
    const size_t total = (size_t)nb * n * n * n;
    const int sn = k + 2, rows = nb * sn * sn;
    const float p_inv = 1.0f / p_scale;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int row = 0; row < rows; row++) {
        const int b = row / (sn * sn), ix = (row / sn) % sn, iy = row % sn;
        const int inner = ix > 0 && ix < sn - 1 && iy > 0 && iy < sn - 1;
        for (int iz = 0; iz < sn; iz += inner ? sn - 1 : 1) {
            double acc[4] = {0.0, 0.0, 0.0, 0.0};
            if (side == 0) {
                LNAME(parent_exchange)(s32, s16, total, n, b, lo - 1 + ix, lo - 1 + iy,
                                       lo - 1 + iz, lo, k, p_inv, acc);
                for (int q = 0; q < 4; q++) acc[q] = -acc[q];
            } else {
                /* the children of X in the finer level (ghosts all: X is outside the block)
                 * that exist: node 2(X − lo) + 1 + {0, 1} on each axis, within [0, n) */
                for (int a = 0; a < 8; a++) {
                    const int gx = 2 * (ix - 1) + 1 + (a & 1), gy = 2 * (iy - 1) + 1 + (a >> 1 & 1);
                    const int gz = 2 * (iz - 1) + 1 + (a >> 2 & 1);
                    if (gx < 0 || gx >= n || gy < 0 || gy >= n || gz < 0 || gz >= n) continue;
                    const size_t g = (((size_t)b * n + gx) * n + gy) * n + gz;
                    const LNAME(cell) ghost = LNAME(load)(s32, s16, total, g, p_inv);
                    for (int i = 1; i < 27; i++) {
                        const int cx = VEL[i][0], cy = VEL[i][1], cz = VEL[i][2];
                        const int x = gx + cx, y = gy + cy, z = gz + cz;
                        if (x < 1 || x > n - 2 || y < 1 || y > n - 2 || z < 1 || z > n - 2)
                            continue;
                        /* node x pulls f_i of the ghost; the ghost would pull f_ī of x */
                        float din, fin, dout, fout;
                        LNAME(rebuilt)(&ghost, cx, cy, cz, &din, &fin);
                        LNAME(pull)(s32, s16, total, (((size_t)b * n + x) * n + y) * n + z,
                                    -cx, -cy, -cz, p_inv, &dout, &fout);
                        acc[0] += weight * (din - dout);
                        acc[1] += weight * cx * (fin + fout);
                        acc[2] += weight * cy * (fin + fout);
                        acc[3] += weight * cz * (fin + fout);
                    }
                }
            }
            double *out = flux + (((size_t)b * sn + ix) * sn + iy) * sn * 4 + 4 * (size_t)iz;
            for (int q = 0; q < 4; q++) out[q] += acc[q];
        }
    }
    return 0;
}

#undef LNAME
#undef LV_CAT
#undef LV_CAT2
