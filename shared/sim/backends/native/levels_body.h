/* The kernels of levels.c for one element type PTYPE of the second-order moments; included
 * twice (suffix SFX = f16 or f32). */

#define LV_CAT2(a, b) a##_##b
#define LV_CAT(a, b) LV_CAT2(a, b)
#define LNAME(a) LV_CAT(a, SFX)

/* Cell c of a level from m = (ρ, ρv*, P): v* = (ρv*) / ρ + shift, P · ratio. */
static inline void LNAME(put)(float *d32, PTYPE *d16, size_t total, size_t c, const float *m,
                              const float *shift, float ratio, float p_scale) {
    const float inv = 1.0f / m[0];
    d32[c] = m[0];
    for (int k = 1; k < 4; k++) d32[k * total + c] = m[k] * inv + shift[k - 1];
    for (int k = 0; k < 6; k++) d16[k * total + c] = (PTYPE)(m[4 + k] * ratio * p_scale);
}

/* The parent at t + θ on the cube of its nodes that the ghosts' stencils reach, [lo − 2,
 * lo + K + 2) on each axis (edge e = K + 4): component q (ρ, ρv*, P) of node (x, y, z) of
 * simulation b at cube[q · ce + ((b · e + x) · e + y) · e + z], ce = B e³; ρ and ρv* mixed
 * as wa, wb of the parent's states at t (a) and t + 1 (b), P as pa, pb. */
static void LNAME(parent_cube)(int nb, int nc, const float *a32, const PTYPE *a16,
                               const float *b32, const PTYPE *b16, int lo, int e, float wa,
                               float wb, float pa, float pb, float p_inv, float *cube,
                               int threads) {
    const size_t tc = (size_t)nb * nc * nc * nc, ce = (size_t)nb * e * e * e;
    const int rows = nb * e * e;
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
    {
        float p[6 * e];
#pragma omp for schedule(static)
        for (int row = 0; row < rows; row++) {
            const int b = row / (e * e), x = row / e % e, y = row % e;
            const size_t src = (((size_t)b * nc + lo - 2 + x) * nc + lo - 2 + y) * nc + lo - 2;
            float *dst = cube + (size_t)row * e;
            for (int q = 0; q < 10; q++)
                for (int z = 0; z < e; z++) dst[q * ce + z] = 0.0f;
            for (int s = 0; s < 2; s++) {
                const float w = s ? wb : wa, wp = s ? pb : pa;
                const float *s32 = s ? b32 : a32;
                const PTYPE *s16 = s ? b16 : a16;
                if (w == 0.0f && wp == 0.0f) continue;
                const float *r = s32 + src;
#pragma GCC ivdep /* the cube is not the parent's state: else gcc keeps this loop scalar */
                for (int z = 0; z < e; z++) {
                    const float wr = w * r[z];
                    dst[z] += wr;
                    for (int k = 1; k < 4; k++) dst[k * ce + z] += wr * r[k * tc + z];
                }
                if (wp == 0.0f) continue;
                for (int k = 0; k < 6; k++) LNAME(widen)(s16 + k * tc + src, p + k * e, e, p_inv);
                for (int k = 0; k < 6; k++)
                    for (int z = 0; z < e; z++) dst[(4 + k) * ce + z] += wp * p[k * e + z];
            }
        }
    }
}

/* r[q · e + Z] (q < comps): plane t (components q · te + Y · e + Z) contracted along Y with
 * the weights w about node y. */
static inline void LNAME(contract)(const float *t, size_t te, int e, int y, const float *w,
                                   int comps, float *r) {
    for (int q = 0; q < comps; q++) {
        const float *s = t + q * te + (size_t)(y - 1) * e;
        for (int z = 0; z < e; z++) r[q * e + z] = w[0] * s[z] + w[1] * s[e + z] + w[2] * s[2 * e + z];
    }
}

/* m[q] (q < comps): row r (components q · e + Z) at the point of weights w about node z. */
static inline void LNAME(point)(const float *r, int e, int z, const float *w, int comps,
                                float *m) {
    for (int q = 0; q < comps; q++)
        m[q] = w[0] * r[q * e + z - 1] + w[1] * r[q * e + z] + w[2] * r[q * e + z + 1];
}

