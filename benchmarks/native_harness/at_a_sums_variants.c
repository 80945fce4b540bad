/* Variants of MPCD-AT+a's cell-sums pass (engine/native/cell_sums.c, float32) timed against each other
 * on one real binning by at_a_sums_variants.py: base (the engine's loop), rstr (restrict pointers),
 * runlen (sums kept in registers while the cell repeats), aos (a cell-major table of 16 per cell).
 * Build: gcc -O3 -fno-math-errno -ffp-contract=off -shared -fPIC at_a_sums_variants.c -o /tmp/libsums.so
 * Results: benchmarks/results/at_a_sums_variants_epyc_s26.md */
#include <stdint.h>
#define BODY_ADD(o, C) \
        o[0] += a0; o[C] += a1; o[2 * C] += a2; \
        o[3 * C] += a0 * a0; o[4 * C] += a1 * a1; o[5 * C] += a2 * a2; \
        o[6 * C] += a0 * a1; o[7 * C] += a0 * a2; o[8 * C] += a1 * a2; \
        o[9 * C] += w0; o[10 * C] += w1; o[11 * C] += w2; \
        o[12 * C] += a1 * w2 - a2 * w1; o[13 * C] += a2 * w0 - a0 * w2; o[14 * C] += a0 * w1 - a1 * w0;
__attribute__((target_clones("avx2","default")))
int64_t base(int64_t M, const int64_t *cell, const float *r0, const float *r1, const float *r2, const float *v0, const float *v1, const float *v2, const float *d0, const float *d1, const float *d2, float *out, int64_t C) {
    int64_t bad = 0;
    for (int64_t i = 0; i < M; ++i) {
        const int64_t c = cell[i];
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }
        const float a0 = r0[i], a1 = r1[i], a2 = r2[i];
        const float w0 = v0[i] - d0[i], w1 = v1[i] - d1[i], w2 = v2[i] - d2[i];
        float *o = out + c;
        BODY_ADD(o, C)
    }
    return bad ? -1 : 0;
}
__attribute__((target_clones("avx2","default")))
int64_t rstr(int64_t M, const int64_t *restrict cell, const float *restrict r0, const float *restrict r1, const float *restrict r2, const float *restrict v0, const float *restrict v1, const float *restrict v2, const float *restrict d0, const float *restrict d1, const float *restrict d2, float *restrict out, int64_t C) {
    int64_t bad = 0;
    for (int64_t i = 0; i < M; ++i) {
        const int64_t c = cell[i];
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }
        const float a0 = r0[i], a1 = r1[i], a2 = r2[i];
        const float w0 = v0[i] - d0[i], w1 = v1[i] - d1[i], w2 = v2[i] - d2[i];
        float *o = out + c;
        BODY_ADD(o, C)
    }
    return bad ? -1 : 0;
}
/* accumulate while the cell repeats */
__attribute__((target_clones("avx2","default")))
int64_t runlen(int64_t M, const int64_t *restrict cell, const float *restrict r0, const float *restrict r1, const float *restrict r2, const float *restrict v0, const float *restrict v1, const float *restrict v2, const float *restrict d0, const float *restrict d1, const float *restrict d2, float *restrict out, int64_t C) {
    int64_t bad = 0, cur = -1;
    float s[15] = {0};
    for (int64_t i = 0; i < M; ++i) {
        const int64_t c = cell[i];
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }
        if (c != cur) {
            if (cur >= 0) { float *o = out + cur; for (int k = 0; k < 15; ++k) { o[k * C] += s[k]; s[k] = 0; } }
            cur = c;
        }
        const float a0 = r0[i], a1 = r1[i], a2 = r2[i];
        const float w0 = v0[i] - d0[i], w1 = v1[i] - d1[i], w2 = v2[i] - d2[i];
        s[0] += a0; s[1] += a1; s[2] += a2; s[3] += a0 * a0; s[4] += a1 * a1; s[5] += a2 * a2;
        s[6] += a0 * a1; s[7] += a0 * a2; s[8] += a1 * a2; s[9] += w0; s[10] += w1; s[11] += w2;
        s[12] += a1 * w2 - a2 * w1; s[13] += a2 * w0 - a0 * w2; s[14] += a0 * w1 - a1 * w0;
    }
    if (cur >= 0) { float *o = out + cur; for (int k = 0; k < 15; ++k) o[k * C] += s[k]; }
    return bad ? -1 : 0;
}
/* cell-major table (15 per cell, contiguous) */
__attribute__((target_clones("avx2","default")))
int64_t aos(int64_t M, const int64_t *restrict cell, const float *restrict r0, const float *restrict r1, const float *restrict r2, const float *restrict v0, const float *restrict v1, const float *restrict v2, const float *restrict d0, const float *restrict d1, const float *restrict d2, float *restrict out, int64_t C) {
    int64_t bad = 0;
    for (int64_t i = 0; i < M; ++i) {
        const int64_t c = cell[i];
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }
        const float a0 = r0[i], a1 = r1[i], a2 = r2[i];
        const float w0 = v0[i] - d0[i], w1 = v1[i] - d1[i], w2 = v2[i] - d2[i];
        float *o = out + 16 * c;
        o[0] += a0; o[1] += a1; o[2] += a2; o[3] += a0 * a0; o[4] += a1 * a1; o[5] += a2 * a2;
        o[6] += a0 * a1; o[7] += a0 * a2; o[8] += a1 * a2; o[9] += w0; o[10] += w1; o[11] += w2;
        o[12] += a1 * w2 - a2 * w1; o[13] += a2 * w0 - a0 * w2; o[14] += a0 * w1 - a1 * w0;
    }
    return bad ? -1 : 0;
}
