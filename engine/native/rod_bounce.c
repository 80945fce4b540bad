/* The bounce-back of the fluid on the squirmer rods in one pass (engine.rods.coupling.
 * bounce_back_rods): for every fluid particle (or those of a subset) the rods listed for its unit
 * cell, its clearance from them, and for a particle inside one, the entry point on its straight
 * path of the last streaming step, the bounce-back with slip there (eq. (3.15), thesis L3225) and
 * the rest of the step streamed with the new velocity; the momentum and angular momentum given to
 * each rod are summed in double. The arithmetic follows the torch implementation operation by
 * operation (the same roundings of the same type), the order of the sums aside. */
#include <math.h>
#include <stdint.h>

#define DEFINE_ROD_BOUNCE(T, SUFFIX, SQRT, FLOOR, ROUND, FMOD, TANH, TINY)                                   \
static inline T min_image_##SUFFIX(T d, T L, T inv_L, int periodic) {                                   \
    return periodic ? d - L * ROUND(d * inv_L) : d;                                                        \
}                                                                                                          \
static inline T fold_##SUFFIX(T x, T L, int periodic) {                                                  \
    if (periodic) { T m = FMOD(x, L); if (m != 0 && ((L < 0) != (m < 0))) m += L; return m; }               \
    return x < 0 ? (T)0 : (x > L ? L : x);                                                                 \
}                                                                                                          \
int64_t mpcd_rod_bounce_##SUFFIX(                                                                          \
        T *x0, T *x1, T *x2, T *v0, T *v1, T *v2, int64_t n, const int64_t *subset, int64_t n_subset,       \
        const int64_t *count, const int64_t *start, const int64_t *rods, int64_t C0, int64_t C1, int64_t C2, \
        const T *pos, const T *ax, const T *vel, const T *omg,                                              \
        double L0, double L1, double L2, double m0, double m1, double m2, double spacing, double half_n,     \
        double n_max, double radius, const double *offsets, int64_t n_offsets,                              \
        double dt, double mass, double B1, double beta, double chi, double length,                          \
        int64_t *near_out, T *clear_out, double *dP, double *dL, int64_t *n_bounced) {                      \
    const T L[3] = {(T)L0, (T)L1, (T)L2};                                                                  \
    const T inv_L[3] = {(T)(1.0 / L0), (T)(1.0 / L1), (T)(1.0 / L2)};                                      \
    const int per[3] = {m0 != 0.0, m1 != 0.0, m2 != 0.0};                                                  \
    const T mL[3] = {(T)(m0 * L0), (T)(m1 * L1), (T)(m2 * L2)};                                            \
    const T inv_s = (T)(1.0 / (spacing > 1e-30 ? spacing : 1e-30));                                       \
    const T hn = (T)half_n, nm = (T)n_max, sp = (T)spacing, R = (T)radius, R2 = (T)(radius * radius);     \
    const T tdt = (T)dt, tm = (T)mass;                                                                     \
    const int n_sph = (int)n_max + 1;                                                                      \
    const T half_sl = (T)(0.5 * (n_sph - 1));                                                              \
    int64_t m = 0, nb = 0;                                                                                 \
    const int64_t total = subset ? n_subset : n;                                                           \
    for (int64_t q = 0; q < total; ++q) {                                                                  \
        const int64_t i = subset ? subset[q] : q;                                                          \
        if (i < 0 || i >= n) return -1;                                                                    \
        const T a[3] = {x0[i], x1[i], x2[i]};                                                              \
        if (!isfinite(a[0]) || !isfinite(a[1]) || !isfinite(a[2])) return -2;                              \
        T f0 = FLOOR(a[0]), f1 = FLOOR(a[1]), f2 = FLOOR(a[2]);                                            \
        f0 = f0 < 0 ? 0 : (f0 > (T)(C0 - 1) ? (T)(C0 - 1) : f0);                                           \
        f1 = f1 < 0 ? 0 : (f1 > (T)(C1 - 1) ? (T)(C1 - 1) : f1);                                           \
        f2 = f2 < 0 ? 0 : (f2 > (T)(C2 - 1) ? (T)(C2 - 1) : f2);                                           \
        const int64_t c = (int64_t)f0 + C0 * ((int64_t)f1 + C1 * (int64_t)f2);                             \
        const int64_t k = count[c];                                                                        \
        if (k == 0 && !subset) continue;                                                                   \
        T best = (T)INFINITY;                                                                              \
        int64_t in = -1;                                                                                   \
        for (int64_t j = 0; j < k; ++j) {                                                                  \
            const int64_t r = rods[start[c] + j];                                                          \
            T d[3];                                                                                        \
            for (int u = 0; u < 3; ++u) d[u] = a[u] - pos[3 * r + u], d[u] = d[u] - mL[u] * ROUND(d[u] * inv_L[u]); \
            const T *e = ax + 3 * r;                                                                       \
            const T s = d[0] * e[0] + d[1] * e[1] + d[2] * e[2];                                           \
            T kk = ROUND(s * inv_s + hn); kk = kk < 0 ? 0 : (kk > nm ? nm : kk);                           \
            const T sk = (kk - hn) * sp;                                                                   \
            const T r0 = d[0] - sk * e[0], r1 = d[1] - sk * e[1], r2 = d[2] - sk * e[2];                   \
            const T cc = SQRT(r0 * r0 + r1 * r1 + r2 * r2) - R;                                            \
            if (in < 0 && cc < 0) in = r;                                                                  \
            best = cc < best ? cc : best;                                                                  \
        }                                                                                                  \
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
                const int ok = disc >= 0 && t <= tdt && (t >= 0 || cq <= 0);                               \
                t = ok ? (t > 0 ? t : 0) : (T)INFINITY;                                                    \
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
    return m;                                                                                              \
}

DEFINE_ROD_BOUNCE(float, f32, sqrtf, floorf, nearbyintf, fmodf, tanhf, 1.17549435e-38f)
DEFINE_ROD_BOUNCE(double, f64, sqrt, floor, nearbyint, fmod, tanh, 2.2250738585072014e-308)
