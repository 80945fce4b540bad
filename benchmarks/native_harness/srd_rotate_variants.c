/* SRD's rotation pass (engine/native/cell_sums.c, float32): soa (the engine's loop over (3, C) tables)
 * against aos (u and the axis packed 8 floats per cell, `pack`), timed by hand on one binning of a
 * periodic SRD fluid (L = 64, n0 = 10); results: benchmarks/results/native_extended_epyc_s26.md.
 * Build: gcc -O3 -fno-math-errno -ffp-contract=off -shared -fPIC srd_rotate_variants.c -o /tmp/librot.so */
#include <stdint.h>
__attribute__((target_clones("avx2","default")))
int64_t soa(int64_t M, const int64_t *cell, float *v0, float *v1, float *v2, const float *u, const float *n, int64_t C, double cs, double sn, double c1) {
    const float ca = (float)cs, sa = (float)sn, ka = (float)c1;
    for (int64_t i = 0; i < M; ++i) {
        const int64_t c = cell[i];
        const float u0 = u[c], u1 = u[C + c], u2 = u[2 * C + c], n0 = n[c], n1 = n[C + c], n2 = n[2 * C + c];
        const float w0 = v0[i] - u0, w1 = v1[i] - u1, w2 = v2[i] - u2;
        const float d = (n0 * w0 + n1 * w1 + n2 * w2) * ka;
        v0[i] = u0 + w0 * ca + (n1 * w2 - n2 * w1) * sa + n0 * d;
        v1[i] = u1 + w1 * ca + (n2 * w0 - n0 * w2) * sa + n1 * d;
        v2[i] = u2 + w2 * ca + (n0 * w1 - n1 * w0) * sa + n2 * d;
    }
    return 0;
}
__attribute__((target_clones("avx2","default")))
int64_t aos(int64_t M, const int64_t *restrict cell, float *restrict v0, float *restrict v1, float *restrict v2, const float *restrict t, int64_t C, double cs, double sn, double c1) {
    const float ca = (float)cs, sa = (float)sn, ka = (float)c1;
    for (int64_t i = 0; i < M; ++i) {
        const float *q = t + 8 * cell[i];
        const float u0 = q[0], u1 = q[1], u2 = q[2], n0 = q[3], n1 = q[4], n2 = q[5];
        const float w0 = v0[i] - u0, w1 = v1[i] - u1, w2 = v2[i] - u2;
        const float d = (n0 * w0 + n1 * w1 + n2 * w2) * ka;
        v0[i] = u0 + w0 * ca + (n1 * w2 - n2 * w1) * sa + n0 * d;
        v1[i] = u1 + w1 * ca + (n2 * w0 - n0 * w2) * sa + n1 * d;
        v2[i] = u2 + w2 * ca + (n0 * w1 - n1 * w0) * sa + n2 * d;
    }
    return 0;
}
/* pack the SoA tables into the AoS table */
int64_t pack(const float *u, const float *n, float *t, int64_t C) {
    for (int64_t c = 0; c < C; ++c) {
        float *q = t + 8 * c;
        q[0] = u[c]; q[1] = u[C + c]; q[2] = u[2 * C + c]; q[3] = n[c]; q[4] = n[C + c]; q[5] = n[2 * C + c];
    }
    return 0;
}
