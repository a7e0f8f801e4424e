/* Fused Gaussian-kernel sums of Hamiltonian geodesic shooting, one precision.
 *
 * Included twice by gauss_field.c, with REAL = float / double and SFX = f32 / f64.
 * Arrays are structure-of-arrays: x[0..n), y[n..2n), z[2n..3n), so that the inner loop over
 * j is a plain unit-stride loop the compiler turns into AVX-512 lanes.
 *
 * With K_ij = exp(-|q_i - q_j|^2 / s^2), c = 2 / s^2, d_ij = q_i - q_j, a_ij = p_i . p_j:
 *   field:    v_i = sum_j K_ij p_j          f_i = c sum_j K_ij a_ij d_ij   (= dp_i/dt)
 *   flow:     u_k = sum_j K(x_k, q_j) p_j   (velocity at passive points x_k)
 *   adjoint:  gradients of sum_i gv_i.v_i + gf_i.f_i with respect to q and p.
 *   flow adjoint: gradients of sum_k g_k.u_k with respect to x, q and p.
 *
 * field and adjoint visit each unordered pair once (the kernel is symmetric). The pairs of
 * blocks are cut into a fixed number of groups, each summed serially into its own buffer and
 * the buffers added in a fixed order: the result does not depend on the thread count or on
 * the scheduling, so every run gives the same bits.
 */

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(name) CAT(name, SFX)

/* exp(x) for x <= 0, vectorisable: Cody-Waite reduction x = k ln2 + r, |r| <= ln2/2, then a
 * Taylor polynomial in r of degree EXP_DEGREE (7 for float32, 12 for float64: truncation
 * below the type's rounding) and 2^k through the exponent bits. Below EXP_MIN the result
 * underflows to 0 in the type anyway; the clamp keeps the exponent bits valid. */
static inline REAL FN(neg_exp_)(REAL x) {
    x = RMAX(x, (REAL)EXP_MIN);
    const REAL t = x * (REAL)1.4426950408889634;
    const REAL k = (REAL)(EXP_INT)(t - (REAL)0.5); /* round half-down: t <= 0 */
    REAL r = x - k * (REAL)LN2_HI;
    r = r - k * (REAL)LN2_LO;
    REAL poly = (REAL)INV_FACT(EXP_DEGREE);
    for (int d = EXP_DEGREE - 1; d >= 0; --d) poly = poly * r + (REAL)inv_fact_[d];
    const EXP_INT bits = ((EXP_INT)k + EXP_BIAS) << EXP_SHIFT;
    REAL scale;
    memcpy(&scale, &bits, sizeof scale);
    return poly * scale;
}

/* One block pair of the field. Off-diagonal pairs update both sides; a diagonal block is
 * walked fully (j over the whole block, i side only) so that its inner loop stays regular. */
static void FN(field_block_)(int n, const REAL *restrict q, const REAL *restrict p, REAL inv_s2,
                             int i0, int i1, int j0, int j1, int diag, REAL *restrict acc) {
    const REAL c = (REAL)2.0 * inv_s2;
    const REAL *qx = q, *qy = q + n, *qz = q + 2 * n;
    const REAL *px = p, *py = p + n, *pz = p + 2 * n;
    REAL *vx = acc, *vy = acc + n, *vz = acc + 2 * n;
    REAL *fx = acc + 3 * n, *fy = acc + 4 * n, *fz = acc + 5 * n;
    for (int i = i0; i < i1; ++i) {
        const REAL xi = qx[i], yi = qy[i], zi = qz[i];
        const REAL ai = px[i], bi = py[i], ci = pz[i];
        REAL svx = 0, svy = 0, svz = 0, sfx = 0, sfy = 0, sfz = 0;
        if (diag) {
#pragma omp simd reduction(+ : svx, svy, svz, sfx, sfy, sfz)
            for (int j = j0; j < j1; ++j) {
                const REAL dx = xi - qx[j], dy = yi - qy[j], dz = zi - qz[j];
                const REAL k = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2);
                const REAL w = c * k * (ai * px[j] + bi * py[j] + ci * pz[j]);
                svx += k * px[j];
                svy += k * py[j];
                svz += k * pz[j];
                sfx += w * dx;
                sfy += w * dy;
                sfz += w * dz;
            }
        } else {
#pragma omp simd reduction(+ : svx, svy, svz, sfx, sfy, sfz)
            for (int j = j0; j < j1; ++j) {
                const REAL dx = xi - qx[j], dy = yi - qy[j], dz = zi - qz[j];
                const REAL k = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2);
                const REAL w = c * k * (ai * px[j] + bi * py[j] + ci * pz[j]);
                svx += k * px[j];
                svy += k * py[j];
                svz += k * pz[j];
                sfx += w * dx;
                sfy += w * dy;
                sfz += w * dz;
                vx[j] += k * ai;
                vy[j] += k * bi;
                vz[j] += k * ci;
                fx[j] -= w * dx;
                fy[j] -= w * dy;
                fz[j] -= w * dz;
            }
        }
        vx[i] += svx;
        vy[i] += svy;
        vz[i] += svz;
        fx[i] += sfx;
        fy[i] += sfy;
        fz[i] += sfz;
    }
}