/* m[q] (q < comps): plane t (as LNAME(contract) takes it) at the point of weights wy about
 * row y and wz about node z; from r, the plane contracted along y about y, where it is
 * made (not NULL). */
static inline void LNAME(plane_point)(const float *t, size_t te, int e, const float *r, int y,
                                      const float *wy, int z, const float *wz, int comps,
                                      float *m) {
    if (r != NULL) {
        LNAME(point)(r, e, z, wz, comps, m);
        return;
    }
    float rz[30];
    for (int q = 0; q < comps; q++)
        for (int l = 0; l < 3; l++) {
            const float *s = t + q * te + (size_t)(y - 1) * e + z - 1 + l;
            rz[q * 3 + l] = wy[0] * s[0] + wy[1] * s[e] + wy[2] * s[2 * e];
        }
    LNAME(point)(rz, 3, 1, wz, comps, m);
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
 * P. near: the parent's interpolant of ρ and ρv* at each face ghost's inner neighbour, at
 * the ghosts' time (4 floats a ghost, in the order of the rows below), made by the fill. */
static void LNAME(strain_correction)(int nb, const float *near, int nf, float *f32, PTYPE *f16,
                                     const float *shift, float p_scale, float strain,
                                     int threads) {
    const size_t tf = (size_t)nb * nf * nf * nf;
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
            const float *m = near + ((size_t)row * inner + v - 1) * 4;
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

/* Where the strain correction keeps the interpolant at inner neighbour (x, y, z) of a face
 * ghost, within near of simulation b (its rows: face, then u and v as strain_correction
 * walks them). */
static inline float *LNAME(near_at)(float *near, int b, int nf, int face, int u, int v) {
    const int inner = nf - 2;
    return near + ((((size_t)b * 6 + face) * inner + u - 1) * inner + v - 1) * 4;
}

/* The ghost layer of a finer level (edge nf, block from parent node lo) from its parent
 * (edge nc) at parent time t + theta: (a32, a16) the parent at t, (b32, b16) at t + 1.
 * every != 0: every node of the finer level, not only its ghosts (a level started from its
 * parent). shift (B, 3): added to v*; ratio: the finer level's P over its parent's; strain:
 * the finer level's P over ρ S at a uniform strain rate S, 2 c_s² (1 − τ_f), for the face
 * ghosts' correction (LNAME(strain_correction); 0: none).
 *
 * The tensor product of the quadratic weights is applied one axis at a time: the parent at
 * the ghosts' time on the cube its stencils reach (LNAME(parent_cube)), then for each plane
 * of the finer level along x that cube contracted along x, each row of ghosts the plane
 * holds contracted along y, and each ghost along z. Each node is computed by one thread in
 * a fixed order, so the results do not depend on the thread count. */
int LNAME(samara_level_ghosts)(int nb, int nc, const float *a32, const PTYPE *a16,
                               const float *b32, const PTYPE *b16, float theta, float theta_p,
                               int nf, int lo, float *f32, PTYPE *f16, float ratio,
                               const float *shift, float p_scale, float strain, int every,
                               int threads) {
    const size_t tf = (size_t)nb * nf * nf * nf;
    const float p_inv = 1.0f / p_scale, wa = 1.0f - theta, wb = theta;
    const float pa = 1.0f - theta_p, pb = theta_p;
    const int e = nf / 2 + 3, inner = nf - 2, planes = nb * nf;
    const size_t ee = (size_t)e * e, ce = (size_t)nb * e * ee;
    const int correct = strain != 0.0f && !every;
    float *cube = malloc(10 * ce * sizeof(float));
    float *near = correct ? malloc((size_t)nb * 6 * inner * inner * 4 * sizeof(float)) : NULL;
    int failed = cube == NULL || (correct && near == NULL);
    if (!failed) {
        LNAME(parent_cube)(nb, nc, a32, a16, b32, b16, lo, e, wa, wb, pa, pb, p_inv, cube,
                           threads);
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
        {
            float *t = malloc(10 * ee * sizeof(float)); /* a plane: the cube along x */
            float r[10 * e];                            /* a row: the plane along y */
            if (t == NULL) {
#pragma omp atomic write
                failed = 1;
            }
#pragma omp for schedule(static)
            for (int plane = 0; plane < planes; plane++) {
                if (t == NULL) continue;
                const int b = plane / nf, jx = plane % nf;
                float wx[3], wy[3], wz[3], m[10];
                const int px = parent_of(jx, lo, wx) - (lo - 2);
                for (int q = 0; q < 10; q++) {
                    const float *s = cube + q * ce + ((size_t)b * e + px - 1) * ee;
                    float *d = t + q * ee;
                    for (size_t yz = 0; yz < ee; yz++)
                        d[yz] = wx[0] * s[yz] + wx[1] * s[ee + yz] + wx[2] * s[2 * ee + yz];
                }
                /* a plane on the shell's faces is all ghosts; inside, the rows on its edges
                 * and the two ends of every other row */
                const int whole = every || jx == 0 || jx == nf - 1;
                const int near_x = correct && (jx == 1 || jx == nf - 2);
                for (int jy = 0; jy < nf; jy++) {
                    const int py = parent_of(jy, lo, wy) - (lo - 2);
                    const size_t row_f = (((size_t)b * nf + jx) * nf + jy) * nf;
                    if (whole || jy == 0 || jy == nf - 1) {
                        LNAME(contract)(t, ee, e, py, wy, 10, r);
                        for (int jz = 0; jz < nf; jz++) {
                            LNAME(point)(r, e, parent_of(jz, lo, wz) - (lo - 2), wz, 10, m);
                            LNAME(put)(f32, f16, tf, row_f + jz, m, shift + 3 * b, ratio, p_scale);
                        }
                        continue;
                    }
                    const int near_y = correct && (jy == 1 || jy == nf - 2);
                    LNAME(contract)(t, ee, e, py, wy, near_x || near_y ? 10 : 0, r);
                    for (int jz = 0; jz < nf; jz += nf - 1) {
                        const int pz = parent_of(jz, lo, wz) - (lo - 2);
                        LNAME(plane_point)(t, ee, e, near_x || near_y ? r : NULL, py, wy, pz, wz,
                                           10, m);
                        LNAME(put)(f32, f16, tf, row_f + jz, m, shift + 3 * b, ratio, p_scale);
                    }
                    if (!correct) continue;
                    /* the interpolant at the inner neighbours of face ghosts, for the strain
                     * correction: of the x faces' (this plane next to them), the y faces'
                     * (this row next to them) and the z faces' (this row's next-to-ends) */
                    for (int jz = 1; jz <= inner; jz++) {
                        const int z_near = jz == 1 || jz == nf - 2;
                        if (!near_x && !near_y && !z_near) continue;
                        const int pz = parent_of(jz, lo, wz) - (lo - 2);
                        LNAME(plane_point)(t, ee, e, near_x || near_y ? r : NULL, py, wy, pz, wz,
                                           4, m);
                        float *out[3] = {NULL, NULL, NULL};
                        if (near_x) out[0] = LNAME(near_at)(near, b, nf, jx == 1 ? 0 : 1, jy, jz);
                        if (near_y) out[1] = LNAME(near_at)(near, b, nf, jy == 1 ? 2 : 3, jz, jx);
                        if (z_near) out[2] = LNAME(near_at)(near, b, nf, jz == 1 ? 4 : 5, jx, jy);
                        for (int a = 0; a < 3; a++)
                            if (out[a] != NULL)
                                for (int q = 0; q < 4; q++) out[a][q] = m[q];
                    }
                }
            }
            free(t);
        }
        if (!failed && correct)
            LNAME(strain_correction)(nb, near, nf, f32, f16, shift, p_scale, strain, threads);
    }
    free(cube);
    free(near);
    return failed;
}

/* The K³ covered nodes of a parent (edge nc, block from node lo) from the finer level (edge
 * nf = 2K + 2) at the same time, its ghosts included; shift (B, 3) added to v*. stress 0:
 * ρ and ρv* only, each node keeps the P of the parent's own collision (its stream ran over
 * the covered nodes too), which agrees with the strain of the parent's field as the
 * parent's links see it; stress 1: P from the finer level as well, ratio the parent's P
 * over the finer level's, mixed with p_mix of the finer level's earlier state (g32, g16).
 * order 4: the tensor product of the cubic midpoint weights (−1, 9, 9, −1)/16
 * over the four finer nodes about the parent node on each axis, a filter that removes the
 * finer level's shortest wave (±1 from node to node) and keeps smooth fields to fourth
 * order; order 2: the mean of the 2³ children, which removes it too but damps a smooth
 * field by (kh)²/8 an axis, h the finer spacing (docs/studies/refinement.md). The product
 * is applied one axis at a time: for each plane of covered parent nodes along x, the finer
 * level's planes about it contracted along x, then along y, then each node along z. */
int LNAME(samara_level_restrict)(int nb, int nc, float *c32, PTYPE *c16, int nf, int lo,
                                 const float *f32, const PTYPE *f16, const float *g32,
                                 const PTYPE *g16, float p_mix, float ratio,
                                 const float *shift, float p_scale, int order, int stress,
                                 int threads) {
    static const float W4[4] = {-0.0625f, 0.5625f, 0.5625f, -0.0625f};
    static const float W2[4] = {0.0f, 0.5f, 0.5f, 0.0f};
    const float *W = order == 2 ? W2 : W4;
    const int first = order == 2 ? 1 : 0, last = order == 2 ? 3 : 4;
    const size_t tc = (size_t)nb * nc * nc * nc, tf = (size_t)nb * nf * nf * nf;
    const size_t nn = (size_t)nf * nf;
    const int k_cells = (nf - 2) / 2, rows = nb * k_cells;
    const float p_inv = 1.0f / p_scale;
    const int nq = stress ? 10 : 4; /* the moments restricted: ρ, ρv* and P, or ρ, ρv* */
    (void)g32;
    int failed = 0;
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
    {
        float *t = malloc((10 * nn + 10 * (size_t)k_cells * (nf + 1) + 2 * nn) * sizeof(float));
        if (t == NULL) {
#pragma omp atomic write
            failed = 1;
        }
        /* t: the planes along x; t2: and along y; mz: and along z, a row of parent nodes;
         * p, pg: a plane of one stress component of the finer level's two states */
        float *t2 = t + 10 * nn, *mz = t2 + 10 * (size_t)k_cells * nf;
        float *p = mz + 10 * (size_t)k_cells, *pg = p + nn;
#pragma omp for schedule(static)
        for (int row = 0; row < rows; row++) {
            if (t == NULL) continue;
            const int b = row / k_cells, ix = row % k_cells;
            /* along x: the finer planes 2 ix + {0, 1, 2, 3} (its children's two and one
             * beyond each) */
            for (size_t i = 0; i < 10 * nn; i++) t[i] = 0.0f;
            for (int i = first; i < last; i++) {
                const float w = W[i], wp = w * (1.0f - p_mix), wg = w * p_mix;
                const size_t plane = ((size_t)b * nf + 2 * ix + i) * nn;
                const float *r = f32 + plane;
                for (size_t yz = 0; yz < nn; yz++) {
                    const float wr = w * r[yz];
                    t[yz] += wr;
                    for (int k = 1; k < 4; k++) t[k * nn + yz] += wr * r[k * tf + yz];
                }
                for (int k = 0; k < nq - 4; k++) {
                    float *d = t + (4 + k) * nn;
                    LNAME(widen)(f16 + k * tf + plane, p, (int)nn, p_inv);
                    if (p_mix != 0.0f) {
                        LNAME(widen)(g16 + k * tf + plane, pg, (int)nn, p_inv);
                        for (size_t yz = 0; yz < nn; yz++) d[yz] += wp * p[yz] + wg * pg[yz];
                    } else {
                        for (size_t yz = 0; yz < nn; yz++) d[yz] += wp * p[yz];
                    }
                }
            }
            /* along y */
            for (int q = 0; q < nq; q++)
                for (int iy = 0; iy < k_cells; iy++) {
                    float *d = t2 + ((size_t)q * k_cells + iy) * nf;
                    const float *s = t + q * nn + (size_t)2 * iy * nf;
                    for (int z = 0; z < nf; z++) d[z] = 0.0f;
                    for (int k = first; k < last; k++)
                        for (int z = 0; z < nf; z++) d[z] += W[k] * s[(size_t)k * nf + z];
                }
            /* along z, a row of parent nodes at a time, and each node to the parent */
            for (int iy = 0; iy < k_cells; iy++) {
                for (int q = 0; q < nq; q++) {
                    const float *s = t2 + ((size_t)q * k_cells + iy) * nf;
                    float *d = mz + (size_t)q * k_cells;
                    for (int iz = 0; iz < k_cells; iz++) d[iz] = 0.0f;
                    for (int l = first; l < last; l++)
                        for (int iz = 0; iz < k_cells; iz++) d[iz] += W[l] * s[2 * iz + l];
                }
                for (int iz = 0; iz < k_cells; iz++) {
                    float m[10] = {0.0f};
                    for (int q = 0; q < nq; q++) m[q] = mz[(size_t)q * k_cells + iz];
                    const size_t c = (((size_t)b * nc + lo + ix) * nc + lo + iy) * nc + lo + iz;
                    if (stress) {
                        LNAME(put)(c32, c16, tc, c, m, shift + 3 * b, ratio, p_scale);
                    } else { /* the covered node keeps the P of the parent's own collision */
                        const float inv = 1.0f / m[0];
                        c32[c] = m[0];
                        for (int q = 1; q < 4; q++)
                            c32[q * tc + c] = m[q] * inv + shift[3 * b + q - 1];
                    }
                }
            }
        }
        free(t);
    }
    return failed;
}

/* Cells [z0, z1) of a row of a level (edge n) as rebuild_q takes them, component k of cell
 * z at dst[k · n + z]: ρ − 1, v*, |v*|², P, P v*, tr P (as the streaming buffers a row). The
 * row starts at cell base and steps by stride: 1 along z, n along y (gathered into tmp, n
 * values, first). */

static void LNAME(load_cells)(float *restrict dst, const float *s32, const PTYPE *s16,
                              size_t total, size_t base, size_t stride, int z0, int z1, int n,
                              float p_inv, PTYPE *restrict tmp) {
    const int len = z1 - z0;
    for (int k = 0; k < 4; k++) {
        const float *restrict r = s32 + k * total + base;
        float *restrict d = dst + k * n;
        const float off = k == 0 ? 1.0f : 0.0f;
        if (stride == 1)
            for (int z = z0; z < z1; z++) d[z] = r[z] - off;
        else
            for (int z = z0; z < z1; z++) d[z] = r[z * stride] - off;
    }
    for (int k = 0; k < 6; k++) {
        const PTYPE *p = s16 + k * total + base + z0 * stride;
        if (stride != 1) {
            for (int z = 0; z < len; z++) tmp[z] = p[z * stride];
            p = tmp;
        }
        LNAME(widen)(p, dst + (5 + k) * n + z0, len, p_inv);
    }
    row_products(dst + n, dst + 2 * n, dst + 3 * n, dst + 5 * n, n, z0, z1, dst + 4 * n,
                 dst + 11 * n);
}

/* f_i − w_i of velocity c rebuilt from cell z of a row loaded by LNAME(load_cells). */
static inline __attribute__((always_inline)) float LNAME(rebuilt_at)(const float *m, int n,
                                                                    int z, int cx, int cy,
                                                                    int cz) {
    return rebuild_q(cx, cy, cz, m[z], m[n + z], m[2 * n + z], m[3 * n + z], m[4 * n + z],
                     m[5 * n + z], m[6 * n + z], m[7 * n + z], m[8 * n + z], m[9 * n + z],
                     m[10 * n + z], m[11 * n + z], m[12 * n + z], m[13 * n + z],
                     m[14 * n + z]);
}

/* acc (4 · n: mass, then momentum, per ghost along the row) += weight · what the finer
 * level's stream moves along c from ghosts [z0, z1) of the ghost row g into the nodes of
 * row t it reaches (c's step across the rows), net: node z + along pulls f_c of ghost z
 * (along: c's step along the rows), which would pull f_−c of that node. Inlined with
 * constant c, so that the loop along the row is vectorised. */
static inline __attribute__((always_inline)) void LNAME(link_row)(
    int cx, int cy, int cz, int along, const float *restrict g, const float *restrict t,
    int z0, int z1, int n, float weight, double *restrict acc) {
    const int lo_z = z0 > 1 - along ? z0 : 1 - along;
    const int hi_z = z1 < n - 1 - along ? z1 : n - 1 - along;
    const float wc = weight_of(cx, cy, cz);
    for (int z = lo_z; z < hi_z; z++) {
        const float din = LNAME(rebuilt_at)(g, n, z, cx, cy, cz);
        const float dout = LNAME(rebuilt_at)(t, n, z + along, -cx, -cy, -cz);
        const float fin = din + wc, fout = dout + wc;
        acc[z] += weight * (din - dout);
        if (cx) acc[n + z] += weight * cx * (fin + fout);
        if (cy) acc[2 * n + z] += weight * cy * (fin + fout);
        if (cz) acc[3 * n + z] += weight * cz * (fin + fout);
    }
}

/* LNAME(link_row) for each of the 26 velocities, in the order of VEL, that reach a node of
 * the finer level (not a ghost) from ghost row (x, y, ·) along z (axis 2) or (x, ·, z)
 * along y (axis 1; y stands for z): rows, the 3 × 3 rows about the ghost row, index
 * (cx + 1) · 3 + (cy or cz) + 1, loaded over the cells the links reach. */
static inline __attribute__((always_inline)) void LNAME(ghost_row_links)(
    int axis, float *const *rows, int x, int y, int z0, int z1, int n, float weight,
    double *acc) {
    const float *g = rows[4];
#define LV_LINK(cx, cy, cz)                                                                    \
    {                                                                                          \
        const int across = axis == 2 ? (cy) : (cz), along = axis == 2 ? (cz) : (cy);           \
        if (x + (cx) >= 1 && x + (cx) <= n - 2 && y + across >= 1 && y + across <= n - 2)     \
            LNAME(link_row)(cx, cy, cz, along, g, rows[((cx) + 1) * 3 + across + 1], z0, z1,  \
                            n, weight, acc);                                                   \
    }
    MOVING_VELOCITIES(LV_LINK)
#undef LV_LINK
}

/* sum (S × S × 4, S = K + 2: mass, momentum per parent node (iy, iz) of plane ix of the
 * shell) += weight · what the finer level's stream (state s, edge n) moved from its ghosts
 * within those nodes' cells into its own nodes, net: the finer side of samara_level_flux.
 * The ghosts of a parent node X are its children that exist, node 2(X − lo) + 1 + {0, 1}
 * on each axis. A plane of them on the shell's faces is all ghosts, taken as rows along z;
 * inside, the rows along z on its edges, and the z faces' ghosts as rows along y. work: 9
 * rows of 15 n floats, 4 n doubles, n PTYPE. */
static void LNAME(finer_exchange)(int b, int n, const float *s32, const PTYPE *s16,
                                  size_t total, int ix, float weight, float p_inv,
                                  float *work, double *sum) {
    const int sn = (n - 2) / 2 + 2;
    const size_t nn = (size_t)n * n;
    float *rows[9];
    for (int r = 0; r < 9; r++) rows[r] = work + (size_t)r * 15 * n;
    double *acc = (double *)(work + (size_t)9 * 15 * n);
    PTYPE *tmp = (PTYPE *)(acc + 4 * (size_t)n);
    for (int a = 0; a < 2; a++) {
        const int gx = 2 * (ix - 1) + 1 + a;
        if (gx < 0 || gx >= n) continue;
        const int face = gx == 0 || gx == n - 1;
        /* rows along z: every row of a ghost plane, the rows y = 0 and n − 1 of the others */
        for (int gy = 0; gy < n; gy += face ? 1 : n - 1) {
            for (int r = 0; r < 9; r++) {
                const int x = gx + r / 3 - 1, y = gy + r % 3 - 1;
                if (r == 4 || (x >= 1 && x <= n - 2 && y >= 1 && y <= n - 2))
                    LNAME(load_cells)(rows[r], s32, s16, total, (((size_t)b * n + x) * n + y) * n,
                                      1, 0, n, n, p_inv, tmp);
            }
            for (int q = 0; q < 4 * n; q++) acc[q] = 0.0;
            LNAME(ghost_row_links)(2, rows, gx, gy, 0, n, n, weight, acc);
            double *row = sum + (size_t)((gy + 1) / 2) * sn * 4;
            for (int z = 0; z < n; z++)
                for (int q = 0; q < 4; q++) row[4 * ((z + 1) / 2) + q] += acc[q * n + z];
        }
        if (face) continue;
        /* the z faces' ghosts (x, y, 0) and (x, y, n − 1), y in [1, n − 2], as rows along y */
        for (int gz = 0; gz < n; gz += n - 1) {
            for (int r = 0; r < 9; r++) {
                const int x = gx + r / 3 - 1, z = gz + r % 3 - 1;
                if (r == 4 || (x >= 1 && x <= n - 2 && z >= 1 && z <= n - 2))
                    LNAME(load_cells)(rows[r], s32, s16, total, ((size_t)b * n + x) * nn + z, n,
                                      0, n, n, p_inv, tmp);
            }
            for (int q = 0; q < 4 * n; q++) acc[q] = 0.0;
            LNAME(ghost_row_links)(1, rows, gx, gz, 1, n - 1, n, weight, acc);
            const int iz = (gz + 1) / 2;
            for (int y = 1; y < n - 1; y++)
                for (int q = 0; q < 4; q++)
                    sum[((size_t)((y + 1) / 2) * sn + iz) * 4 + q] += acc[q * n + y];
        }
    }
}

/* acc (4 · n: mass, then momentum, per shell node along the row) += what the block of
 * parent nodes [blo, bhi) an axis gained along c from the shell nodes [z0, z1) of row x in
 * the parent's stream, net: the block's node z + along pulls f_c of node z where it is in
 * the block (into: row x + c is), and node z pulls f_c of the block's node z − along (from:
 * row s = x − c is). Inlined with constant c, so that the loop along the row is vectorised. */
static inline __attribute__((always_inline)) void LNAME(parent_link_row)(
    int cx, int cy, int cz, int along, int into, int from, const float *restrict x,
    const float *restrict s, int z0, int z1, int blo, int bhi, int n, double *restrict acc) {
    const float wc = weight_of(cx, cy, cz);
    if (into) {
        const int lo_z = z0 > blo - along ? z0 : blo - along;
        const int hi_z = z1 < bhi - along ? z1 : bhi - along;
        for (int z = lo_z; z < hi_z; z++) {
            const float dev = LNAME(rebuilt_at)(x, n, z, cx, cy, cz), full = dev + wc;
            acc[z] += dev;
            if (cx) acc[n + z] += cx * full;
            if (cy) acc[2 * n + z] += cy * full;
            if (cz) acc[3 * n + z] += cz * full;
        }
    }
    if (from) {
        const int lo_z = z0 > blo + along ? z0 : blo + along;
        const int hi_z = z1 < bhi + along ? z1 : bhi + along;
        for (int z = lo_z; z < hi_z; z++) {
            const float dev = LNAME(rebuilt_at)(s, n, z - along, cx, cy, cz), full = dev + wc;
            acc[z] -= dev;
            if (cx) acc[n + z] -= cx * full;
            if (cy) acc[2 * n + z] -= cy * full;
            if (cz) acc[3 * n + z] -= cz * full;
        }
    }
}

/* LNAME(parent_link_row) for each of the 26 velocities in the order of VEL, for shell row
 * (x, y, ·) along z (axis 2) or (x, ·, z) along y (axis 1; y stands for z); rows: the 3 × 3
 * rows about it, index (dx + 1) · 3 + dy + 1, loaded where they cross the block. */
static inline __attribute__((always_inline)) void LNAME(parent_row_links)(
    int axis, float *const *rows, int x, int y, int z0, int z1, int blo, int bhi, int n,
    double *acc) {
#define LV_IN(a) ((a) >= blo && (a) < bhi)
#define LV_LINK(cx, cy, cz)                                                                    \
    {                                                                                          \
        const int across = axis == 2 ? (cy) : (cz), along = axis == 2 ? (cz) : (cy);           \
        const int into = LV_IN(x + (cx)) && LV_IN(y + across);                                 \
        const int from = LV_IN(x - (cx)) && LV_IN(y - across);                                 \
        if (into || from)                                                                      \
            LNAME(parent_link_row)(cx, cy, cz, along, into, from, rows[4],                     \
                                   rows[(1 - (cx)) * 3 + 1 - across], z0, z1, blo, bhi, n,     \
                                   acc);                                                       \
    }
    MOVING_VELOCITIES(LV_LINK)
#undef LV_LINK
#undef LV_IN
}

/* sum (S × S × 4, S = K + 2: mass, momentum per shell node (iy, iz) of plane ix) += what
 * the covered block [lo, lo + K) gained from those nodes in the parent's stream from state
 * s (edge n), net: the parent side of samara_level_flux, a plane of the shell at a time.
 * Its face planes are all shell, taken as rows along z; the others hold the rows along z
 * on their edges and the z faces' nodes, taken as rows along y. work as LNAME(finer_exchange)'s. */
static void LNAME(parent_exchange)(int b, int n, const float *s32, const PTYPE *s16,
                                   size_t total, int lo, int k, int ix, float p_inv,
                                   float *work, double *sum) {
    const int sn = k + 2, x = lo - 1 + ix, face = ix == 0 || ix == sn - 1;
    const size_t nn = (size_t)n * n;
    float *rows[9];
    for (int r = 0; r < 9; r++) rows[r] = work + (size_t)r * 15 * n;
    double *acc = (double *)(work + (size_t)9 * 15 * n);
    PTYPE *tmp = (PTYPE *)(acc + 4 * (size_t)n);
#define LV_IN(a) ((a) >= lo && (a) < lo + k)
    for (int iy = 0; iy < sn; iy += face ? 1 : sn - 1) {
        const int y = lo - 1 + iy;
        for (int r = 0; r < 9; r++)
            if (r == 4 || (LV_IN(x + r / 3 - 1) && LV_IN(y + r % 3 - 1)))
                LNAME(load_cells)(rows[r], s32, s16, total,
                                  (((size_t)b * n + x + r / 3 - 1) * n + y + r % 3 - 1) * n, 1,
                                  lo - 2, lo + k + 2, n, p_inv, tmp);
        for (int q = 0; q < 4 * n; q++) acc[q] = 0.0;
        LNAME(parent_row_links)(2, rows, x, y, lo - 1, lo + k + 1, lo, lo + k, n, acc);
        for (int iz = 0; iz < sn; iz++)
            for (int q = 0; q < 4; q++)
                sum[((size_t)iy * sn + iz) * 4 + q] += acc[q * n + lo - 1 + iz];
    }
    if (!face)
        for (int iz = 0; iz < sn; iz += sn - 1) {
            const int z = lo - 1 + iz;
            for (int r = 0; r < 9; r++)
                if (r == 4 || (LV_IN(x + r / 3 - 1) && LV_IN(z + r % 3 - 1)))
                    LNAME(load_cells)(rows[r], s32, s16, total,
                                      ((size_t)b * n + x + r / 3 - 1) * nn + z + r % 3 - 1, n,
                                      lo - 1, lo + k + 1, n, p_inv, tmp);
            for (int q = 0; q < 4 * n; q++) acc[q] = 0.0;
            LNAME(parent_row_links)(1, rows, x, z, lo, lo + k, lo, lo + k, n, acc);
            for (int iy = 1; iy < sn - 1; iy++)
                for (int q = 0; q < 4; q++)
                    sum[((size_t)iy * sn + iz) * 4 + q] += acc[q * n + lo - 1 + iy];
        }
#undef LV_IN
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
    const int sn = k + 2;
    const size_t plane = (size_t)sn * sn * 4;
    const float p_inv = 1.0f / p_scale;
    int failed = 0;
    /* a plane of parent nodes along x at a time (LNAME(parent_exchange), LNAME(finer_exchange)) */
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
    {
        const size_t floats = 9 * 15 * (size_t)n + 8 * (size_t)n + (size_t)n;
        float *work = malloc(floats * sizeof(float) + plane * sizeof(double));
        if (work == NULL) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(static)
        for (int unit = 0; unit < nb * sn; unit++) {
            if (work == NULL) continue;
            const int b = unit / sn, ix = unit % sn;
            double *sum = (double *)(work + floats);
            for (size_t q = 0; q < plane; q++) sum[q] = 0.0;
            double *out = flux + ((size_t)b * sn + ix) * plane;
            if (side == 0) {
                LNAME(parent_exchange)(b, n, s32, s16, total, lo, k, ix, p_inv, work, sum);
                for (size_t q = 0; q < plane; q++) out[q] -= sum[q];
            } else {
                LNAME(finer_exchange)(b, n, s32, s16, total, ix, weight, p_inv, work, sum);
                for (size_t q = 0; q < plane; q++) out[q] += sum[q];
            }
        }
        free(work);
    }
    return failed;
}

#undef LNAME
#undef LV_CAT
#undef LV_CAT2
