/* Rows of the second-order moments between their storage type and float, shared by the
 * stream–collide (lbm.c) and the coupling of nested levels (levels.c). */
#ifndef SAMARA_SIM_CONVERT_H
#define SAMARA_SIM_CONVERT_H

#include <immintrin.h>

/* Rows of second-order moments between storage and float, scaled: d = s · scale. gcc 12
 * does not vectorise _Float16 conversions without AVX512-FP16, so those use AVX-512 or
 * AVX + F16C intrinsics (round to nearest even, as the C cast does). */
static inline void widen_f16(const _Float16 *s, float *d, int n, float scale) {
    int z = 0;
#if defined(__AVX512F__)
    const __m512 k = _mm512_set1_ps(scale);
    for (; z + 16 <= n; z += 16)
        _mm512_storeu_ps(
            d + z, _mm512_mul_ps(_mm512_cvtph_ps(_mm256_loadu_si256((const __m256i *)(s + z))), k));
#elif defined(__F16C__) && defined(__AVX__)
    const __m256 k = _mm256_set1_ps(scale);
    for (; z + 8 <= n; z += 8)
        _mm256_storeu_ps(
            d + z, _mm256_mul_ps(_mm256_cvtph_ps(_mm_loadu_si128((const __m128i *)(s + z))), k));
#endif
    for (; z < n; z++) d[z] = (float)s[z] * scale;
}

static inline void narrow_f16(const float *s, _Float16 *d, int n, float scale) {
    int z = 0;
#if defined(__AVX512F__)
    const __m512 k = _mm512_set1_ps(scale);
    for (; z + 16 <= n; z += 16)
        _mm256_storeu_si256((__m256i *)(d + z),
                            _mm512_cvtps_ph(_mm512_mul_ps(_mm512_loadu_ps(s + z), k),
                                            _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
#elif defined(__F16C__) && defined(__AVX__)
    const __m256 k = _mm256_set1_ps(scale);
    for (; z + 8 <= n; z += 8)
        _mm_storeu_si128((__m128i *)(d + z),
                         _mm256_cvtps_ph(_mm256_mul_ps(_mm256_loadu_ps(s + z), k),
                                         _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
#endif
    for (; z < n; z++) d[z] = (_Float16)(s[z] * scale);
}

/* float storage: both directions are the same scaled copy */
static inline void scale_f32(const float *s, float *d, int n, float scale) {
    for (int z = 0; z < n; z++) d[z] = s[z] * scale;
}
#define widen_f32 scale_f32
#define narrow_f32 scale_f32

#endif
