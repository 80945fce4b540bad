/* The rods' MD substeps of one MPCD step in C (engine.rods.md.FusedRodMD; the torch form is
 * md_substep there): K kick-drift(exact free rotation)-kick substeps, eqs. (3.20)-(3.23), thesis
 * L3410-L3452, with the WCA force between spheres of different rods over the Verlet list's
 * pairs, eq. (3.17), thesis L3290, the slit walls' WCA term, forces and torques of eq. (3.18),
 * and the midplane constraint (paper II, thesis L8100). The rod state is of the run's type T
 * (float or double); sphere centres, pair terms and the rods' force sums are double, as the
 * torch form's accumulation type. The same formulas in the same order of operations as the torch
 * form (no fused multiply-adds: setup.py builds with -ffp-contract=off); the sums run in pair and
 * sphere order, so results equal the torch form's to the rounding of the sums.
 *
 * Why (benchmarks/results/native_md_epyc_s26.md): the compiled torch substep is a dozen small
 * loops over a few thousand spheres and pairs, each with its own call and scatter; here a substep
 * is one pass over the pairs and one over the spheres, on data that stays in the L1/L2 cache. */
#include <math.h>
#include <stdint.h>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(MPCD_NO_CLONES)
#define MPCD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MPCD_CLONES
#endif

/* the minimum image of a separation along a periodic direction (torch.round: half to even) */
static inline double md_min_image(double d, double L, double inv_L, int periodic) {
    return periodic ? d - L * nearbyint(d * inv_L) : d;
}

#define DEFINE_ROD_MD(T, SUFFIX, SQRT, COS, SIN)                                                        \
/* R rods of n spheres (axial offsets off[n]); pos, ax, P, Lm, F, Tq: (R, 3) row-major, updated in     \
 * place (F, Tq: the forces at the substep's start on entry, at the end on return); pairs pi, pj      \
 * (n_pairs sphere indices r n + c, i < j); x_ref (S, 3) the list's reference centres; work: 6 S      \
 * doubles; out: [energy of the last substep, its least squared pair distance (INFINITY without a     \
 * contact), the largest squared sphere displacement from x_ref over the substeps]. Returns 0, or -1  \
 * for a pair index outside [0, S) (nothing integrated). */                                          \
