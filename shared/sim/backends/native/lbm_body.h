/* The kernels of lbm.c for one element type PTYPE of the second-order moments; included
 * twice (suffix SFX = f16 or f32). See lbm.c for the storage layout. */

#define LBM_CAT2(a, b) a##_##b
#define LBM_CAT(a, b) LBM_CAT2(a, b)
#define NAME(a) LBM_CAT(a, SFX)

/* One padded row (NC components × w cells: ghost cells at 0 and n + 1, far field after
 * them up to w) of cell row (b, x, y, ·): from storage, wrapped when periodic, or far field
 * outside the domain. Component 0 is ρ − 1 (what rebuild_q takes). */
static void NAME(load_row)(float *dst, const float *s32, const PTYPE *s16, size_t total, int b,
                           int x, int y, int n, int w, int periodic, const float *far,
                           float p_inv) {
    if (periodic) {
        x = (x + n) % n;
        y = (y + n) % n;
    } else if (x < 0 || x >= n || y < 0 || y >= n) {
        for (int k = 0; k < NC; k++)
            for (int z = 0; z < w; z++) dst[k * w + z] = far[k];
        return;
    }
    const size_t base = (((size_t)b * n + x) * n + y) * n;
    for (int k = 0; k < 4; k++) {
        const float *src = s32 + k * total + base;
        float *out = dst + k * w + 1;
        const float off = k == 0 ? 1.0f : 0.0f;
        for (int z = 0; z < n; z++) out[z] = src[z] - off;
    }
    for (int k = 0; k < 6; k++)
        NAME(widen)(s16 + k * total + base, dst + (5 + k) * w + 1, n, p_inv);
    row_products(dst + w, dst + 2 * w, dst + 3 * w, dst + 5 * w, w, 1, n + 1, dst + 4 * w,
                 dst + 11 * w);
    for (int k = 0; k < NC; k++) {
        dst[k * w] = periodic ? dst[k * w + n] : far[k];
        dst[k * w + n + 1] = periodic ? dst[k * w + 1] : far[k];
        for (int z = n + 2; z < w; z++) dst[k * w + z] = far[k];
    }
}

static inline void NAME(store)(float *d32, PTYPE *d16, size_t total, size_t c, const float *o,
                               float p_scale) {
    for (int k = 0; k < 4; k++) d32[k * total + c] = o[k];
    for (int k = 0; k < 6; k++) d16[k * total + c] = (PTYPE)(o[4 + k] * p_scale);
}

/* A row of second-order moments to storage: the conversion is kept out of the big
 * stream–collide loop, which gcc would not vectorise with it inside. */
static inline void NAME(store_row)(PTYPE *d16, size_t total, size_t base, const float *p, int n,
                                   int stride, float p_scale) {
    for (int k = 0; k < 6; k++) NAME(narrow)(p + k * stride, d16 + k * total + base, n, p_scale);
}

/* Every cell of every simulation as if no wall were anywhere (walls: samara_lbm_walls).
 * border > 0 (a finer level of nested lattices, shared/nesting.py): the cells within border
 * of any face are left as they are in dst, for the coupling fills them. */
