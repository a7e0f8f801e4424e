/* Cut links and cut cells for CPUs: the algorithm of shared/sim/backends/taichi/cut.py (see its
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

/* The 13 lattice line directions, row for row shared/sim/lattice.py LINE_TABLE (the
 * library loader checks them against it through samara_cut_line): velocity index of d, of
 * −d, the axis k along the line (d_k = +1), the axes a, c across it, d_a and d_c. Compiled
 * in so that the face pass below folds every projection into a sum or difference. */
static const int LINES[13][7] = {
    {4, 3, 2, 0, 1, 0, 0},     {5, 2, 1, 0, 2, 0, 0},    {6, 1, 0, 1, 2, 0, 0},
    {9, 16, 2, 0, 1, -1, 0},   {10, 15, 1, 0, 2, -1, 0}, {12, 13, 2, 0, 1, 0, -1},
    {14, 11, 2, 0, 1, 0, 1},   {17, 8, 2, 0, 1, 1, 0},   {18, 7, 1, 0, 2, 1, 0},
    {20, 25, 2, 0, 1, -1, -1}, {22, 23, 2, 0, 1, -1, 1}, {24, 21, 2, 0, 1, 1, -1},
    {26, 19, 2, 0, 1, 1, 1},
};

int samara_cut_line(int li, int *out) {
    if (li < 0 || li >= 13) return 1;
    memcpy(out, LINES[li], sizeof(LINES[li]));
    return 0;
}

typedef struct {
    int *cell; /* (cap, 4) */
    int *dir;
    float *q;
    int count, cap;
} link_list;

/* What the cut-link kernel keeps between calls, so that a step allocates nothing once the
 * buffers have grown: the per-face direction masks, the faces with any direction set, and
 * one link list per (thread, line direction). */
struct samara_cut_work {
    unsigned short *mask;
    int *hits;
    size_t faces_cap;
    link_list (*parts)[13];
    int threads_cap;
};

samara_cut_work *samara_cut_work_new(void) { return calloc(1, sizeof(samara_cut_work)); }

void samara_cut_work_free(samara_cut_work *w) {
    if (w == NULL) return;
    for (int t = 0; t < w->threads_cap; t++)
        for (int li = 0; li < 13; li++) {
            free(w->parts[t][li].cell);
            free(w->parts[t][li].dir);
            free(w->parts[t][li].q);
        }
    free(w->parts);
    free(w->mask);
    free(w->hits);
    free(w);
}

/* Room for n_faces faces and nt threads; the lists start empty. */
static int reserve(samara_cut_work *w, size_t n_faces, int nt) {
    if (n_faces > w->faces_cap) {
        unsigned short *mask = realloc(w->mask, n_faces * sizeof(*mask));
        if (mask == NULL) return 1;
        w->mask = mask;
        int *hits = realloc(w->hits, n_faces * sizeof(*hits));
        if (hits == NULL) return 1;
        w->hits = hits;
        w->faces_cap = n_faces;
    }
    if (nt > w->threads_cap) {
        link_list(*parts)[13] = realloc(w->parts, (size_t)nt * sizeof(*parts));
        if (parts == NULL) return 1;
        memset(parts + w->threads_cap, 0, (size_t)(nt - w->threads_cap) * sizeof(*parts));
        w->parts = parts;
        w->threads_cap = nt;
    }
    for (int t = 0; t < nt; t++)
        for (int li = 0; li < 13; li++) w->parts[t][li].count = 0;
    return 0;
}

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

/* Whether [min, max] of the three values holds an integer. */
static inline int covers(float v0, float v1, float v2) {
    return ceilf(lo3(v0, v1, v2)) <= floorf(hi3(v0, v1, v2));
}

/* covers() of the vertices' p_i + p_j (plus) or p_i − p_j. */
static inline int covers_pair(const float *p0, const float *p1, const float *p2, int i, int j,
                              int plus) {
    return plus ? covers(p0[i] + p0[j], p1[i] + p1[j], p2[i] + p2[j])
                : covers(p0[i] - p0[j], p1[i] - p1[j], p2[i] - p2[j]);
}

/* Index into face_mask's nine range tests of the projection p_a − d p_k (d ∈ {−1, 0, 1}):
 * the three axes, then per pair of axes (0 1, 0 2, 1 2) its sum and its difference (the
 * order within a pair does not matter: an interval holds an integer when its negation
 * does). */
static inline int projection(int a, int k, int d) {
    return d == 0 ? a : 3 + 2 * (a + k - 1) + (d > 0);
}

/* Bit li set where line direction li's projection of the face (p: its three vertices)
 * covers a lattice line at all: most faces cover none in most directions (a face is about
 * a cell across). The 13 directions share nine range tests, each computed once; a sum or
 * difference is exactly the exact pass's p_a − d·p_k up to the sign of a zero, which no
 * range test sees. LINES is constant, so the unrolled loop folds the indices away and the
 * face loop vectorises. */
static inline unsigned face_mask(const float *p0, const float *p1, const float *p2) {
    const int test[9] = {
        covers(p0[0], p1[0], p2[0]),          covers(p0[1], p1[1], p2[1]),
        covers(p0[2], p1[2], p2[2]),          covers_pair(p0, p1, p2, 0, 1, 1),
        covers_pair(p0, p1, p2, 0, 1, 0),     covers_pair(p0, p1, p2, 0, 2, 1),
        covers_pair(p0, p1, p2, 0, 2, 0),     covers_pair(p0, p1, p2, 1, 2, 1),
        covers_pair(p0, p1, p2, 1, 2, 0),
    };
    unsigned m = 0;
#pragma GCC unroll 13
    for (int li = 0; li < 13; li++) {
        const int *L = LINES[li];
        const int cu = test[projection(L[3], L[2], L[5])];
        const int cw = test[projection(L[4], L[2], L[6])];
        m |= (unsigned)(cu & cw) << li;
    }
    return m;
}