/* One block pair of the adjoint (see the header comment for the formulas). */
static void FN(adjoint_block_)(int n, const REAL *restrict q, const REAL *restrict p,
                               const REAL *restrict gv, const REAL *restrict gf, REAL inv_s2,
                               int i0, int i1, int j0, int j1, int diag, REAL *restrict acc) {
    const REAL c = (REAL)2.0 * inv_s2;
    const REAL *qx = q, *qy = q + n, *qz = q + 2 * n;
    const REAL *px = p, *py = p + n, *pz = p + 2 * n;
    const REAL *vx = gv, *vy = gv + n, *vz = gv + 2 * n;
    const REAL *hx = gf, *hy = gf + n, *hz = gf + 2 * n;
    REAL *gqx = acc, *gqy = acc + n, *gqz = acc + 2 * n;
    REAL *gpx = acc + 3 * n, *gpy = acc + 4 * n, *gpz = acc + 5 * n;
    for (int i = i0; i < i1; ++i) {
        const REAL xi = qx[i], yi = qy[i], zi = qz[i];
        const REAL ai = px[i], bi = py[i], ci = pz[i];
        const REAL gvxi = vx[i], gvyi = vy[i], gvzi = vz[i];
        const REAL hxi = hx[i], hyi = hy[i], hzi = hz[i];
        REAL sqx = 0, sqy = 0, sqz = 0, spx = 0, spy = 0, spz = 0;
        /* On a diagonal block each unordered pair is met twice (i,j) and (j,i); the i side
         * alone then sums the full gradient, so only i is written there. */
#pragma omp simd reduction(+ : sqx, sqy, sqz, spx, spy, spz)
        for (int j = j0; j < j1; ++j) {
            const REAL dx = xi - qx[j], dy = yi - qy[j], dz = zi - qz[j];
            const REAL k = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2);
            const REAL a = ai * px[j] + bi * py[j] + ci * pz[j];
            const REAL ex = hxi - hx[j], ey = hyi - hy[j], ez = hzi - hz[j];
            const REAL e = ex * dx + ey * dy + ez * dz;
            const REAL s = gvxi * px[j] + gvyi * py[j] + gvzi * pz[j] + vx[j] * ai + vy[j] * bi +
                           vz[j] * ci;
            const REAL ck = c * k;
            const REAL rq = -ck * (s + c * a * e);
            const REAL ra = ck * a;
            const REAL gx = rq * dx + ra * ex, gy = rq * dy + ra * ey, gz = rq * dz + ra * ez;
            const REAL cke = ck * e;
            sqx += gx;
            sqy += gy;
            sqz += gz;
            spx += k * vx[j] + cke * px[j];
            spy += k * vy[j] + cke * py[j];
            spz += k * vz[j] + cke * pz[j];
            if (!diag) {
                gqx[j] -= gx;
                gqy[j] -= gy;
                gqz[j] -= gz;
                gpx[j] += k * gvxi + cke * ai;
                gpy[j] += k * gvyi + cke * bi;
                gpz[j] += k * gvzi + cke * ci;
            }
        }
        gqx[i] += sqx;
        gqy[i] += sqy;
        gqz[i] += sqz;
        /* the diagonal j == i contributed k * gv_i (k = 1, e = 0): exactly the self term */
        gpx[i] += spx;
        gpy[i] += spy;
        gpz[i] += spz;
    }
}

