/* The coupling of nested lattice levels (shared/nesting.py for the geometry,
 * shared/sim/levels.py for the scheme): a finer level's ghost layer from its parent, and
 * the parent's covered nodes from the finer level. Each level is stored as lbm.c stores a
 * lattice (B·m³ cells of edge m, component-major); a finer level of K covered parent
 * nodes has m = 2K + 2, node j at parent coordinate lo − 3/4 + j/2.
 *
 * Ghosts: ρ, ρv* and P of the parent, interpolated to the ghost's place by the tensor
 * product of three-point (quadratic) Lagrange weights about the nearest parent node, at
 * parent time t + θ by linear interpolation between its two states; v* is shifted by the
 * change of the half-step body force between the levels and P rescaled by the ratio of
 * the levels' non-equilibrium stresses (shared/sim/levels.py: LevelPlan.ratios); the face
 * ghosts' P then gains the finer level's P of the strain by which the finer level's own
 * velocities next to them depart from the interpolant (strain_correction in levels_body.h).
 * Restriction: each covered parent node takes ρ, ρv* and P of the finer level through a
 * cubic filter over four finer nodes an axis (or the mean of its 2³ children), with the
 * inverse shift and ratio, or ρ and ρv* only, keeping the stress of the parent's own
 * collision. Both are independent per node, so the results do not depend on the thread
 * count. */
#include <omp.h>
#include <stddef.h>
#include <stdlib.h>

#include "convert.h"
#include "kernels.h"
#include "rebuild.h"

/* The parent node nearest fine node j (of a level whose block starts at parent node lo)
 * and the quadratic weights of parent nodes X − 1, X, X + 1 at the node's offset
 * s = ∓1/4 from X. */
static inline int parent_of(int j, int lo, float *w) {
    const int k = j - 1;                      /* node j is child k mod 2 of parent lo + ⌊k/2⌋ */
    const int x = lo + (k >= 0 ? k / 2 : -1); /* ⌊k/2⌋ for k ≥ −1 */
    const float s = (k & 1) ? 0.25f : -0.25f;
    w[0] = 0.5f * s * (s - 1.0f);
    w[1] = 1.0f - s * s;
    w[2] = 0.5f * s * (s + 1.0f);
    return x;
}

/* The 26 moving velocities of VEL, in its order, each written out for F(cx, cy, cz): the
 * exchange's loops along rows are inlined once a velocity, with the velocity a constant. */
#define MOVING_VELOCITIES(F)                                                                   \
    F(-1, 0, 0) F(0, -1, 0) F(0, 0, -1) F(0, 0, 1) F(0, 1, 0) F(1, 0, 0) F(-1, -1, 0)          \
    F(-1, 0, -1) F(-1, 0, 1) F(-1, 1, 0) F(0, -1, -1) F(0, -1, 1) F(0, 1, -1) F(0, 1, 1)       \
    F(1, -1, 0) F(1, 0, -1) F(1, 0, 1) F(1, 1, 0) F(-1, -1, -1) F(-1, -1, 1) F(-1, 1, -1)      \
    F(-1, 1, 1) F(1, -1, -1) F(1, -1, 1) F(1, 1, -1) F(1, 1, 1)

#define BODY "levels_body.h"
#include "per_type.h"

/* Take the interface's exchange mismatch (samara_level_flux, summed: corr (B, 4) float64,
 * mass and momentum per shell node) away from each parent node around the block in c32
 * (edge nc, the state at t + 1): ρ −= corr[0], ρv* −= corr[1:4]. Spread evenly: the parent
 * and the finer level carry the same link across the interface at different places near
 * the block's edges and corners (a coarse diagonal link from an edge node is two finer
 * links from the face nodes beside it), so only the sums over the interface agree for a
 * uniform stream, and a correction node by node would move mass between those nodes.
 * applied (B, 4): what the float32 state took, summed (rows in order: the same on any
 * thread count), for the caller to carry the rounding over to the next step. */
int samara_level_reflux(int nb, int nc, float *c32, int lo, int k, const double *corr,
                        double *applied, int threads) {
    const size_t total = (size_t)nb * nc * nc * nc;
    const int sn = k + 2, rows = nb * sn * sn;
    double *took = malloc((size_t)rows * 4 * sizeof(double));
    if (took == NULL) return 1;
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
    for (int row = 0; row < rows; row++) {
        const int b = row / (sn * sn), ix = (row / sn) % sn, iy = row % sn;
        const int inner = ix > 0 && ix < sn - 1 && iy > 0 && iy < sn - 1;
        const double *f = corr + 4 * (size_t)b;
        double sum[4] = {0.0, 0.0, 0.0, 0.0};
        for (int iz = 0; iz < sn; iz += inner ? sn - 1 : 1) {
            const size_t c = (((size_t)b * nc + lo - 1 + ix) * nc + lo - 1 + iy) * nc + lo - 1 + iz;
            const double r = c32[c];
            const float r_new = (float)(r - f[0]);
            for (int a = 1; a < 4; a++) {
                const double j = r * c32[a * total + c];
                const float v = (float)((j - f[a]) / r_new);
                c32[a * total + c] = v;
                sum[a] += j - (double)r_new * v;
            }
            c32[c] = r_new;
            sum[0] += r - (double)r_new;
        }
        for (int q = 0; q < 4; q++) took[4 * (size_t)row + q] = sum[q];
    }
    for (int b = 0; b < nb; b++)
        for (int q = 0; q < 4; q++) applied[4 * b + q] = 0.0;
    for (int row = 0; row < rows; row++)
        for (int q = 0; q < 4; q++) applied[4 * (row / (sn * sn)) + q] += took[4 * (size_t)row + q];
    free(took);
    return 0;
}

/* sum (B, 4) = flux (samara_level_flux's, (B, S, S, S, 4), S = K + 2) summed over the shell
 * around the block, its nodes in order, and those entries cleared for the next step (the
 * block's own stay 0). */
int samara_level_flux_sum(int nb, int k, double *flux, double *sum) {
    const int sn = k + 2;
    for (int b = 0; b < nb; b++) {
        double acc[4] = {0.0, 0.0, 0.0, 0.0};
        for (int ix = 0; ix < sn; ix++)
            for (int iy = 0; iy < sn; iy++) {
                const int inner = ix > 0 && ix < sn - 1 && iy > 0 && iy < sn - 1;
                for (int iz = 0; iz < sn; iz += inner ? sn - 1 : 1) {
                    double *f = flux + ((((size_t)b * sn + ix) * sn + iy) * sn + iz) * 4;
                    for (int q = 0; q < 4; q++) {
                        acc[q] += f[q];
                        f[q] = 0.0;
                    }
                }
            }
        for (int q = 0; q < 4; q++) sum[4 * b + q] = acc[q];
    }
    return 0;
}