int NAME(samara_lbm_stream)(int nb, int n, const float *src32, const PTYPE *src16, float *dst32,
                            PTYPE *dst16, const float *params, float tau, float smag,
                            int positivity, float p_scale, int periodic, int border,
                            int threads) {
    const size_t total = (size_t)nb * n * n * n;
    /* The z loop runs over whole vectors, zlen lanes from z = zlo, the ones outside the
     * stored cells computed on far-field padding and dropped; a scalar remainder loop would
     * cost as much as a vector pass. It starts at the first stored cell, border, where that
     * saves a pass (a finer level of 2K + 2 cells, K a multiple of 8 on 16 lanes: a quarter
     * of the passes at K = 24), else at 0, where the vectors are aligned. The row buffers
     * hold padded cells 0 … npad + 1. */
    const int inner = n - 2 * border, passes = (inner + LANES - 1) / LANES;
    const int zlo = passes < (n + LANES - 1) / LANES ? border : 0, zlen = passes * LANES;
    const int npad = (zlo + zlen + LANES - 1) / LANES * LANES, w = npad + 2;
    const int units = nb * inner;
    const size_t row_floats = (size_t)NC * w;
    const float p_inv = 1.0f / p_scale;
    int status = 0;
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
    {
        float *buf = malloc((9 * row_floats + 10 * (size_t)npad) * sizeof(float));
        if (buf == NULL) {
#pragma omp atomic write
            status = 1;
        }
#pragma omp for schedule(static)
        for (int u = 0; u < units; u++) {
            if (buf == NULL) continue;
            const int b = u / inner, x = border + u % inner;
            const float *pb = params + 12 * b;
            const float gx = -pb[0], gy = -pb[1], gz = -pb[2];
            const float far[NC] = {0.0f, pb[3], pb[4], pb[5], /* ρ − 1 first */
                                   pb[3] * pb[3] + pb[4] * pb[4] + pb[5] * pb[5],
                                   0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                   0.0f, 0.0f, 0.0f, 0.0f};
            /* ring of rows: slot (a, y' mod 3) holds row (x − 1 + a, y') */
            for (int y = border; y < n - border; y++) {
                for (int yy = (y == border ? y - 1 : y + 1); yy <= y + 1; yy++)
                    for (int a = 0; a < 3; a++)
                        NAME(load_row)(buf + (a * 3 + (yy + 3) % 3) * row_floats, src32, src16,
                                       total, b, x - 1 + a, yy, n, w, periodic, far,
                                       p_inv);
                const float *rows[3][3];
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++)
                        rows[a][c] = buf + (a * 3 + (y - 1 + c + 3) % 3) * row_floats;
                const size_t base = (((size_t)b * n + x) * n + y) * n;
                float *orow = buf + 9 * row_floats; /* this row's results: 10 × npad */
                for (int z0 = zlo; z0 < zlo + zlen; z0 += LANES) {
                    /* a fixed trip count of one vector: one copy of the body, no epilogue
                     * (the body is thousands of instructions; copies of it would not fit
                     * the instruction cache) */
#pragma GCC ivdep
                    for (int z = z0; z < z0 + LANES; z++) {
                        float m[10] = {0.0f};
                        /* f_i(x) is pulled from x − c_i: row (x − cx, y − cy), padded index
                         * z + 1 − cz. Opposite velocities go in pairs: their moment shares
                         * are the sum and the difference of the two f, a third fewer adds. */
#define PULL(cx, cy, cz)                                                                    \
    rebuild_q(cx, cy, cz, rows[1 - (cx)][1 - (cy)][z + 1 - (cz)],                           \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + w],                                     \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 2 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 3 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 4 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 5 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 6 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 7 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 8 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 9 * w],                                 \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 10 * w],                                \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 11 * w],                                \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 12 * w],                                \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 13 * w],                                \
            rows[1 - (cx)][1 - (cy)][z + 1 - (cz) + 14 * w])
#define PAIR(cx, cy, cz)                                                                    \
    {                                                                                       \
        const float fp = PULL(cx, cy, cz), fm = PULL(-(cx), -(cy), -(cz));                  \
        accumulate_pair(cx, cy, cz, fp + fm, fp - fm, m);                                   \
    }
                        m[0] = PULL(0, 0, 0);
                        PAIR(1, 0, 0) PAIR(0, 1, 0) PAIR(0, 0, 1)
                        PAIR(1, 1, 0) PAIR(1, -1, 0) PAIR(1, 0, 1) PAIR(1, 0, -1)
                        PAIR(0, 1, 1) PAIR(0, 1, -1)
                        PAIR(1, 1, 1) PAIR(1, 1, -1) PAIR(1, -1, 1) PAIR(1, -1, -1)
#undef PAIR
#undef PULL
                        float o[10];
                        collide(m, gx, gy, gz, tau, smag, o);
                        for (int k = 0; k < 10; k++) orow[k * npad + z] = o[k];
                    }
                }
                if (positivity) limit_positive_row(orow + zlo, npad, zlen);
                for (int k = 0; k < 4; k++)
                    memcpy(dst32 + k * total + base + border, orow + k * npad + border,
                           inner * sizeof(float));
                NAME(store_row)(dst16, total, base + border, orow + 4 * npad + border, inner,
                                npad, p_scale);
            }
        }
        free(buf);
    }
    return status;
}

/* The ten moments of cell (b, x, y, z), or the far field outside a non-periodic domain. */
static inline void NAME(moments_at)(const float *s32, const PTYPE *s16, size_t total, int b,
                                    int x, int y, int z, int n, int periodic, const float *far,
                                    float p_inv, float *o) {
    if (periodic) {
        x = (x + n) % n;
        y = (y + n) % n;
        z = (z + n) % n;
    } else if (x < 0 || x >= n || y < 0 || y >= n || z < 0 || z >= n) {
        for (int k = 0; k < 10; k++) o[k] = far[k];
        return;
    }
    const size_t c = (((size_t)b * n + x) * n + y) * n + z;
    for (int k = 0; k < 4; k++) o[k] = s32[k * total + c];
    for (int k = 0; k < 6; k++) o[4 + k] = (float)s16[k * total + c] * p_inv;
}

