/* Moment-encoded D3Q27 stream–collide for CPUs: the same physics as the Taichi kernels
 * (shared/sim/backends/taichi/stream.py), written so that gcc vectorises it along z.
 *
 * Why C: Taichi's CPU backend runs one cell per lane-less loop iteration, so the hot loop
 * never uses the vector units; here the z loop runs a vector register of cells per
 * instruction (16 with AVX-512, 8 with AVX2).
 *
 * Storage (structure of arrays, N = B·n³ cells, flat cell c = ((b·n + x)·n + y)·n + z):
 *   m32[k·N + c], k = 0..3: ρ, v*x, v*y, v*z (float32)
 *   m16[k·N + c], k = 0..5: P_xx, P_yy, P_zz, P_xy, P_xz, P_yz times p_scale
 *                           (_Float16 for mixed16 storage, float for float32 storage)
 * params (B, 12) float: frame acceleration a (3), far-field velocity (3), ω (3), centre (3).
 *
 * Streaming pulls f_i(x) from x − c_i, rebuilt from that cell's moments; pulls from outside
 * the domain take the far-field equilibrium (or wrap, when periodic). Each thread keeps the
 * 3 × 3 neighbour rows of its current row in a small buffer, converted to float once and
 * padded with a ghost cell at each end, so the z loop has no branches.
 */
#include <math.h>
#include <immintrin.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "convert.h"
#include "kernels.h"
#include "rebuild.h"

/* Cells per vector pass of the z loop: one vector register of floats. Wider than the
 * register, gcc splits every value of the body across several, and with AVX2's 16
 * registers the accumulators spill. */
#if defined(__AVX512F__)
#define LANES 16
#else
#define LANES 8
#endif
#define NC 15 /* buffered per cell: ρ, vx, vy, vz, |v|², pxx, pyy, pzz, pxy, pxz, pyz, P v*, tr P */

int samara_lbm_velocity(int i, int *out) {
    if (i < 0 || i >= 27) return 1;
    for (int a = 0; a < 3; a++) out[a] = VEL[i][a];
    return 0;
}

/* m += the shares of f_c and f_−c in the ten raw moments (ρ, j, Π_xx, Π_yy, Π_zz, Π_xy,
 * Π_xz, Π_yz), given s = f_c + f_−c and d = f_c − f_−c; a single f_c is (s, d) = (f, f). */
static inline void accumulate_pair(int cx, int cy, int cz, float s, float d, float *m) {
    m[0] += s;
    if (cx) { m[1] += cx > 0 ? d : -d; m[4] += s; }
    if (cy) { m[2] += cy > 0 ? d : -d; m[5] += s; }
    if (cz) { m[3] += cz > 0 ? d : -d; m[6] += s; }
    if (cx && cy) m[7] += cx * cy > 0 ? s : -s;
    if (cx && cz) m[8] += cx * cz > 0 ? s : -s;
    if (cy && cz) m[9] += cy * cz > 0 ? s : -s;
}

/* The positivity limiter: the share of the post-collision stress P a cell keeps so that
 * every f_i rebuilt from (ρ, v*, P) stays non-negative (1 wherever that already holds, so
 * resolved flow is untouched to the bit). Conservative and cheap, two bounds instead of 27
 * rebuilds: the non-equilibrium part of rebuild(), 4.5 H2(c_i):P (1 + 3e) − 9 c_i·P·v*,
 * is at most (POS_H2 (1 + 3s) + POS_H3 s) |P| (the largest Frobenius norm of
 * H2 = c c − I/3 is √66/3, at the corners; |e| ≤ s); the third-order equilibrium polynomial of
 * e = c_i·v* grows with e below Mach 1, so it is least at e = −s, s = |v*|₁ (the
 * velocity against v* component by component). P is scaled down where the first bound
 * exceeds ρ times the second. Same formulas as _positive_share in Taichi. Kept out of
 * collide(): inside the stream loop its extra arithmetic made gcc give up vectorising. */
#define POS_H2 12.186058f /* 4.5 · √66 / 3 */
#define POS_H3 15.588457f /* 9 · √3: |9 c·P·v| ≤ 9 |c| |P| |v|, |v| ≤ s */
static inline float positive_share(
    float r, float vx, float vy, float vz, float pxx, float pyy, float pzz, float pxy, float pxz,
    float pyz) {
    const float v2 = vx * vx + vy * vy + vz * vz, s = fabsf(vx) + fabsf(vy) + fabsf(vz);
    const float poly = 1.0f - s * (3.0f - s * (4.5f - 4.5f * s)) - v2 * (1.5f - 4.5f * s);
    /* comparisons, not fmaxf/fminf: gcc vectorises these (the same results, NaN included) */
    const float room = r * (poly > 0.0f ? poly : 0.0f);
    float pn = (POS_H2 * (1.0f + 3.0f * s) + POS_H3 * s) *
               sqrtf(pxx * pxx + pyy * pyy + pzz * pzz +
                     2.0f * (pxy * pxy + pxz * pxz + pyz * pyz));
    pn = pn > 1e-30f ? pn : 1e-30f;
    const float keep = room / pn;
    return keep < 1.0f ? keep : 1.0f;
}

/* o (ρ, v*, P as collide() writes it) with P scaled by positive_share. */
static inline void limit_positive(float *o) {
    const float keep = positive_share(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8], o[9]);
    for (int k = 4; k < 10; k++) o[k] *= keep;
}