MPCD_CLONES int64_t mpcd_rod_md_##SUFFIX(int64_t R, int64_t n, T *pos, T *ax, T *P, T *Lm, T *F, T *Tq, \
        const double *off, const int64_t *pi, const int64_t *pj, int64_t n_pairs, const double *x_ref,      \
        int64_t K, double h, double mass, double I_perp, double eps, double radius, double B0,              \
        double B1, double B2, int64_t periodic0, int64_t periodic1, int64_t periodic2, int64_t walls,       \
        int64_t constraint, double *work, double *out) {                                                   \
    const int64_t S = R * n;                                                                               \
    for (int64_t p = 0; p < n_pairs; ++p)                                                                  \
        if (pi[p] < 0 || pi[p] >= S || pj[p] < 0 || pj[p] >= S) return -1;                                \
    const double box[3] = {B0, B1, B2}, inv_box[3] = {1.0 / B0, 1.0 / B1, 1.0 / B2};                     \
    const int per[3] = {periodic0 != 0, periodic1 != 0, periodic2 != 0};                                 \
    const double rc = 2.0 * radius, rc2 = rc * rc;                                                         \
    const double sigma = rc / pow(2.0, 1.0 / 6.0), sig2 = sigma * sigma;      /* thesis L3305 */          \
    const double sw = radius / pow(2.0, 1.0 / 6.0), sw2 = sw * sw;            /* wall contact at h = R */ \
    const T kick = (T)(0.5 * h), drift = (T)(h / mass), turn = (T)(h / I_perp);                            \
    double *x[3] = {work, work + S, work + 2 * S}, *fs[3] = {work + 3 * S, work + 4 * S, work + 5 * S};   \
    double energy = 0.0, r2min = INFINITY, disp2 = 0.0;                                                    \
    for (int64_t k = 0; k < K; ++k) {                                                                      \
        for (int64_t r = 0; r < R; ++r) {                                                                  \
            T *p = P + 3 * r, *l = Lm + 3 * r, *f = F + 3 * r, *t = Tq + 3 * r, *q = pos + 3 * r, *e = ax + 3 * r; \
            for (int u = 0; u < 3; ++u) {                                                                  \
                p[u] = p[u] + kick * f[u];                                /* eq. (3.20) */                 \
                l[u] = l[u] + kick * t[u];                                                                 \
                q[u] = q[u] + drift * p[u];                               /* eq. (3.21) */                 \
            }                                                                                              \
            /* eq. (3.22): e rotated about L by |L| h / I_perp (Rodrigues, rigid_body.rotate_about) */     \
            const T nl = SQRT(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);                                     \
            const T ang = nl * turn, dn = nl > 0 ? nl : (T)1;                                              \
            const T k0 = l[0] / dn, k1 = l[1] / dn, k2 = l[2] / dn;                                        \
            const T c = COS(ang), s = SIN(ang), kv = k0 * e[0] + k1 * e[1] + k2 * e[2];                    \
            const T c1 = (T)1 - c;                                                                         \
            T w0 = e[0] * c + (k1 * e[2] - k2 * e[1]) * s + k0 * kv * c1;                                  \
            T w1 = e[1] * c + (k2 * e[0] - k0 * e[2]) * s + k1 * kv * c1;                                  \
            T w2 = e[2] * c + (k0 * e[1] - k1 * e[0]) * s + k2 * kv * c1;                                  \
            const T nw = SQRT(w0 * w0 + w1 * w1 + w2 * w2);                                                \
            e[0] = w0 / nw; e[1] = w1 / nw; e[2] = w2 / nw;                                                \
            for (int64_t cc = 0; cc < n; ++cc) {                              /* sphere centres, eq. (3.18) */ \
                const int64_t sph = r * n + cc;                                                            \
                for (int u = 0; u < 3; ++u) { x[u][sph] = (double)q[u] + off[cc] * (double)e[u]; fs[u][sph] = 0.0; } \
            }                                                                                              \
        }                                                                                                  \
        energy = 0.0; r2min = INFINITY;                                                                    \
        for (int64_t pp = 0; pp < n_pairs; ++pp) {                    /* WCA, eq. (3.17) */               \
            const int64_t i = pi[pp], j = pj[pp];                                                          \
            double d[3];                                                                                   \
            for (int u = 0; u < 3; ++u) d[u] = md_min_image(x[u][i] - x[u][j], box[u], inv_box[u], per[u]); \
            const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];                                     \
            if (!(r2 < rc2)) continue;                                                                     \
            const double s2 = sig2 / r2, s6 = s2 * s2 * s2, s12 = s6 * s6;                                 \
            energy += 4.0 * eps * (s12 - s6) + eps;                                                        \
            const double fm = 24.0 * eps * (2.0 * s12 - s6) / r2;         /* -V'(r)/r */                   \
            for (int u = 0; u < 3; ++u) { const double fd = fm * d[u]; fs[u][i] += fd; fs[u][j] -= fd; }    \
            r2min = r2 < r2min ? r2 : r2min;                                                               \
        }                                                                                                  \
        for (int64_t sph = 0; sph < S; ++sph) {                                                            \
            if (walls) {                                                  /* the walls' WCA term */        \
                const double z = x[2][sph], zt = B2 - z;                                                   \
                double fz = 0.0;                                                                           \
                if (z < radius) {                                                                          \
                    const double s2 = sw2 / (z * z), s6 = s2 * s2 * s2, s12 = s6 * s6;                     \
                    energy += 4.0 * eps * (s12 - s6) + eps;                                                \
                    fz = fz + (24.0 * eps * (2.0 * s12 - s6) / (z * z)) * z;                               \
                }                                                                                          \
                if (zt < radius) {                                                                         \
                    const double s2 = sw2 / (zt * zt), s6 = s2 * s2 * s2, s12 = s6 * s6;                   \
                    energy += 4.0 * eps * (s12 - s6) + eps;                                                \
                    fz = fz + -(24.0 * eps * (2.0 * s12 - s6) / (zt * zt)) * zt;                           \
                }                                                                                          \
                fs[2][sph] = fs[2][sph] + fz;                                                              \
            }                                                                                              \
            double d2 = 0.0;                                              /* the Verlet list's check */    \
            for (int u = 0; u < 3; ++u) {                                                                  \
                const double du = md_min_image(x[u][sph] - x_ref[3 * sph + u], box[u], inv_box[u], per[u]); \
                d2 = d2 + du * du;                                                                         \
            }                                                                                              \
            disp2 = (d2 > disp2 || d2 != d2) ? d2 : disp2;                /* a NaN propagates (torch.maximum) */ \
        }                                                                                                  \
        for (int64_t r = 0; r < R; ++r) {                                 /* eq. (3.18), then eq. (3.23) */ \
            double fo[3] = {0.0, 0.0, 0.0}, mo[3] = {0.0, 0.0, 0.0};                                       \
            for (int64_t cc = 0; cc < n; ++cc)                                                             \
                for (int u = 0; u < 3; ++u) { fo[u] += fs[u][r * n + cc]; mo[u] += fs[u][r * n + cc] * off[cc]; } \
            T *p = P + 3 * r, *l = Lm + 3 * r, *f = F + 3 * r, *t = Tq + 3 * r, *e = ax + 3 * r;             \
            const double a0 = (double)e[0], a1 = (double)e[1], a2 = (double)e[2];                          \
            f[0] = (T)fo[0]; f[1] = (T)fo[1]; f[2] = (T)fo[2];                                             \
            t[0] = (T)(a1 * mo[2] - a2 * mo[1]); t[1] = (T)(a2 * mo[0] - a0 * mo[2]);                      \
            t[2] = (T)(a0 * mo[1] - a1 * mo[0]);                                                           \
            if (constraint) { f[2] = 0; t[0] = 0; t[1] = 0; }                                              \
            for (int u = 0; u < 3; ++u) { p[u] = p[u] + kick * f[u]; l[u] = l[u] + kick * t[u]; }           \
            if (constraint) {                                             /* MidplaneConstraint.apply */   \
                p[2] = 0; l[0] = 0; l[1] = 0; e[2] = 0;                                                    \
                const T ne = SQRT(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);                                \
                e[0] = e[0] / ne; e[1] = e[1] / ne; e[2] = e[2] / ne;                                      \
            }                                                                                              \
        }                                                                                                  \
    }                                                                                                      \
    out[0] = energy; out[1] = r2min; out[2] = disp2;                                                       \
    return 0;                                                                                              \
}