/* The links that line direction li cuts through face t (its vertices in grid units at
 * vg), in the order of lattice line then side. */
static int cut_face(int n, int li, const float *vg, int t, const int *faces, int b,
                    link_list *out) {
    const int *L = LINES[li];
    const int vel = L[0], opp = L[1], k = L[2], a = L[3], c = L[4];
    const float da = (float)L[5], dc = (float)L[6];
    const int i0 = faces[3 * t], i1 = faces[3 * t + 1], i2 = faces[3 * t + 2];
    const float *p0 = vg + 3 * i0, *p1 = vg + 3 * i1, *p2 = vg + 3 * i2;
    const float s0 = p0[k], s1 = p1[k], s2 = p2[k];
    const float u0 = p0[a] - da * s0, u1 = p1[a] - da * s1, u2 = p2[a] - da * s2;
    const float w0 = p0[c] - dc * s0, w1 = p1[c] - dc * s1, w2 = p2[c] - dc * s2;
    const float fulo = ceilf(lo3(u0, u1, u2)), fuhi = floorf(hi3(u0, u1, u2));
    const float fwlo = ceilf(lo3(w0, w1, w2)), fwhi = floorf(hi3(w0, w1, w2));
    /* the mask may pass a face whose coordinates are not finite; this is the test proper */
    if (!(fulo <= fuhi) || !(fwlo <= fwhi)) return 0;
    const int ulo = (int)fulo, uhi = (int)fuhi, wlo = (int)fwlo, whi = (int)fwhi;
    for (int uu = ulo; uu <= uhi; uu++) {
        for (int ww = wlo; ww <= whi; ww++) {
            const float pu = (float)uu, pw = (float)ww;
            const float e0 = oriented_edge(i1, u1, w1, i2, u2, w2, pu, pw);
            const float e1 = oriented_edge(i2, u2, w2, i0, u0, w0, pu, pw);
            const float e2 = oriented_edge(i0, u0, w0, i1, u1, w1, pu, pw);
            const float total = e0 + e1 + e2;
            /* one branch, not a chain of them: the point is outside in most tests */
            const int inside =
                ((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0));
            if (!(inside & (total != 0.0f))) continue;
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
    return 0;
}

int samara_cut_links(int n, int n_verts, const float *verts_body, const int *vert_batch,
                     const float *rot, const float *params, float *verts_grid, int n_faces,
                     const int *faces, const int *face_batch, int capacity, int *link_cell,
                     int *link_dir, float *link_q, int *n_links, int threads,
                     samara_cut_work *work) {
    const int nt = threads > 0 ? threads : omp_get_max_threads();
    if (reserve(work, n_faces > 0 ? (size_t)n_faces : 1, nt)) return 1;
    unsigned short *mask = work->mask;
    int *hits = work->hits, n_hits = 0, status = 0;
#pragma omp parallel num_threads(nt) reduction(| : status)
    {
#pragma omp for schedule(static)
        for (int v = 0; v < n_verts; v++) {
            const int b = vert_batch[v];
            const float *R = rot + 9 * b, *p = verts_body + 3 * v;
            for (int r = 0; r < 3; r++)
                verts_grid[3 * v + r] = params[12 * b + 9 + r] + R[3 * r] * p[0] +
                                        R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2];
        }
#pragma omp for schedule(static)
        for (int t = 0; t < n_faces; t++) {
            /* int offsets and copies: the form that gcc turns into vector gathers */
            const int i0 = 3 * faces[3 * t], i1 = 3 * faces[3 * t + 1];
            const int i2 = 3 * faces[3 * t + 2];
            const float p0[3] = {verts_grid[i0], verts_grid[i0 + 1], verts_grid[i0 + 2]};
            const float p1[3] = {verts_grid[i1], verts_grid[i1 + 1], verts_grid[i1 + 2]};
            const float p2[3] = {verts_grid[i2], verts_grid[i2 + 1], verts_grid[i2 + 2]};
            mask[t] = (unsigned short)face_mask(p0, p1, p2);
        }
#pragma omp single
        for (int t = 0; t < n_faces; t++) {
            hits[n_hits] = t; /* branch-free: a quarter to a third of them, in no pattern */
            n_hits += mask[t] != 0;
        }
        /* Each thread takes a run of consecutive hit faces into its own lists. Within a line
         * direction the runs are in face order, so concatenating the lists by direction,
         * then by thread, gives the order of (direction, face, lattice line, side) whatever
         * the thread count. */
        const int tid = omp_get_thread_num();
        const int from = (int)((long)n_hits * tid / nt);
        const int to = (int)((long)n_hits * (tid + 1) / nt);
        link_list *mine = work->parts[tid];
        for (int h = from; h < to && !status; h++) {
            const int t = hits[h];
            for (unsigned m = mask[t]; m; m &= m - 1) {
                const int li = __builtin_ctz(m);
                status |= cut_face(n, li, verts_grid, t, faces, face_batch[t], &mine[li]);
            }
        }
    }
    int total = 0;
    for (int li = 0; li < 13; li++)
        for (int tid = 0; tid < nt; tid++) {
            const link_list *l = &work->parts[tid][li];
            const int room = capacity > total ? capacity - total : 0;
            const int copy = l->count < room ? l->count : room;
            if (copy > 0) {
                memcpy(link_cell + 4 * total, l->cell, (size_t)copy * 4 * sizeof(int));
                memcpy(link_dir + total, l->dir, (size_t)copy * sizeof(int));
                memcpy(link_q + total, l->q, (size_t)copy * sizeof(float));
            }
            total += l->count;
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