typedef void (*FN(block_fn_))(int n, const REAL *, const REAL *, const REAL *, const REAL *,
                              REAL, int, int, int, int, int, REAL *);

/* The symmetric driver shared by field and adjoint: block pairs (I <= J) in a fixed list,
 * cut into `groups` contiguous runs; each run sums into its own 6n buffer. */
static int FN(symmetric_)(int n, const REAL *q, const REAL *p, const REAL *gv, const REAL *gf,
                          REAL sigma, int block, int groups, int adjoint, REAL *out6) {
    const REAL inv_s2 = (REAL)1.0 / (sigma * sigma);
    const int nb = (n + block - 1) / block;
    const long npairs = (long)nb * (nb + 1) / 2;
    if (groups > npairs) groups = (int)npairs;
    if (groups < 1) groups = 1;
    REAL *buf = (REAL *)calloc((size_t)groups * 6 * (size_t)n, sizeof(REAL));
    int *pi = (int *)malloc(sizeof(int) * (size_t)npairs);
    int *pj = (int *)malloc(sizeof(int) * (size_t)npairs);
    if (!buf || !pi || !pj) {
        free(buf);
        free(pi);
        free(pj);
        return -1;
    }
    long m = 0;
    for (int bi = 0; bi < nb; ++bi)
        for (int bj = bi; bj < nb; ++bj) {
            pi[m] = bi;
            pj[m] = bj;
            ++m;
        }
#pragma omp parallel if ((double)n * n > PARALLEL_PAIRS)
    {
        const unsigned int csr = denormals_off_();
#pragma omp for schedule(dynamic, 1)
    for (int g = 0; g < groups; ++g) {
        const long lo = npairs * g / groups, hi = npairs * (g + 1) / groups;
        REAL *acc = buf + (size_t)g * 6 * (size_t)n;
        for (long t = lo; t < hi; ++t) {
            const int i0 = pi[t] * block, j0 = pj[t] * block;
            const int i1 = i0 + block < n ? i0 + block : n;
            const int j1 = j0 + block < n ? j0 + block : n;
            const int diag = pi[t] == pj[t];
            if (adjoint)
                FN(adjoint_block_)(n, q, p, gv, gf, inv_s2, i0, i1, j0, j1, diag, acc);
            else
                FN(field_block_)(n, q, p, inv_s2, i0, i1, j0, j1, diag, acc);
        }
    }
    /* fixed-order reduction over groups, parallel over entries */
#pragma omp for schedule(static)
    for (long e = 0; e < 6L * n; ++e) {
        REAL s = 0;
        for (int g = 0; g < groups; ++g) s += buf[(size_t)g * 6 * (size_t)n + (size_t)e];
        out6[e] = s;
    }
        denormals_restore_(csr);
    }
    free(buf);
    free(pi);
    free(pj);
    return 0;
}

/* v (3n) and f (3n) of the Hamiltonian field at (q, p); out6 = [v; f]. */
int FN(samara_field_)(int n, const REAL *q, const REAL *p, REAL sigma, int block, int groups,
                      REAL *out6) {
    return FN(symmetric_)(n, q, p, NULL, NULL, sigma, block, groups, 0, out6);
}

/* Gradients of sum gv.v + gf.f with respect to q and p; out6 = [gq; gp]. */
int FN(samara_field_adjoint_)(int n, const REAL *q, const REAL *p, const REAL *gv,
                              const REAL *gf, REAL sigma, int block, int groups, REAL *out6) {
    return FN(symmetric_)(n, q, p, gv, gf, sigma, block, groups, 1, out6);
}

/* u (3m): velocity of the flow at m passive points x (3m), from control points q, p (3n).
 * Rows are independent, so a plain parallel loop is deterministic. */
