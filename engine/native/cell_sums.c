/* The per-cell sums over the particles in C: the binning's count (and position sums, for the
 * rules that ask for them; engine.fluid.grid.count_cells), MPCD-AT's and MPCD-AT+a's two passes
 * (engine.fluid.at, eq. (3.3), thesis L2790; engine.fluid.at_a, thesis L2797: the per-cell sums
 * (AT: the velocities less their thermal draws; AT+a also the positions, their products and the
 * angular momenta), and the new velocities from the per-cell table), and the extended rule's
 * particle sums (engine.fluid.extended, paper I eqs. (2)-(9): the halves and normal velocities
 * with their sums, the colliding cells' 17 sums, the kinetic-energy restoration's 7), and SRD's
 * two passes (engine.fluid.srd, eq. (3.2): the cells' velocity sums, the rotation). The same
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

#define DEFINE_COUNT(T, SUFFIX)                                                                            \
/* counts (C, added to) += 1 per particle of its cell. Returns 0, or -1 for a cell outside [0, C). */  \
MPCD_CLONES int64_t mpcd_count_cells_##SUFFIX(int64_t M, const int64_t *cell, T *counts, int64_t C) {      \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        counts[c] += (T)1;                                                                                 \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* counts (C) += 1 and sr (3 rows of C) += r per particle of its cell (both added to). */            \
MPCD_CLONES int64_t mpcd_count_cells_sr_##SUFFIX(int64_t M, const int64_t *cell, const T *r0, const T *r1, \
        const T *r2, T *counts, T *sr, int64_t C) {                                                        \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        counts[c] += (T)1; sr[c] += r0[i]; sr[C + c] += r1[i]; sr[2 * C + c] += r2[i];                     \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}

#define DEFINE_EXTENDED(T, SUFFIX)                                                                         \
/* The extended rule's halves (kernels extended_sides and extended_side_sums in one pass): per        \
 * particle w_n = e . v and inA = 1 where e . r > e . x_xi (e, xcn: the cell's plane normal and       \
 * offset), and per cell out (3 rows of C, added to) += [inA, inA w_n, w_n]. */                     \
MPCD_CLONES int64_t mpcd_extended_sides_##SUFFIX(int64_t M, const int64_t *cell, const T *r0, const T *r1, \
        const T *r2, const T *v0, const T *v1, const T *v2, T *inA, T *wn, const T *e0, const T *e1,       \
        const T *e2, const T *xcn, T *out, int64_t C) {                                                    \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        const T n0 = e0[c], n1 = e1[c], n2 = e2[c];                                                        \
        const T p = n0 * r0[i] + n1 * r1[i] + n2 * r2[i];                                                  \
        const T a = p > xcn[c] ? (T)1 : (T)0;                                                              \
        const T w = n0 * v0[i] + n1 * v1[i] + n2 * v2[i];                                                  \
        inA[i] = a; wn[i] = w;                                                                             \
        out[c] += a; out[C + c] += a * w; out[2 * C + c] += w;                                             \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* The colliding cells' sums with the angular-momentum correction (kernel extended_sums, angular):   \
 * out (17 rows of K, added to) += [inA mb, mb, r (3), r_i r_j (xx, yy, zz, xy, xz, yz), inA r (3),   \
 * r (mb - w_n) (3)] per particle of slot cs. */                                                     \
MPCD_CLONES int64_t mpcd_extended_sums_##SUFFIX(int64_t m, const int64_t *cs, const T *ins, const T *wns,   \
        const T *mb, const T *s0, const T *s1, const T *s2, T *out, int64_t K) {                           \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < m; ++i) {                                                                      \
        const int64_t c = cs[i];                                                                           \
        if ((uint64_t)c >= (uint64_t)K) { bad = 1; continue; }                                             \
        const T a = ins[i], b = mb[i], q = b - wns[i], x = s0[i], y = s1[i], z = s2[i];                    \
        T *o = out + c;                                                                                    \
        o[0] += a * b; o[K] += b; o[2 * K] += x; o[3 * K] += y; o[4 * K] += z;                             \
        o[5 * K] += x * x; o[6 * K] += y * y; o[7 * K] += z * z; o[8 * K] += x * y; o[9 * K] += x * z;     \
        o[10 * K] += y * z; o[11 * K] += a * x; o[12 * K] += a * y; o[13 * K] += a * z;                    \
        o[14 * K] += x * q; o[15 * K] += y * q; o[16 * K] += z * q;                                        \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* The kinetic-energy restoration's sums (kernel extended_restore_sums): out (7 rows of K, added to)  \
 * += [r x v_old (3), v_old (3), |v'|^2] per particle idx[i] of slot cs[i] (v' = v at idx[i], of N). */\
MPCD_CLONES int64_t mpcd_extended_restore_sums_##SUFFIX(int64_t m, const int64_t *cs, const int64_t *idx,   \
        int64_t N, const T *v0, const T *v1, const T *v2, const T *s0, const T *s1, const T *s2,             \
        const T *b0, const T *b1, const T *b2, T *out, int64_t K) {                                        \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < m; ++i) {                                                                      \
        const int64_t c = cs[i], j = idx[i];                                                               \
        if ((uint64_t)c >= (uint64_t)K || (uint64_t)j >= (uint64_t)N) { bad = 1; continue; }               \
        const T x = s0[i], y = s1[i], z = s2[i], p = b0[i], q = b1[i], w = b2[i];                          \
        const T n0 = v0[j], n1 = v1[j], n2 = v2[j];                                                        \
        T *o = out + c;                                                                                    \
        o[0] += y * w - z * q; o[K] += z * p - x * w; o[2 * K] += x * q - y * p;                           \
        o[3 * K] += p; o[4 * K] += q; o[5 * K] += w; o[6 * K] += n0 * n0 + n1 * n1 + n2 * n2;              \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}

