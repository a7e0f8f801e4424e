/* Entry points of the CPU simulation kernels (lbm.c, cut.c); each returns 0 on success. */
#ifndef SAMARA_SIM_KERNELS_H
#define SAMARA_SIM_KERNELS_H

#include <stddef.h>

int samara_lbm_velocity(int i, int *out);
int samara_lbm_health(int nb, int cells, const float *m32, double *out);
int samara_lbm_stream_f16(int nb, int n, const float *src32, const _Float16 *src16, float *dst32,
                          _Float16 *dst16, const float *params, float tau, float smag,
                          int positivity, float p_scale, int periodic, int threads);
int samara_lbm_stream_f32(int nb, int n, const float *src32, const float *src16, float *dst32,
                          float *dst16, const float *params, float tau, float smag,
                          int positivity, float p_scale, int periodic, int threads);
int samara_lbm_walls_f16(int nb, int n, const float *src32, const _Float16 *src16, float *dst32,
                         _Float16 *dst16, const float *params, int n_slots, const int *slot_cell,
                         const int *slot_mask, const float *slot_q, int wall_rule, float tau,
                         float smag, int positivity, float p_scale, int periodic, int threads,
                         double *wall_load);
int samara_lbm_walls_f32(int nb, int n, const float *src32, const float *src16, float *dst32,
                         float *dst16, const float *params, int n_slots, const int *slot_cell,
                         const int *slot_mask, const float *slot_q, int wall_rule, float tau,
                         float smag, int positivity, float p_scale, int periodic, int threads,
                         double *wall_load);

/* The cut-link kernel's buffers, kept from call to call (samara_cut_work_new/free). */
typedef struct samara_cut_work samara_cut_work;

samara_cut_work *samara_cut_work_new(void);
void samara_cut_work_free(samara_cut_work *work);
int samara_cut_line(int li, int *out);
int samara_cut_links(int n, int n_verts, const float *verts_body, const int *vert_batch,
                     const float *rot, const float *params, float *verts_grid, int n_faces,
                     const int *faces, const int *face_batch, int capacity, int *link_cell,
                     int *link_dir, float *link_q, int *n_links, int threads,
                     samara_cut_work *work);
int samara_cut_slots(int n, int n_links, const int *link_cell, const int *link_dir,
                     const float *link_q, int *slot, int prev_slots, int capacity,
                     int *slot_cell, int *slot_mask, float *slot_q, int *n_slots);

#endif