/* The same over len cells (whole vectors) of a row of results stored component-major with
 * stride npad (orow: its first cell), a vector pass at a time: the shares first, then the six
 * stress rows scaled by them, two loops gcc vectorises (one loop over z touching all ten rows
 * it does not). */
static inline void limit_positive_row(float *orow, int npad, int len) {
    for (int z0 = 0; z0 < len; z0 += LANES) {
        float keep[LANES];
        const float *o = orow + z0;
        for (int l = 0; l < LANES; l++)
            keep[l] = positive_share(o[l], o[npad + l], o[2 * npad + l], o[3 * npad + l],
                                     o[4 * npad + l], o[5 * npad + l], o[6 * npad + l],
                                     o[7 * npad + l], o[8 * npad + l], o[9 * npad + l]);
        for (int k = 4; k < 10; k++)
            for (int l = 0; l < LANES; l++) orow[k * npad + z0 + l] *= keep[l];
    }
}

/* Regularised collision with Guo forcing of body acceleration g and a Smagorinsky τ, from
 * the moments of f_i − w_i (ρ − 1, j, Π − I/3: rebuild_q);
 * out: ρ, v*x, v*y, v*z, then P (unscaled). Same formulas as _collide_store in Taichi. */
static inline void collide(const float *m, float gx, float gy, float gz, float tau, float smag,
                           float *out) {
    float r1 = m[0], r = 1.0f + r1, inv = 1.0f / r;
    float fx = r * gx, fy = r * gy, fz = r * gz;
    float ux = (m[1] + 0.5f * fx) * inv, uy = (m[2] + 0.5f * fy) * inv;
    float uz = (m[3] + 0.5f * fz) * inv;
    float third = r1 / 3.0f; /* Π_aa − ρ/3 = (Π_aa − 1/3) − (ρ − 1)/3 */
    float nxx = m[4] - third - r * ux * ux + ux * fx;
    float nyy = m[5] - third - r * uy * uy + uy * fy;
    float nzz = m[6] - third - r * uz * uz + uz * fz;
    float nxy = m[7] - r * ux * uy + 0.5f * (ux * fy + uy * fx);
    float nxz = m[8] - r * ux * uz + 0.5f * (ux * fz + uz * fx);
    float nyz = m[9] - r * uy * uz + 0.5f * (uy * fz + uz * fy);
    float norm = sqrtf(nxx * nxx + nyy * nyy + nzz * nzz +
                       2.0f * (nxy * nxy + nxz * nxz + nyz * nyz));
    float tau_eff = 0.5f * (tau + sqrtf(tau * tau + 25.455844f * smag * norm * inv));
    float omega = 1.0f - 1.0f / tau_eff, kforce = 1.0f - 0.5f / tau_eff;
    float sxy = ux * fy + uy * fx, sxz = ux * fz + uz * fx, syz = uy * fz + uz * fy;
    float axx = r * ux * ux + omega * (nxx - ux * fx) + kforce * 2.0f * ux * fx;
    float ayy = r * uy * uy + omega * (nyy - uy * fy) + kforce * 2.0f * uy * fy;
    float azz = r * uz * uz + omega * (nzz - uz * fz) + kforce * 2.0f * uz * fz;
    float axy = r * ux * uy + omega * (nxy - 0.5f * sxy) + kforce * sxy;
    float axz = r * ux * uz + omega * (nxz - 0.5f * sxz) + kforce * sxz;
    float ayz = r * uy * uz + omega * (nyz - 0.5f * syz) + kforce * syz;
    float vx = ux + 0.5f * gx, vy = uy + 0.5f * gy, vz = uz + 0.5f * gz;
    out[0] = r;
    out[1] = vx;
    out[2] = vy;
    out[3] = vz;
    out[4] = axx - r * vx * vx;
    out[5] = ayy - r * vy * vy;
    out[6] = azz - r * vz * vz;
    out[7] = axy - r * vx * vy;
    out[8] = axz - r * vx * vz;
    out[9] = ayz - r * vy * vz;
}

/* The two element types of the second-order moments generate two copies of each kernel. */
#define BODY "lbm_body.h"
#include "per_type.h"

int samara_lbm_health(int nb, int cells, const float *m32, double *out) {
    size_t total = (size_t)nb * (size_t)cells;
    for (int b = 0; b < nb; b++) {
        double lo = 1e30, hi = -1e30, v2max = 0.0, bad = 0.0;
        const float *r = m32 + (size_t)b * cells;
        const float *vx = r + total, *vy = r + 2 * total, *vz = r + 3 * total;
        for (int c = 0; c < cells; c++) {
            float v2 = vx[c] * vx[c] + vy[c] * vy[c] + vz[c] * vz[c];
            if (!(r[c] == r[c] && v2 == v2) || fabsf(r[c]) > 1e30f || v2 > 1e30f) {
                bad += 1.0;
                continue;
            }
            if (r[c] < lo) lo = r[c];
            if (r[c] > hi) hi = r[c];
            if (v2 > v2max) v2max = v2;
        }
        out[4 * b] = lo;
        out[4 * b + 1] = hi;
        out[4 * b + 2] = v2max;
        out[4 * b + 3] = bad;
    }
    return 0;
}
