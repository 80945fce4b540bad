/* The bounce-back of the fluid on the squirmer rods in one pass (engine.rods.coupling.
 * bounce_back_rods): for every fluid particle (or those of a subset) the rods listed for its unit
 * cell, its clearance from them, and for a particle inside one, the entry point on its straight
 * path of the last streaming step, the bounce-back with slip there (eq. (3.15), thesis L3225) and
 * the rest of the step streamed with the new velocity; the momentum and angular momentum given to
 * each rod are summed in double. The arithmetic follows the torch implementation operation by
 * operation (the same roundings of the same type, no fused multiply-adds: setup.py builds with
 * -ffp-contract=off), the order of the rods' sums aside.
 *
 * Speed (benchmarks/results/native_bounce_epyc_s25.md): the search loop has no early exits (a
 * non-finite position is counted and reported after the pass), the cell index is clamped in
 * integers, and the subset and whole-fluid loops are separate instantiations. On x86-64 the pass
 * is built twice, for AVX2 and for the baseline ISA, and the loader picks one (GCC/Clang
 * target_clones): the baseline ISA has no instruction for nearbyint and floor, which are then
 * library calls (a third of the pass). */
#include <math.h>
#include <stdint.h>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(MPCD_NO_CLONES)
#define MPCD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MPCD_CLONES
#endif
#if defined(__GNUC__) || defined(__clang__)
#define MPCD_INLINE static inline __attribute__((always_inline))
#else
#define MPCD_INLINE static inline
#endif

/* The bounce pass's parameters, once for its body and its exported entry (the wrapper's argtypes:
 * engine/native/__init__.py) */
#define ROD_BOUNCE_PARAMS(T)                                                                                \
        T *x0, T *x1, T *x2, T *v0, T *v1, T *v2, int64_t n, const int64_t *subset, int64_t n_subset,       \
        const int64_t *count, const int64_t *start, const int64_t *rods, int64_t C0, int64_t C1, int64_t C2, \
        const T *pos, const T *ax, const T *vel, const T *omg,                                              \
        double L0, double L1, double L2, double m0, double m1, double m2, double spacing, double half_n,     \
        double n_max, double radius, const double *offsets, int64_t n_offsets,                              \
        double dt, double mass, double B1, double beta, double chi, double length,                          \
        int64_t *near_out, T *clear_out, double *dP, double *dL, int64_t *n_bounced
#define ROD_BOUNCE_ARGS                                                                                     \
        x0, x1, x2, v0, v1, v2, n, subset, n_subset, count, start, rods, C0, C1, C2, pos, ax, vel, omg,     \
        L0, L1, L2, m0, m1, m2, spacing, half_n, n_max, radius, offsets, n_offsets, dt, mass, B1, beta, chi, \
        length, near_out, clear_out, dP, dL, n_bounced

#define DEFINE_ROD_BOUNCE(T, SUFFIX, SQRT, FLOOR, ROUND, FMOD, TANH, TINY)                                   \
MPCD_INLINE T min_image_##SUFFIX(T d, T L, T inv_L, int periodic) {                                      \
    return periodic ? d - L * ROUND(d * inv_L) : d;                                                        \
}                                                                                                          \
MPCD_INLINE T fold_##SUFFIX(T x, T L, int periodic) {      /* torch.remainder, or the slit's clamp */    \
    if (periodic) { T m = FMOD(x, L); if (m != 0 && ((L < 0) != (m < 0))) m += L; return m; }               \
    return x < 0 ? (T)0 : (x > L ? L : x);                                                                 \
}                                                                                                          \
/* The first of the k rods `listed` that contains the point a (or -1), and the point's least     \
 * clearance from them (|a - c| - R, c the sphere centre nearest along the axis; minimum image     \
 * where mL != 0): kernels.rod_clearance and rod_inside_csr in one loop. sqrt and the subtraction \
 * of R are monotonic in IEEE arithmetic, so the least clearance is that of the least squared     \
 * distance, and only a candidate whose squared distance is within a part in 10^4 of R^2 needs its  \
 * clearance for the inside test (the same comparisons as torch's, one root per point). */         \
