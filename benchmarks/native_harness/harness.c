/* Times mpcd_rod_bounce_f32 (engine/native/rod_bounce.c) on the inputs that dump.py wrote: the
 * best of `reps` calls on fresh copies of x, v, and a checksum of the result (see dump.py). */
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
int64_t mpcd_rod_bounce_f32(float *x0, float *x1, float *x2, float *v0, float *v1, float *v2, int64_t n, const int64_t *subset, int64_t n_subset,
        const int64_t *count, const int64_t *start, const int64_t *rods, int64_t C0, int64_t C1, int64_t C2,
        const float *pos, const float *ax, const float *vel, const float *omg,
        double L0, double L1, double L2, double m0, double m1, double m2, double spacing, double half_n,
        double n_max, double radius, const double *offsets, int64_t n_offsets,
        double dt, double mass, double B1, double beta, double chi, double length,
        int64_t *near_out, float *clear_out, double *dP, double *dL, int64_t *n_bounced);
static void *load(const char *d, const char *f, size_t bytes) {
    char p[512]; snprintf(p, sizeof p, "%s/%s", d, f); FILE *fp = fopen(p, "rb"); void *b = malloc(bytes);
    if (!fp || fread(b, 1, bytes, fp) != bytes) { fprintf(stderr, "read %s\n", p); exit(1); } fclose(fp); return b; }
int main(int argc, char **argv) {
    const char *d = argv[1]; int reps = argc > 2 ? atoi(argv[2]) : 20;
    char p[512]; snprintf(p, sizeof p, "%s/params.txt", d); FILE *fp = fopen(p, "r");
    long long N, R, NR, C0, C1, C2, NO; fscanf(fp, "%lld %lld %lld %lld %lld %lld %lld", &N, &R, &NR, &C0, &C1, &C2, &NO);
    double k[10], off[64], pr[6]; for (int i = 0; i < 10; ++i) fscanf(fp, "%lf", &k[i]);
    for (int i = 0; i < NO; ++i) fscanf(fp, "%lf", &off[i]); for (int i = 0; i < 6; ++i) fscanf(fp, "%lf", &pr[i]); fclose(fp);
    float *x = load(d, "x.bin", 12 * N), *v = load(d, "v.bin", 12 * N);
    int64_t *cnt = load(d, "count.bin", 8 * C0 * C1 * C2), *st = load(d, "start.bin", 8 * C0 * C1 * C2), *rd = load(d, "rods.bin", 8 * NR);
    float *pos = load(d, "pos.bin", 12 * R), *ax = load(d, "ax.bin", 12 * R), *vel = load(d, "vel.bin", 12 * R), *omg = load(d, "omg.bin", 12 * R);
    float *xw = malloc(12 * N), *vw = malloc(12 * N); int64_t *near = malloc(8 * N); float *cl = malloc(4 * N);
    double *dP = calloc(3 * R, 8), *dL = calloc(3 * R, 8); int64_t nb = 0, m = 0; double best = 1e30, sum = 0;
    for (int rep = 0; rep < reps; ++rep) {
        memcpy(xw, x, 12 * N); memcpy(vw, v, 12 * N); memset(dP, 0, 24 * R); memset(dL, 0, 24 * R);
        struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
        m = mpcd_rod_bounce_f32(xw, xw + N, xw + 2 * N, vw, vw + N, vw + 2 * N, N, 0, 0, cnt, st, rd, C0, C1, C2, pos, ax, vel, omg,
                                k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], off, NO, pr[0], pr[1], pr[2], pr[3], pr[4], pr[5],
                                near, cl, dP, dL, &nb);
        clock_gettime(CLOCK_MONOTONIC, &b); double t = (b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) * 1e-6;
        if (t < best) best = t;
    }
    double cs = 0; for (int64_t i = 0; i < m; ++i) cs += cl[i];
    printf("tested %lld bounced %lld best %.3f ms checksum %.6g dP0 %.6g\n", (long long)m, (long long)nb, best, cs, dP[0]);
    return 0;
}
