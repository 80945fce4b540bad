/* MPCD-AT's and MPCD-AT+a's two passes over the particles (engine.fluid.at, eq. (3.3), thesis
 * L2790; engine.fluid.at_a, thesis L2797) in C: the per-cell sums (AT: the velocities less their
 * thermal draws; AT+a also the positions, their products and the angular momenta), and the new
 * velocities from the per-cell table. The same
 * arithmetic in the same type as the fused torch kernels, the sums in particle order: torch's
 * compiled index_add is an atomic add per particle and value (a compare-and-swap loop in float),
 * which here is a plain add (benchmarks/results/native_at_a_epyc_s25.md). */
#include <stdint.h>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(MPCD_NO_CLONES)
#define MPCD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MPCD_CLONES
#endif

#define DEFINE_AT_A(T, SUFFIX)                                                                             \
/* out: 15 rows of C (added to): r (3), r_i r_j (xx, yy, zz, xy, xz, yz), w = v - dv (3), r x w (3).  \
 * Returns 0, or -1 for a cell index outside [0, C) (nothing is added for that particle). */       \
MPCD_CLONES int64_t mpcd_at_a_sums_##SUFFIX(int64_t M, const int64_t *cell, const T *r0, const T *r1,    \
        const T *r2, const T *v0, const T *v1, const T *v2, const T *d0, const T *d1, const T *d2,         \
        T *out, int64_t C) {                                                                               \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        const T a0 = r0[i], a1 = r1[i], a2 = r2[i];                                                        \
        const T w0 = v0[i] - d0[i], w1 = v1[i] - d1[i], w2 = v2[i] - d2[i];                                \
        T *o = out + c;                                                                                    \
        o[0] += a0; o[C] += a1; o[2 * C] += a2;                                                            \
        o[3 * C] += a0 * a0; o[4 * C] += a1 * a1; o[5 * C] += a2 * a2;                                     \
        o[6 * C] += a0 * a1; o[7 * C] += a0 * a2; o[8 * C] += a1 * a2;                                     \
        o[9 * C] += w0; o[10 * C] += w1; o[11 * C] += w2;                                                  \
        o[12 * C] += a1 * w2 - a2 * w1; o[13 * C] += a2 * w0 - a0 * w2; o[14 * C] += a0 * w1 - a1 * w0;    \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* v <- dv + W + omega x (r - x_xi), g the per-cell rows [W (3), omega (3), x_xi (3)]. Returns 0,   \
 * or -1 for a cell index outside [0, C) (that particle unchanged). */                            \
MPCD_CLONES int64_t mpcd_at_a_finish_##SUFFIX(int64_t M, const int64_t *cell, T *v0, T *v1, T *v2,       \
        const T *d0, const T *d1, const T *d2, const T *r0, const T *r1, const T *r2,                      \
        const T *W0, const T *W1, const T *W2, const T *o0, const T *o1, const T *o2,                      \
        const T *x0, const T *x1, const T *x2, int64_t C) {                                                \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        const T c0 = r0[i] - x0[c], c1 = r1[i] - x1[c], c2 = r2[i] - x2[c];                                \
        const T p0 = o0[c], p1 = o1[c], p2 = o2[c];                                                        \
        v0[i] = d0[i] + W0[c] + (p1 * c2 - p2 * c1);                                                       \
        v1[i] = d1[i] + W1[c] + (p2 * c0 - p0 * c2);                                                       \
        v2[i] = d2[i] + W2[c] + (p0 * c1 - p1 * c0);                                                       \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}

#define DEFINE_AT(T, SUFFIX)                                                                               \
/* out: 3 rows of C (added to): w = v - dv. Returns 0, or -1 for a cell index outside [0, C). */    \
MPCD_CLONES int64_t mpcd_at_sums_##SUFFIX(int64_t M, const int64_t *cell, const T *v0, const T *v1,      \
        const T *v2, const T *d0, const T *d1, const T *d2, T *out, int64_t C) {                           \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        out[c] += v0[i] - d0[i]; out[C + c] += v1[i] - d1[i]; out[2 * C + c] += v2[i] - d2[i];             \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* v <- dv + mean[cell] (3 rows of C). Returns 0, or -1 for a cell index outside [0, C). */          \
MPCD_CLONES int64_t mpcd_at_finish_##SUFFIX(int64_t M, const int64_t *cell, T *v0, T *v1, T *v2,         \
        const T *d0, const T *d1, const T *d2, const T *mean, int64_t C) {                                 \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        v0[i] = d0[i] + mean[c]; v1[i] = d1[i] + mean[C + c]; v2[i] = d2[i] + mean[2 * C + c];             \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}

DEFINE_AT(float, f32)
DEFINE_AT(double, f64)
DEFINE_AT_A(float, f32)
DEFINE_AT_A(double, f64)