/* The cut cells again, after samara_lbm_stream and from the same src: a pull along a cut
 * link takes the wall's value by wall_rule (0: the cell's own outgoing f bounced back off
 * the moving wall; 1: f rebuilt from the cell's own ρ and P at the wall's velocity); the
 * momentum given to the wall (Galilean-invariant exchange, Wen et al. 2014) is added to
 * wall_load (B, 6): force and torque about the centre of mass, summed in slot order. */
int NAME(samara_lbm_walls)(int nb, int n, const float *src32, const PTYPE *src16, float *dst32,
                           PTYPE *dst16, const float *params, int n_slots, const int *slot_cell,
                           const int *slot_mask, const float *slot_q, int wall_rule,
                           float tau, float smag, int positivity, float p_scale, int periodic,
                           int threads, double *wall_load) {
    const size_t total = (size_t)nb * n * n * n;
    const float p_inv = 1.0f / p_scale;
    float *loads = malloc((size_t)(n_slots > 0 ? n_slots : 1) * 6 * sizeof(float));
    if (loads == NULL) return 1;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int s = 0; s < n_slots; s++) {
        const int b = slot_cell[4 * s], x = slot_cell[4 * s + 1], y = slot_cell[4 * s + 2];
        const int z = slot_cell[4 * s + 3];
        const float *pb = params + 12 * b;
        const float gx = -pb[0], gy = -pb[1], gz = -pb[2];
        const float far[10] = {1.0f, pb[3], pb[4], pb[5], 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
        const float wx = pb[6], wy = pb[7], wz = pb[8], ox = pb[9], oy = pb[10], oz = pb[11];
        const int mask = slot_mask[s];
        float own[10], nb_m[10], m[10] = {0.0f}, load[6] = {0.0f};
        NAME(moments_at)(src32, src16, total, b, x, y, z, n, periodic, far, p_inv, own);
        const float own_v2 = own[1] * own[1] + own[2] * own[2] + own[3] * own[3];
        for (int i = 0; i < 27; i++) {
            const int cx = VEL[i][0], cy = VEL[i][1], cz = VEL[i][2];
            float f;
            if (i != 0 && ((mask >> i) & 1)) {
                const float q = slot_q[27 * s + i];
                const float hx = x - q * cx - ox, hy = y - q * cy - oy, hz = z - q * cz - oz;
                const float uwx = wy * hz - wz * hy, uwy = wz * hx - wx * hz;
                const float uwz = wx * hy - wy * hx;
                const float f_out = rebuild(-cx, -cy, -cz, own[0], own[1], own[2], own[3],
                                            own_v2, own[4], own[5], own[6], own[7], own[8],
                                            own[9]);
                if (wall_rule == 1)
                    f = rebuild(cx, cy, cz, own[0], uwx, uwy, uwz,
                                uwx * uwx + uwy * uwy + uwz * uwz, own[4], own[5], own[6],
                                own[7], own[8], own[9]);
                else
                    f = f_out + 6.0f * weight_of(cx, cy, cz) * own[0] *
                                    dot_c(cx, cy, cz, uwx, uwy, uwz);
                const float dpx = -cx * (f_out + f) - uwx * (f_out - f);
                const float dpy = -cy * (f_out + f) - uwy * (f_out - f);
                const float dpz = -cz * (f_out + f) - uwz * (f_out - f);
                load[0] += dpx;
                load[1] += dpy;
                load[2] += dpz;
                load[3] += hy * dpz - hz * dpy;
                load[4] += hz * dpx - hx * dpz;
                load[5] += hx * dpy - hy * dpx;
            } else {
                NAME(moments_at)(src32, src16, total, b, x - cx, y - cy, z - cz, n, periodic,
                                 far, p_inv, nb_m);
                f = rebuild(cx, cy, cz, nb_m[0], nb_m[1], nb_m[2], nb_m[3],
                            nb_m[1] * nb_m[1] + nb_m[2] * nb_m[2] + nb_m[3] * nb_m[3], nb_m[4],
                            nb_m[5], nb_m[6], nb_m[7], nb_m[8], nb_m[9]);
            }
            const float g = f - weight_of(cx, cy, cz); /* collide() takes f_i − w_i */
            accumulate_pair(cx, cy, cz, g, g, m);
        }
        float o[10];
        collide(m, gx, gy, gz, tau, smag, o);
        if (positivity) limit_positive(o);
        NAME(store)(dst32, dst16, total, (((size_t)b * n + x) * n + y) * n + z, o, p_scale);
        for (int k = 0; k < 6; k++) loads[6 * s + k] = load[k];
    }
    for (int s = 0; s < n_slots; s++) {
        const int b = slot_cell[4 * s];
        for (int k = 0; k < 6; k++) wall_load[6 * b + k] += loads[6 * s + k];
    }
    free(loads);
    return 0;
}

#undef NAME
#undef LBM_CAT
#undef LBM_CAT2