DEFINE_ROD_MD(float, f32, sqrtf, cosf, sinf)
DEFINE_ROD_MD(double, f64, sqrt, cos, sin)

/* The momentum and angular momentum the rod ghosts gained in the collision (eq. (3.16), thesis
 * L3275: handed to their rods; engine.rods.coupling.ghost_momentum_to_rods, the torch form the
 * kernel rod_ghost_impulse there): per ghost g of rod rod[g], p = m (v_after - v_before) and the
 * arm d = x - r_rod (minimum image where m_i != 0), summed into out (6 rows of R, added to):
 * P (3), d x p (3). pos: the rods' centres (R, 3). Returns 0, or -1 for a rod outside [0, R). */
#define DEFINE_GHOST_IMPULSE(T, SUFFIX, ROUND)                                                             \
MPCD_CLONES int64_t mpcd_rod_ghost_impulse_##SUFFIX(int64_t G, const int64_t *rod, const T *x0,             \
        const T *x1, const T *x2, const T *b0, const T *b1, const T *b2, const T *a0, const T *a1,          \
        const T *a2, const T *pos, T *out, int64_t R, double mass, double L0, double L1, double L2,        \
        double m0, double m1, double m2) {                                                                 \
    for (int64_t g = 0; g < G; ++g) if (rod[g] < 0 || rod[g] >= R) return -1;                             \
    const T ms = (T)mass;                                                                                  \
    const T mL0 = (T)(m0 * L0), mL1 = (T)(m1 * L1), mL2 = (T)(m2 * L2);                                    \
    const T i0 = (T)(1.0 / L0), i1 = (T)(1.0 / L1), i2 = (T)(1.0 / L2);                                    \
    for (int64_t g = 0; g < G; ++g) {                                                                      \
        const int64_t r = rod[g];                                                                          \
        T d0 = x0[g] - pos[3 * r], d1 = x1[g] - pos[3 * r + 1], d2 = x2[g] - pos[3 * r + 2];               \
        d0 = d0 - mL0 * ROUND(d0 * i0); d1 = d1 - mL1 * ROUND(d1 * i1); d2 = d2 - mL2 * ROUND(d2 * i2);    \
        const T p0 = ms * (a0[g] - b0[g]), p1 = ms * (a1[g] - b1[g]), p2 = ms * (a2[g] - b2[g]);           \
        out[r] += p0; out[R + r] += p1; out[2 * R + r] += p2;                                              \
        out[3 * R + r] += d1 * p2 - d2 * p1; out[4 * R + r] += d2 * p0 - d0 * p2;                          \
        out[5 * R + r] += d0 * p1 - d1 * p0;                                                               \
    }                                                                                                      \
    return 0;                                                                                              \
}

DEFINE_GHOST_IMPULSE(float, f32, nearbyintf)
DEFINE_GHOST_IMPULSE(double, f64, nearbyint)