MPCD_INLINE int64_t first_rod_##SUFFIX(const T a[3], const int64_t *listed, int64_t k, const T *pos,     \
        const T *ax, const T mL[3], const T inv_L[3], T inv_s, T hn, T nm, T sp, T R, T *best_out) {       \
    T best2 = (T)INFINITY;                                                                                 \
    const T near2 = R * R * (T)1.0001;                                                                     \
    const int p0 = mL[0] != 0, p1 = mL[1] != 0, p2 = mL[2] != 0;                                           \
    int64_t in = -1;                                                                                       \
    for (int64_t j = 0; j < k; ++j) {                                                                      \
        const int64_t r = listed[j];                                                                       \
        const T *P = pos + 3 * r, *e = ax + 3 * r;                                                         \
        T d0 = a[0] - P[0], d1 = a[1] - P[1], d2 = a[2] - P[2];                                            \
        if (p0) d0 = d0 - mL[0] * ROUND(d0 * inv_L[0]);                                                    \
        if (p1) d1 = d1 - mL[1] * ROUND(d1 * inv_L[1]);                                                    \
        if (p2) d2 = d2 - mL[2] * ROUND(d2 * inv_L[2]);                                                    \
        const T e0 = e[0], e1 = e[1], e2 = e[2];                                                           \
        const T s = d0 * e0 + d1 * e1 + d2 * e2;                                                           \
        T kk = ROUND(s * inv_s + hn); kk = kk < 0 ? 0 : (kk > nm ? nm : kk);                               \
        const T sk = (kk - hn) * sp;                                                                       \
        const T r0 = d0 - sk * e0, r1 = d1 - sk * e1, r2 = d2 - sk * e2;                                   \
        const T q = r0 * r0 + r1 * r1 + r2 * r2;                                                           \
        if (in < 0 && q < near2 && SQRT(q) - R < 0) in = r;                                                \
        best2 = q < best2 ? q : best2;                                                                     \
    }                                                                                                      \
    *best_out = SQRT(best2) - R;                                                                           \
    return in;                                                                                             \
}                                                                                                          \
/* The unit cell of point a (clamped into the grid; 0 for a non-finite point, *ok = 0 then: a NaN  \
 * or Inf coordinate makes the sum's difference NaN) */                                            \