#define DEFINE_EXTENDED_SELECT(T, SUFFIX)                                                                  \
/* The particles of colliding cells (chi[cell] != 0), counted: returns their number, or -1 for a      \
 * cell outside [0, C). */                                                                          \
MPCD_CLONES int64_t mpcd_extended_count_##SUFFIX(int64_t M, const int64_t *cell, const uint8_t *chi,       \
        int64_t C) {                                                                                       \
    int64_t m = 0, bad = 0;                                                                                \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        m += chi[c] != 0;                                                                                  \
    }                                                                                                      \
    return bad ? -1 : m;                                                                                   \
}                                                                                                          \
/* ... and gathered, in particle order (torch.nonzero's, then kernel extended_gather): their index,  \
 * their cell's slot, half flag, w_n and r, into arrays of at least the counted length. Returns the   \
 * number written, or -1 for a cell outside [0, C). */                                               \
MPCD_CLONES int64_t mpcd_extended_select_##SUFFIX(int64_t M, const int64_t *cell, const uint8_t *chi,      \
        const int64_t *slot, const T *inA, const T *wn, const T *r0, const T *r1, const T *r2,             \
        int64_t *idx, int64_t *cs, T *ins, T *wns, T *s0, T *s1, T *s2, int64_t C) {                        \
    int64_t m = 0, bad = 0;                                                                                \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        if (!chi[c]) continue;                                                                             \
        idx[m] = i; cs[m] = slot[c]; ins[m] = inA[i]; wns[m] = wn[i];                                      \
        s0[m] = r0[i]; s1[m] = r1[i]; s2[m] = r2[i];                                                       \
        ++m;                                                                                               \
    }                                                                                                      \
    return bad ? -1 : m;                                                                                   \
}

#define DEFINE_SRD(T, SUFFIX)                                                                              \
/* SRD's cell sums of the velocities (kernel scatter_rows of engine.fluid.srd.collide_srd): out (3    \
 * rows of C, added to) += v. Returns 0, or -1 for a cell outside [0, C). */                          \
MPCD_CLONES int64_t mpcd_srd_sums_##SUFFIX(int64_t M, const int64_t *cell, const T *v0, const T *v1,        \
        const T *v2, T *out, int64_t C) {                                                                  \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        out[c] += v0[i]; out[C + c] += v1[i]; out[2 * C + c] += v2[i];                                     \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}                                                                                                          \
/* SRD, eq. (3.2) (kernel srd_rotate): v <- u + R(n, alpha)(v - u) by Rodrigues' formula, u and n     \
 * per-cell tables (3 rows of C each), cs = cos(alpha), sn = sin(alpha), c1 = 1 - cos(alpha). Returns \
 * 0, or -1 for a cell outside [0, C) (that particle unchanged). */                                   \
MPCD_CLONES int64_t mpcd_srd_rotate_##SUFFIX(int64_t M, const int64_t *cell, T *v0, T *v1, T *v2,           \
        const T *u, const T *n, int64_t C, double cs, double sn, double c1) {                              \
    const T ca = (T)cs, sa = (T)sn, ka = (T)c1;                                                            \
    int64_t bad = 0;                                                                                       \
    for (int64_t i = 0; i < M; ++i) {                                                                      \
        const int64_t c = cell[i];                                                                         \
        if ((uint64_t)c >= (uint64_t)C) { bad = 1; continue; }                                             \
        const T u0 = u[c], u1 = u[C + c], u2 = u[2 * C + c], n0 = n[c], n1 = n[C + c], n2 = n[2 * C + c];  \
        const T w0 = v0[i] - u0, w1 = v1[i] - u1, w2 = v2[i] - u2;                                         \
        const T d = (n0 * w0 + n1 * w1 + n2 * w2) * ka;                                                    \
        v0[i] = u0 + w0 * ca + (n1 * w2 - n2 * w1) * sa + n0 * d;                                          \
        v1[i] = u1 + w1 * ca + (n2 * w0 - n0 * w2) * sa + n1 * d;                                          \
        v2[i] = u2 + w2 * ca + (n0 * w1 - n1 * w0) * sa + n2 * d;                                          \
    }                                                                                                      \
    return bad ? -1 : 0;                                                                                   \
}

DEFINE_SRD(float, f32)
DEFINE_SRD(double, f64)
DEFINE_EXTENDED_SELECT(float, f32)
DEFINE_EXTENDED_SELECT(double, f64)
DEFINE_COUNT(float, f32)
DEFINE_COUNT(double, f64)
DEFINE_EXTENDED(float, f32)
DEFINE_EXTENDED(double, f64)