int FN(samara_flow_)(int m, const REAL *x, int n, const REAL *q, const REAL *p, REAL sigma,
                     REAL *u) {
    const REAL inv_s2 = (REAL)1.0 / (sigma * sigma);
    const REAL *qx = q, *qy = q + n, *qz = q + 2 * n;
    const REAL *px = p, *py = p + n, *pz = p + 2 * n;
#pragma omp parallel if ((double)n * m > PARALLEL_PAIRS)
    {
        const unsigned int csr = denormals_off_();
#pragma omp for schedule(static)
    for (int k = 0; k < m; ++k) {
        const REAL xk = x[k], yk = x[m + k], zk = x[2 * m + k];
        REAL sx = 0, sy = 0, sz = 0;
#pragma omp simd reduction(+ : sx, sy, sz)
        for (int j = 0; j < n; ++j) {
            const REAL dx = xk - qx[j], dy = yk - qy[j], dz = zk - qz[j];
            const REAL w = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2);
            sx += w * px[j];
            sy += w * py[j];
            sz += w * pz[j];
        }
        u[k] = sx;
        u[m + k] = sy;
        u[2 * m + k] = sz;
    }
        denormals_restore_(csr);
    }
    return 0;
}

/* Gradients of sum_k g_k . u_k (u from flow) with respect to x, q and p:
 *   gx_k = -c sum_j K_kj (g_k . p_j) (x_k - q_j)
 *   gq_j =  c sum_k K_kj (g_k . p_j) (x_k - q_j)      gp_j = sum_k K_kj g_k
 * Two sweeps, one over the rows of x and one over those of q, each row summed serially by
 * one thread: the kernel is evaluated twice per pair, but no two threads ever add into one
 * row, so the result has the same bits on every run. out = [gx (3m); gq (3n); gp (3n)]. */
int FN(samara_flow_adjoint_)(int m, const REAL *x, int n, const REAL *q, const REAL *p,
                             const REAL *g, REAL sigma, REAL *out) {
    const REAL inv_s2 = (REAL)1.0 / (sigma * sigma);
    const REAL c = (REAL)2.0 * inv_s2;
    const REAL *xx = x, *xy = x + m, *xz = x + 2 * m;
    const REAL *qx = q, *qy = q + n, *qz = q + 2 * n;
    const REAL *px = p, *py = p + n, *pz = p + 2 * n;
    const REAL *gx = g, *gy = g + m, *gz = g + 2 * m;
    REAL *ox = out, *oq = out + 3 * m, *op = out + 3 * m + 3 * n;
#pragma omp parallel if ((double)n * m > PARALLEL_PAIRS)
    {
        const unsigned int csr = denormals_off_();
#pragma omp for schedule(static)
        for (int k = 0; k < m; ++k) {
            const REAL xk = xx[k], yk = xy[k], zk = xz[k];
            const REAL ak = gx[k], bk = gy[k], ck = gz[k];
            REAL sx = 0, sy = 0, sz = 0;
#pragma omp simd reduction(+ : sx, sy, sz)
            for (int j = 0; j < n; ++j) {
                const REAL dx = xk - qx[j], dy = yk - qy[j], dz = zk - qz[j];
                const REAL w = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2) *
                               (ak * px[j] + bk * py[j] + ck * pz[j]);
                sx += w * dx;
                sy += w * dy;
                sz += w * dz;
            }
            ox[k] = -c * sx;
            ox[m + k] = -c * sy;
            ox[2 * m + k] = -c * sz;
        }
#pragma omp for schedule(static)
        for (int j = 0; j < n; ++j) {
            const REAL xj = qx[j], yj = qy[j], zj = qz[j];
            const REAL aj = px[j], bj = py[j], cj = pz[j];
            REAL sx = 0, sy = 0, sz = 0, tx = 0, ty = 0, tz = 0;
#pragma omp simd reduction(+ : sx, sy, sz, tx, ty, tz)
            for (int k = 0; k < m; ++k) {
                const REAL dx = xx[k] - xj, dy = xy[k] - yj, dz = xz[k] - zj;
                const REAL kk = FN(neg_exp_)(-(dx * dx + dy * dy + dz * dz) * inv_s2);
                const REAL w = kk * (gx[k] * aj + gy[k] * bj + gz[k] * cj);
                sx += w * dx;
                sy += w * dy;
                sz += w * dz;
                tx += kk * gx[k];
                ty += kk * gy[k];
                tz += kk * gz[k];
            }
            oq[j] = c * sx;
            oq[n + j] = c * sy;
            oq[2 * n + j] = c * sz;
            op[j] = tx;
            op[n + j] = ty;
            op[2 * n + j] = tz;
        }
        denormals_restore_(csr);
    }
    return 0;
}

#undef FN
#undef CAT
#undef CAT_