MPCD_INLINE int64_t unit_cell_##SUFFIX(const T a[3], int64_t C0, int64_t C1, int64_t C2, int *ok) {      \
    const T sum = a[0] + a[1] + a[2];                                                                      \
    *ok = (sum - sum) == 0;                                                                                \
    int64_t f0 = (int64_t)FLOOR(*ok ? a[0] : 0), f1 = (int64_t)FLOOR(*ok ? a[1] : 0);                      \
    int64_t f2 = (int64_t)FLOOR(*ok ? a[2] : 0);                                                           \
    f0 = f0 < 0 ? 0 : (f0 > C0 - 1 ? C0 - 1 : f0);                                                         \
    f1 = f1 < 0 ? 0 : (f1 > C1 - 1 ? C1 - 1 : f1);                                                         \
    f2 = f2 < 0 ? 0 : (f2 > C2 - 1 ? C2 - 1 : f2);                                                         \
    return f0 + C0 * (f1 + C1 * f2);                                                                       \
}                                                                                                          \
MPCD_INLINE int64_t rod_bounce_body_##SUFFIX(const int use_subset, ROD_BOUNCE_PARAMS(T)) {                \
    const T L[3] = {(T)L0, (T)L1, (T)L2};                                                                  \
    const T inv_L[3] = {(T)(1.0 / L0), (T)(1.0 / L1), (T)(1.0 / L2)};                                      \
    const int per[3] = {m0 != 0.0, m1 != 0.0, m2 != 0.0};                                                  \
    const T mL[3] = {(T)(m0 * L0), (T)(m1 * L1), (T)(m2 * L2)};                                            \
    const T inv_s = (T)(1.0 / (spacing > 1e-30 ? spacing : 1e-30));                                       \
    const T hn = (T)half_n, nm = (T)n_max, sp = (T)spacing, R = (T)radius, R2 = (T)(radius * radius);     \
    const T tdt = (T)dt, tm = (T)mass;                                                                     \
    const int n_sph = (int)n_max + 1;                                                                      \
    const T half_sl = (T)(0.5 * (n_sph - 1));                                                              \
    int64_t m = 0, nb = 0, bad = 0;                                                                        \
    const int64_t total = use_subset ? n_subset : n;                                                       \
    for (int64_t q = 0; q < total; ++q) {                                                                  \
        const int64_t i = use_subset ? subset[q] : q;                                                      \
        const T a[3] = {x0[i], x1[i], x2[i]};                                                              \
        int ok;                                                                                            \
        const int64_t c = unit_cell_##SUFFIX(a, C0, C1, C2, &ok);                                          \
        bad += !ok;                                                                                        \
        const int64_t k = count[c];                                                                        \
        if (k == 0 && !use_subset) continue;                                                               \
        T best;                                                                                            \
        const int64_t in = first_rod_##SUFFIX(a, rods + start[c], k, pos, ax, mL, inv_L, inv_s, hn, nm, sp, R, &best); \
        near_out[m] = i;                                                                                   \
        if (in >= 0) {                                                                                     \
            const int64_t r = in;                                                                          \
            const T *e = ax + 3 * r, *P = pos + 3 * r;                                                     \
            const T vp[3] = {v0[i], v1[i], v2[i]};                                                         \
            T xo[3], d0[3];                                                                                \
            for (int u = 0; u < 3; ++u) {                                                                  \
                xo[u] = a[u] - vp[u] * tdt;                                                                \
                d0[u] = min_image_##SUFFIX(xo[u] - P[u], L[u], inv_L[u], per[u]);                          \
            }                                                                                              \
            T aa = vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2];                                          \
            if (aa < (T)1e-30) aa = (T)1e-30;                                                              \
            T tmin = (T)INFINITY;                                                                          \
            for (int64_t o = 0; o < n_offsets; ++o) {                                                      \
                const T off = (T)offsets[o];                                                               \
                const T rl0 = d0[0] - off * e[0], rl1 = d0[1] - off * e[1], rl2 = d0[2] - off * e[2];      \
                const T b = rl0 * vp[0] + rl1 * vp[1] + rl2 * vp[2];                                       \
                const T cq = rl0 * rl0 + rl1 * rl1 + rl2 * rl2 - R2;                                       \
                const T disc = b * b - aa * cq;                                                            \
                T t = (-b - SQRT(disc > 0 ? disc : 0)) / aa;                                               \
                const int hit = disc >= 0 && t <= tdt && (t >= 0 || cq <= 0);                              \
                t = hit ? (t > 0 ? t : 0) : (T)INFINITY;                                                   \
                tmin = t < tmin ? t : tmin;                                                                \
            }                                                                                              \
            T t = isfinite(tmin) ? tmin : 0;                                                               \
            t = t < 0 ? 0 : (t > tdt ? tdt : t);                                                           \
            T xc[3], dd[3];                                                                                \
            for (int u = 0; u < 3; ++u) {                                                                  \
                xc[u] = xo[u] + vp[u] * t;                                                                 \
                dd[u] = min_image_##SUFFIX(xc[u] - P[u], L[u], inv_L[u], per[u]);                          \
            }                                                                                              \
            /* the slip of the sphere whose centre is nearest (squirmer.rod_surface_slip_rows) */          \
            const T s = dd[0] * e[0] + dd[1] * e[1] + dd[2] * e[2];                                        \
            T kk = (n_sph == 1 || spacing == 0.0) ? 0 : ROUND(s / sp + half_sl);                           \
            kk = kk < 0 ? 0 : (kk > (T)(n_sph - 1) ? (T)(n_sph - 1) : kk);                                 \
            const T sk = (kk - half_sl) * sp;                                                              \
            T rel[3] = {dd[0] - sk * e[0], dd[1] - sk * e[1], dd[2] - sk * e[2]};                          \
            T nr = SQRT(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]);                              \
            const T inv = (T)1 / (nr > TINY ? nr : TINY);                                                  \
            const T env = chi != 0.0 ? (T)1 + (T)chi * TANH((T)10 * s / (T)length) : (T)1;                 \
            for (int u = 0; u < 3; ++u) rel[u] = rel[u] * inv;                                             \
            const T cth = rel[0] * e[0] + rel[1] * e[1] + rel[2] * e[2];                                   \
            const T amp = (T)B1 * ((T)1 + (T)beta * cth) * env;                                            \
            const T *w = omg + 3 * r, *V = vel + 3 * r;                                                    \
            const T rig[3] = {w[1] * dd[2] - w[2] * dd[1], w[2] * dd[0] - w[0] * dd[2],                    \
                              w[0] * dd[1] - w[1] * dd[0]};                                                \
            T vn[3], imp[3];                                                                               \
            for (int u = 0; u < 3; ++u) {                                                                  \
                vn[u] = (T)2 * (V[u] + rig[u] + amp * (cth * rel[u] - e[u])) - vp[u];                      \
                imp[u] = tm * (vp[u] - vn[u]);                                                             \
                dP[3 * r + u] += (double)imp[u];                                                           \
            }                                                                                              \
            dL[3 * r] += (double)(dd[1] * imp[2] - dd[2] * imp[1]);                                        \
            dL[3 * r + 1] += (double)(dd[2] * imp[0] - dd[0] * imp[2]);                                    \
            dL[3 * r + 2] += (double)(dd[0] * imp[1] - dd[1] * imp[0]);                                    \
            T xn[3];                                                                                       \
            for (int u = 0; u < 3; ++u) xn[u] = fold_##SUFFIX(xc[u] + vn[u] * (tdt - t), L[u], per[u]);    \
            x0[i] = xn[0]; x1[i] = xn[1]; x2[i] = xn[2];                                                   \
            v0[i] = vn[0]; v1[i] = vn[1]; v2[i] = vn[2];                                                   \
            best = 0;                                                                                      \
            ++nb;                                                                                          \
        }                                                                                                  \
        clear_out[m] = best;                                                                               \
        ++m;                                                                                               \
    }                                                                                                      \
    *n_bounced = nb;                                                                                       \
    return bad ? -2 : m;                                                                                   \
}                                                                                                          \
/* Returns the number of particles tested (written to near_out, clear_out), -1 for a subset index   \
 * outside [0, n), -2 for a non-finite position (the particles then unchanged only where no rod    \
 * was entered). */                                                                                \
