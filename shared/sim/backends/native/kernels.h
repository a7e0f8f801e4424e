/* Entry points of the CPU simulation kernels (lbm.c, cut.c); each returns 0 on success. */
#ifndef SAMARA_SIM_KERNELS_H
#define SAMARA_SIM_KERNELS_H

#include <stddef.h>

int samara_lbm_velocity(int i, int *out);
int samara_lbm_health(int nb, int cells, const float *m32, double *out);
int samara_lbm_stream_f16(int nb, int n, const float *src32, const _Float16 *src16, float *dst32,
                          _Float16 *dst16, const float *params, float tau, float smag,
                          int positivity, float p_scale, int periodic, int border,
                          int threads);
int samara_lbm_stream_f32(int nb, int n, const float *src32, const float *src16, float *dst32,
                          float *dst16, const float *params, float tau, float smag,
                          int positivity, float p_scale, int periodic, int border,
                          int threads);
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

/* The coupling of nested levels (levels.c). */
int samara_level_ghosts_f16(int nb, int nc, const float *a32, const _Float16 *a16,
                            const float *b32, const _Float16 *b16, float theta, float theta_p,
                            int nf, int lo,
                            float *f32, _Float16 *f16, float ratio, const float *shift,
                            float p_scale, float strain, int every, int threads);
int samara_level_ghosts_f32(int nb, int nc, const float *a32, const float *a16,
                            const float *b32, const float *b16, float theta, float theta_p,
                            int nf, int lo,
                            float *f32, float *f16, float ratio, const float *shift,
                            float p_scale, float strain, int every, int threads);
int samara_level_restrict_f16(int nb, int nc, float *c32, _Float16 *c16, int nf, int lo,
                              const float *f32, const _Float16 *f16, const float *g32,
                              const _Float16 *g16, float p_mix, float ratio,
                              const float *shift, float p_scale, int order, int stress,
                              int threads);
int samara_level_restrict_f32(int nb, int nc, float *c32, float *c16, int nf, int lo,
                              const float *f32, const float *f16, const float *g32,
                              const float *g16, float p_mix, float ratio,
                              const float *shift, float p_scale, int order, int stress,
                              int threads);

int samara_level_flux_f16(int nb, int n, const float *s32, const _Float16 *s16, int side, int lo,
                          int k, float weight, float p_scale, double *flux, int threads);
int samara_level_flux_f32(int nb, int n, const float *s32, const float *s16, int side, int lo,
                          int k, float weight, float p_scale, double *flux, int threads);
int samara_level_reflux(int nb, int nc, float *c32, int lo, int k, const double *corr,
                        double *applied, int threads);
int samara_level_flux_sum(int nb, int k, double *flux, double *sum);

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
