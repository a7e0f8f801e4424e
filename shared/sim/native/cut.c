/* Cut links and cut cells for CPUs: the algorithm of shared/sim/kernels/cut.py (see its
 * docstring for the line parametrisation and the seam rule), in float32 like the Taichi
 * kernels, with every output in a deterministic order whatever the thread count: links in
 * the order of (line direction, face, lattice line, side), slots in order of first claim. */
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "kernels.h"

/* min and max that gcc vectorises (fminf/fmaxf carry NaN rules it will not drop) */
static inline float lo3(float a, float b, float c) {
    float m = a < b ? a : b;
    return m < c ? m : c;
}

static inline float hi3(float a, float b, float c) {
    float m = a > b ? a : b;
    return m > c ? m : c;
}

static inline float edge(float au, float aw, float bu, float bw, float pu, float pw) {
    return (bu - au) * (pw - aw) - (bw - aw) * (pu - au);
}

/* Edge function of a → b at p, evaluated in the canonical (lower index first) order, so the
 * two triangles sharing an edge compute bit-identical values for it. */
static inline float oriented_edge(int ia, float au, float aw, int ib, float bu, float bw,
                                  float pu, float pw) {
    return ia < ib ? edge(au, aw, bu, bw, pu, pw) : -edge(bu, bw, au, aw, pu, pw);
}

typedef struct {
    int *cell; /* (cap, 4) */
    int *dir;
    float *q;
    int count, cap;
} link_list;

static int push(link_list *l, int b, int x, int y, int z, int dir, float q) {
    if (l->count == l->cap) {
        int cap = l->cap ? 2 * l->cap : 256;
        int *cell = realloc(l->cell, (size_t)cap * 4 * sizeof(int));
        if (cell == NULL) return 1;
        l->cell = cell;
        int *d = realloc(l->dir, (size_t)cap * sizeof(int));
        if (d == NULL) return 1;
        l->dir = d;
        float *qq = realloc(l->q, (size_t)cap * sizeof(float));
        if (qq == NULL) return 1;
        l->q = qq;
        l->cap = cap;
    }
    int k = l->count++;
    l->cell[4 * k] = b;
    l->cell[4 * k + 1] = x;
    l->cell[4 * k + 2] = y;
    l->cell[4 * k + 3] = z;
    l->dir[k] = dir;
    l->q[k] = q;
    return 0;
}

/* The links that line direction li cuts, over all faces. fc: (9, T) the faces' vertex
 * coordinates in grid units (p0x, p0y, p0z, p1x, …); flag: (T,) scratch. A first pass,
 * vectorised over faces, keeps the faces whose projection covers a lattice line at all
 * (most cover none: a triangle is about a cell across); the exact test runs on those. */
static int find_line(int n, const float *fc, int n_faces, const int *faces,
                     const int *face_batch, const int *L, unsigned char *flag, link_list *out) {
    const int vel = L[0], opp = L[1], k = L[2], a = L[3], c = L[4];
    const float da = (float)L[5], dc = (float)L[6];
    const size_t T = (size_t)n_faces;
    const float *s0v = fc + k * T, *s1v = fc + (3 + k) * T, *s2v = fc + (6 + k) * T;
    const float *a0v = fc + a * T, *a1v = fc + (3 + a) * T, *a2v = fc + (6 + a) * T;
    const float *c0v = fc + c * T, *c1v = fc + (3 + c) * T, *c2v = fc + (6 + c) * T;
    for (int t = 0; t < n_faces; t++) {
        const float u0 = a0v[t] - da * s0v[t], u1 = a1v[t] - da * s1v[t];
        const float u2 = a2v[t] - da * s2v[t];
        const float w0 = c0v[t] - dc * s0v[t], w1 = c1v[t] - dc * s1v[t];
        const float w2 = c2v[t] - dc * s2v[t];
        const float ulo = ceilf(lo3(u0, u1, u2)), uhi = floorf(hi3(u0, u1, u2));
        const float wlo = ceilf(lo3(w0, w1, w2)), whi = floorf(hi3(w0, w1, w2));
        flag[t] = (unsigned char)((ulo <= uhi) & (wlo <= whi));
    }
    for (int t = 0; t < n_faces; t++) {
        if (!flag[t]) continue;
        const int b = face_batch[t];
        const int i0 = faces[3 * t], i1 = faces[3 * t + 1], i2 = faces[3 * t + 2];
        const float s0 = s0v[t], s1 = s1v[t], s2 = s2v[t];
        const float u0 = a0v[t] - da * s0, u1 = a1v[t] - da * s1, u2 = a2v[t] - da * s2;
        const float w0 = c0v[t] - dc * s0, w1 = c1v[t] - dc * s1, w2 = c2v[t] - dc * s2;
        const int ulo = (int)ceilf(lo3(u0, u1, u2)), uhi = (int)floorf(hi3(u0, u1, u2));
        const int wlo = (int)ceilf(lo3(w0, w1, w2)), whi = (int)floorf(hi3(w0, w1, w2));
        for (int uu = ulo; uu <= uhi; uu++) {
            for (int ww = wlo; ww <= whi; ww++) {
                const float pu = (float)uu, pw = (float)ww;
                const float e0 = oriented_edge(i1, u1, w1, i2, u2, w2, pu, pw);
                const float e1 = oriented_edge(i2, u2, w2, i0, u0, w0, pu, pw);
                const float e2 = oriented_edge(i0, u0, w0, i1, u1, w1, pu, pw);
                const float total = e0 + e1 + e2;
                const int inside =
                    (e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0);
                if (!inside || total == 0.0f) continue;
                const float sh = (e0 * s0 + e1 * s1 + e2 * s2) / total;
                const int lo = (int)floorf(sh);
                for (int side = 0; side < 2; side++) {
                    const int m = lo + side;
                    int x[3];
                    x[k] = m;
                    x[a] = uu + L[5] * m;
                    x[c] = ww + L[6] * m;
                    if (x[0] < 0 || x[0] >= n || x[1] < 0 || x[1] >= n || x[2] < 0 || x[2] >= n)
                        continue;
                    /* at B = A + d the pull along d is cut, at A the pull along −d */
                    const int dir = side == 1 ? vel : opp;
                    const float q = side == 1 ? (float)m - sh : sh - (float)m;
                    if (push(out, b, x[0], x[1], x[2], dir, q)) return 1;
                }
            }
        }
    }
    return 0;
}