MPCD_CLONES int64_t mpcd_rod_bounce_##SUFFIX(ROD_BOUNCE_PARAMS(T)) {                                      \
    if (subset) {                                                                                          \
        for (int64_t q = 0; q < n_subset; ++q) if (subset[q] < 0 || subset[q] >= n) return -1;             \
        return rod_bounce_body_##SUFFIX(1, ROD_BOUNCE_ARGS);                                               \
    }                                                                                                      \
    return rod_bounce_body_##SUFFIX(0, ROD_BOUNCE_ARGS);                                                   \
}                                                                                                          \
/* The particles (all, or those of a subset) inside a rod, and their rod (the first listed),      \
 * for repair_overlaps: returns their number, -1 for a subset index outside [0, n), -2 for a       \
 * non-finite position. */                                                                         \
MPCD_CLONES int64_t mpcd_rods_containing_##SUFFIX(                                                         \
        const T *x0, const T *x1, const T *x2, int64_t n, const int64_t *subset, int64_t n_subset,         \
        const int64_t *count, const int64_t *start, const int64_t *rods, int64_t C0, int64_t C1, int64_t C2, \
        const T *pos, const T *ax, double L0, double L1, double L2, double m0, double m1, double m2,        \
        double spacing, double half_n, double n_max, double radius, int64_t *idx_out, int64_t *rod_out) {   \
    const T inv_L[3] = {(T)(1.0 / L0), (T)(1.0 / L1), (T)(1.0 / L2)};                                      \
    const T mL[3] = {(T)(m0 * L0), (T)(m1 * L1), (T)(m2 * L2)};                                            \
    const T inv_s = (T)(1.0 / (spacing > 1e-30 ? spacing : 1e-30));                                       \
    const T hn = (T)half_n, nm = (T)n_max, sp = (T)spacing, R = (T)radius;                                 \
    const int64_t total = subset ? n_subset : n;                                                           \
    if (subset) for (int64_t q = 0; q < n_subset; ++q) if (subset[q] < 0 || subset[q] >= n) return -1;     \
    int64_t m = 0, bad = 0;                                                                                \
    for (int64_t q = 0; q < total; ++q) {                                                                  \
        const int64_t i = subset ? subset[q] : q;                                                          \
        const T a[3] = {x0[i], x1[i], x2[i]};                                                              \
        int ok;                                                                                            \
        const int64_t c = unit_cell_##SUFFIX(a, C0, C1, C2, &ok);                                          \
        bad += !ok;                                                                                        \
        const int64_t k = count[c];                                                                        \
        if (k == 0) continue;                                                                              \
        T best;                                                                                            \
        const int64_t in = first_rod_##SUFFIX(a, rods + start[c], k, pos, ax, mL, inv_L, inv_s, hn, nm, sp, R, &best); \
        if (in >= 0) { idx_out[m] = i; rod_out[m] = in; ++m; }                                             \
    }                                                                                                      \
    return bad ? -2 : m;                                                                                   \
}

DEFINE_ROD_BOUNCE(float, f32, sqrtf, floorf, nearbyintf, fmodf, tanhf, 1.17549435e-38f)
DEFINE_ROD_BOUNCE(double, f64, sqrt, floor, nearbyint, fmod, tanh, 2.2250738585072014e-308)
