/* The D3Q27 velocities, the rebuild of f_i from a cell's ten moments and the per-cell
 * products it takes, shared by the stream–collide (lbm.c) and the coupling of nested levels
 * (levels.c). */
#ifndef SAMARA_SIM_REBUILD_H
#define SAMARA_SIM_REBUILD_H

#include <stdlib.h>

/* The 27 velocities in the order of shared/sim/lattice.py: by |c|₁, then lexicographic. */
static const int VEL[27][3] = {
    {0, 0, 0},
    {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}, {0, 0, 1}, {0, 1, 0}, {1, 0, 0},
    {-1, -1, 0}, {-1, 0, -1}, {-1, 0, 1}, {-1, 1, 0}, {0, -1, -1}, {0, -1, 1},
    {0, 1, -1}, {0, 1, 1}, {1, -1, 0}, {1, 0, -1}, {1, 0, 1}, {1, 1, 0},
    {-1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {-1, 1, 1},
    {1, -1, -1}, {1, -1, 1}, {1, 1, -1}, {1, 1, 1},
};

static inline float weight_of(int cx, int cy, int cz) {
    int s = abs(cx) + abs(cy) + abs(cz);
    return s == 0 ? 8.0f / 27.0f : s == 1 ? 2.0f / 27.0f : s == 2 ? 1.0f / 54.0f : 1.0f / 216.0f;
}

/* c·(x, y, z) without multiplying by zero (0·x cannot be folded away under IEEE rules). */
static inline float dot_c(int cx, int cy, int cz, float x, float y, float z) {
    float r = 0.0f;
    if (cx) r += cx > 0 ? x : -x;
    if (cy) r += cy > 0 ? y : -y;
    if (cz) r += cz > 0 ? z : -z;
    return r;
}

/* f_i from a cell's moments: the third-order Hermite equilibrium plus the non-equilibrium
 * part, recursively regularised (Malaspinas 2015): the second-order coefficient P and the
 * third-order one it implies, a3 = sym(v* ⊗ P) (a3_abg = v_a P_bg + v_b P_ag + v_g P_ab),
 * whose D3Q27 share 4.5 w_i H3(c_i):a3 is 4.5 w_i (3 e H2(c_i):P − 2 c_i·(P v*)), e = c_i·v*.
 * Without the a3 term (the plain regularised rebuild) a uniform stream at the flight τ is
 * linearly unstable from Mach ≈ 0.05 up (docs/studies/divergence.md). (qx, qy, qz) = P v*
 * and tr = tr P, once per cell: the streaming buffers them with the row. The diagonal of
 * H2(c):P is written through tr so that each velocity reads as few stored values as it can
 * (a corner none of P's diagonal, an edge one): the z loop is bound by those reads.
 *
 * It returns f_i − w_i, from r1 = ρ − 1: the streaming sums those deviations, which are
 * small, so that ρ − 1 and Π − I/3 keep the bits that float32 sums of f_i ≈ w_i lose. The
 * rounding of whole f_i added up to a bias of a few 10⁻⁹ a cell and a step in the mass of
 * a periodic box (9·10⁻⁶ of it over 2000 steps of a small vortex;
 * docs/studies/refinement.md). */
static inline float rebuild_q(int cx, int cy, int cz, float r1, float vx, float vy, float vz,
                              float v2, float pxx, float pyy, float pzz, float pxy, float pxz,
                              float pyz, float qx, float qy, float qz, float tr) {
    const float e = dot_c(cx, cy, cz, vx, vy, vz);
    const float poly1 = e * (3.0f + e * (4.5f + 4.5f * e)) - v2 * (1.5f + 4.5f * e);
    const int k = abs(cx) + abs(cy) + abs(cz);
    float d; /* Σ_a c_a² P_aa − tr/3 */
    if (k == 0)
        d = -tr / 3.0f;
    else if (k == 1)
        d = (cx ? pxx : cy ? pyy : pzz) - tr / 3.0f;
    else if (k == 2)
        d = 2.0f * tr / 3.0f - (!cx ? pxx : !cy ? pyy : pzz);
    else
        d = 2.0f * tr / 3.0f;
    float hp = 4.5f * d;
    if (cx && cy) hp += 9.0f * (float)(cx * cy) * pxy;
    if (cx && cz) hp += 9.0f * (float)(cx * cz) * pxz;
    if (cy && cz) hp += 9.0f * (float)(cy * cz) * pyz;
    hp = hp * (1.0f + 3.0f * e) - 9.0f * dot_c(cx, cy, cz, qx, qy, qz);
    return weight_of(cx, cy, cz) * (r1 + (1.0f + r1) * poly1 + hp);
}

/* f_i itself, with P v* computed here (the cut cells' few rebuilds). */
static inline float rebuild(int cx, int cy, int cz, float r, float vx, float vy, float vz,
                            float v2, float pxx, float pyy, float pzz, float pxy, float pxz,
                            float pyz) {
    return weight_of(cx, cy, cz) +
           rebuild_q(cx, cy, cz, r - 1.0f, vx, vy, vz, v2, pxx, pyy, pzz, pxy, pxz, pyz,
                     pxx * vx + pxy * vy + pxz * vz, pxy * vx + pyy * vy + pyz * vz,
                     pxz * vx + pyz * vy + pzz * vz, pxx + pyy + pzz);
}

/* The per-cell products rebuild_q takes beside a row of moments (components stride apart,
 * cells [z0, z1)): v2 = |v*|² and q = (P v*, tr P), four components stride apart. The
 * pointers are restrict, the regions disjoint: without that gcc kept the loop scalar, and
 * the streaming loads each row three times, which made it a large share of the
 * stream–collide's time (docs/studies/performance.md). */
static inline void row_products(const float *restrict vx, const float *restrict vy,
                                const float *restrict vz, const float *restrict p, int stride,
                                int z0, int z1, float *restrict v2, float *restrict q) {
    const float *pxx = p, *pyy = p + stride, *pzz = p + 2 * stride, *pxy = p + 3 * stride;
    const float *pxz = p + 4 * stride, *pyz = p + 5 * stride;
    for (int z = z0; z < z1; z++) {
        v2[z] = vx[z] * vx[z] + vy[z] * vy[z] + vz[z] * vz[z];
        q[z] = pxx[z] * vx[z] + pxy[z] * vy[z] + pxz[z] * vz[z];
        q[stride + z] = pxy[z] * vx[z] + pyy[z] * vy[z] + pyz[z] * vz[z];
        q[2 * stride + z] = pxz[z] * vx[z] + pyz[z] * vy[z] + pzz[z] * vz[z];
        q[3 * stride + z] = pxx[z] + pyy[z] + pzz[z];
    }
}

#endif