int samara_cut_links(int n, int n_verts, const float *verts_body, const int *vert_batch,
                     const float *rot, const float *params, float *verts_grid, int n_faces,
                     const int *faces, const int *face_batch, const int *lines, int capacity,
                     int *link_cell, int *link_dir, float *link_q, int *n_links, int threads) {
    for (int v = 0; v < n_verts; v++) {
        const int b = vert_batch[v];
        const float *R = rot + 9 * b, *p = verts_body + 3 * v;
        for (int r = 0; r < 3; r++)
            verts_grid[3 * v + r] = params[12 * b + 9 + r] + R[3 * r] * p[0] +
                                    R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2];
    }
    const size_t T = (size_t)n_faces;
    float *fc = malloc(9 * (T ? T : 1) * sizeof(float));
    link_list parts[13];
    memset(parts, 0, sizeof(parts));
    if (fc == NULL) return 1;
    for (size_t t = 0; t < T; t++)
        for (int j = 0; j < 3; j++)
            for (int r = 0; r < 3; r++)
                fc[(3 * j + r) * T + t] = verts_grid[3 * faces[3 * t + j] + r];
    int status = 0;
    /* one list per line direction, concatenated in direction order: the same whatever the
     * thread count */
    const int nt = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel num_threads(nt) reduction(| : status)
    {
        unsigned char *flag = malloc(T ? T : 1);
        if (flag == NULL) status |= 1;
#pragma omp for schedule(dynamic, 1)
        for (int li = 0; li < 13; li++)
            if (flag != NULL)
                status |= find_line(n, fc, n_faces, faces, face_batch, lines + 7 * li, flag,
                                    &parts[li]);
        free(flag);
    }
    free(fc);
    int total = 0;
    for (int li = 0; li < 13; li++) {
        link_list *l = &parts[li];
        for (int k = 0; k < l->count; k++, total++) {
            if (total >= capacity) continue;
            memcpy(link_cell + 4 * total, l->cell + 4 * k, 4 * sizeof(int));
            link_dir[total] = l->dir[k];
            link_q[total] = l->q[k];
        }
        free(l->cell);
        free(l->dir);
        free(l->q);
    }
    *n_links = total;
    return status;
}

int samara_cut_slots(int n, int n_links, const int *link_cell, const int *link_dir,
                     const float *link_q, int *slot, int prev_slots, int capacity,
                     int *slot_cell, int *slot_mask, float *slot_q, int *n_slots) {
    for (int s = 0; s < prev_slots && s < capacity; s++) {
        const int *c = slot_cell + 4 * s;
        slot[(((size_t)c[0] * n + c[1]) * n + c[2]) * n + c[3]] = -1;
    }
    int used = 0;
    for (int k = 0; k < n_links; k++) {
        const int *c = link_cell + 4 * k;
        const size_t flat = (((size_t)c[0] * n + c[1]) * n + c[2]) * n + c[3];
        int s = slot[flat];
        if (s < 0) {
            if (used >= capacity) {
                used++;
                continue;
            }
            s = used++;
            slot[flat] = s;
            memcpy(slot_cell + 4 * s, c, 4 * sizeof(int));
            slot_mask[s] = 0;
            for (int i = 0; i < 27; i++) slot_q[27 * s + i] = 2.0f;
        }
        if (s >= capacity) continue;
        slot_mask[s] |= 1 << link_dir[k];
        if (link_q[k] < slot_q[27 * s + link_dir[k]]) slot_q[27 * s + link_dir[k]] = link_q[k];
    }
    *n_slots = used;
    return 0;
}
