"""Decision support for issue 40 (route 2), not engine code: the whole rod bounce-back of the fluid
(the search of the particles near a rod, their clearance, the entry point of those inside, the
bounce-back with slip, eq. (3.15), and the momentum to the rods) as ONE hand-written C++ pass
(torch.utils.cpp_extension.load_inline, g++ -O3 -march=native; needs ninja), plugged into the
real step in place of engine.rods.coupling.bounce_back_rods, and timed inside the step.

    python benchmarks/cpp_bounce_in_step.py [--repeats 3]        # alternating fresh processes
    python benchmarks/cpp_bounce_in_step.py --check              # agreement with the engine

Variants, each a fresh process on the small slit (benchmarks/scenes/small_slit.yaml), compiled,
one thread, 40 timed steps after 30: `torch` (the engine), `cpp` (the prototype pass), `norods`.
Run it on an otherwise idle machine. The engine does not use it.
"""
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import torch  # noqa: E402
from torch.utils.cpp_extension import load_inline  # noqa: E402

CPP = r"""
#include <torch/extension.h>
#include <cmath>
#include <vector>
#include <algorithm>

// One pass over the fluid particles (x, v: (3, N) float rows, in place):
//  - the unit cell's listed rods (CSR count/start/rods); a particle with none is skipped;
//  - clearance: min over the listed rods of |x - nearest sphere centre| - R (minimum image);
//  - the first listed rod that contains the particle: the entry point on its straight path of
//    the last streaming step (ray-sphere intersections with the rod's spheres), the bounce-back
//    v' = 2 (V + w x d + slip) - v there (eq. 3.15), the rest of dt streamed with v', folded;
//    m (v - v') and d x m (v - v') added to the rod's dP, dL (double accumulators).
// Returns (near indices, clearance (0 for the bounced), number bounced, dP, dL).
std::vector<torch::Tensor> bounce(torch::Tensor x, torch::Tensor v, torch::Tensor count, torch::Tensor start,
        torch::Tensor rods, torch::Tensor pos, torch::Tensor ax, torch::Tensor vel, torch::Tensor omg,
        int64_t C0, int64_t C1, int64_t C2, double L0, double L1, double L2,
        double m0, double m1, double m2, double spacing, double half_n, double n_max, double radius,
        double dt, double mass, double B1, double beta, double chi, double length) {
    const int64_t N = x.size(1);
    const int64_t sx = x.stride(0), sv = v.stride(0);
    float *X = x.data_ptr<float>(), *V = v.data_ptr<float>();
    const int64_t *cnt = count.data_ptr<int64_t>(), *st = start.data_ptr<int64_t>(), *rd = rods.data_ptr<int64_t>();
    const float *P = pos.data_ptr<float>(), *E = ax.data_ptr<float>();
    const float *VL = vel.data_ptr<float>(), *W = omg.data_ptr<float>();
    const int64_t R = pos.size(0);
    auto near = torch::empty({N}, torch::kInt64);
    auto clear = torch::empty({N}, torch::kFloat32);
    auto dP = torch::zeros({R, 3}, torch::kFloat64);
    auto dL = torch::zeros({R, 3}, torch::kFloat64);
    int64_t *nr = near.data_ptr<int64_t>();
    float *cl = clear.data_ptr<float>();
    double *dp = dP.data_ptr<double>(), *dl = dL.data_ptr<double>();
    const float inv_s = 1.0f / std::max((float)spacing, 1e-30f);
    const float Lf[3] = {(float)L0, (float)L1, (float)L2};
    const float mf[3] = {(float)(m0 * L0), (float)(m1 * L1), (float)(m2 * L2)};
    const float il[3] = {(float)(1.0 / L0), (float)(1.0 / L1), (float)(1.0 / L2)};
    const bool per[3] = {m0 != 0.0, m1 != 0.0, m2 != 0.0};
    const float Rr = (float)radius, R2 = (float)(radius * radius), fdt = (float)dt;
    const int nsph = (int)n_max + 1;
    int64_t m = 0, nb = 0;
    float *X0 = X, *X1 = X + sx, *X2 = X + 2 * sx, *V0 = V, *V1 = V + sv, *V2 = V + 2 * sv;
    for (int64_t i = 0; i < N; ++i) {
        const float a[3] = {X0[i], X1[i], X2[i]};
        int64_t c0 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a[0]), 0), C0 - 1);
        int64_t c1 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a[1]), 0), C1 - 1);
        int64_t c2 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a[2]), 0), C2 - 1);
        const int64_t c = c0 + C0 * (c1 + C1 * c2);
        const int64_t k = cnt[c];
        if (k == 0) continue;
        float best = INFINITY;
        int64_t in = -1;
        for (int64_t j = 0; j < k; ++j) {
            const int64_t r = rd[st[c] + j];
            float d[3];
            for (int q = 0; q < 3; ++q) { d[q] = a[q] - P[3 * r + q]; d[q] -= mf[q] * std::nearbyint(d[q] * il[q]); }
            const float e0 = E[3 * r], e1 = E[3 * r + 1], e2 = E[3 * r + 2];
            const float s = d[0] * e0 + d[1] * e1 + d[2] * e2;
            const float qn = std::min(std::max(std::nearbyint(s * inv_s + (float)half_n), 0.0f), (float)n_max);
            const float sk = (qn - (float)half_n) * (float)spacing;
            const float r0 = d[0] - sk * e0, r1 = d[1] - sk * e1, r2 = d[2] - sk * e2;
            const float cc = std::sqrt(r0 * r0 + r1 * r1 + r2 * r2) - Rr;
            if (in < 0 && cc < 0.0f) in = r;
            best = std::min(best, cc);
        }
        nr[m] = i;
        if (in >= 0) {
            const int64_t r = in;
            const float e[3] = {E[3 * r], E[3 * r + 1], E[3 * r + 2]};
            const float vp[3] = {V0[i], V1[i], V2[i]};
            float xo[3], d0[3];
            for (int q = 0; q < 3; ++q) {
                xo[q] = a[q] - vp[q] * fdt;
                d0[q] = xo[q] - P[3 * r + q];
                d0[q] -= mf[q] * std::nearbyint(d0[q] * il[q]);
            }
            const float aa = std::max(vp[0] * vp[0] + vp[1] * vp[1] + vp[2] * vp[2], 1e-30f);
            float tmin = INFINITY;
            for (int sp = 0; sp < nsph; ++sp) {
                const float off = ((float)sp - (float)half_n) * (float)spacing;
                const float rl[3] = {d0[0] - off * e[0], d0[1] - off * e[1], d0[2] - off * e[2]};
                const float b = rl[0] * vp[0] + rl[1] * vp[1] + rl[2] * vp[2];
                const float cq = rl[0] * rl[0] + rl[1] * rl[1] + rl[2] * rl[2] - R2;
                const float disc = b * b - aa * cq;
                float t = (-b - std::sqrt(std::max(disc, 0.0f))) / aa;
                const bool ok = disc >= 0 && t <= fdt && (t >= 0 || cq <= 0);
                t = ok ? std::max(t, 0.0f) : INFINITY;
                tmin = std::min(tmin, t);
            }
            const float t = std::min(std::max(std::isfinite(tmin) ? tmin : 0.0f, 0.0f), fdt);
            float xc[3], dd[3];
            for (int q = 0; q < 3; ++q) {
                xc[q] = xo[q] + vp[q] * t;
                dd[q] = xc[q] - P[3 * r + q];
                dd[q] -= mf[q] * std::nearbyint(dd[q] * il[q]);
            }
            // slip of the nearest sphere (squirmer.rod_surface_slip_rows)
            const float s = dd[0] * e[0] + dd[1] * e[1] + dd[2] * e[2];
            const float qn = std::min(std::max(std::nearbyint(s * inv_s + (float)half_n), 0.0f), (float)n_max);
            const float sk = (qn - (float)half_n) * (float)spacing;
            float rel[3] = {dd[0] - sk * e[0], dd[1] - sk * e[1], dd[2] - sk * e[2]};
            const float inv = 1.0f / std::max(std::sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]), 1.17549435e-38f);
            for (int q = 0; q < 3; ++q) rel[q] *= inv;
            const float cth = rel[0] * e[0] + rel[1] * e[1] + rel[2] * e[2];
            const float env = chi != 0.0 ? 1.0f + (float)chi * std::tanh(10.0f * s / (float)length) : 1.0f;
            const float amp = (float)B1 * (1.0f + (float)beta * cth) * env;
            const float* w = W + 3 * r;
            const float rig[3] = {w[1] * dd[2] - w[2] * dd[1], w[2] * dd[0] - w[0] * dd[2], w[0] * dd[1] - w[1] * dd[0]};
            float vn[3], imp[3];
            for (int q = 0; q < 3; ++q) {
                vn[q] = 2.0f * (VL[3 * r + q] + rig[q] + amp * (cth * rel[q] - e[q])) - vp[q];
                imp[q] = (float)mass * (vp[q] - vn[q]);
                dp[3 * r + q] += imp[q];
            }
            dl[3 * r] += dd[1] * imp[2] - dd[2] * imp[1];
            dl[3 * r + 1] += dd[2] * imp[0] - dd[0] * imp[2];
            dl[3 * r + 2] += dd[0] * imp[1] - dd[1] * imp[0];
            float xn[3];
            for (int q = 0; q < 3; ++q) {
                xn[q] = xc[q] + vn[q] * (fdt - t);
                if (per[q]) { xn[q] = xn[q] - std::floor(xn[q] * il[q]) * Lf[q]; if (xn[q] >= Lf[q]) xn[q] -= Lf[q]; }
                else xn[q] = std::min(std::max(xn[q], 0.0f), Lf[q]);
            }
            X0[i] = xn[0]; X1[i] = xn[1]; X2[i] = xn[2];
            V0[i] = vn[0]; V1[i] = vn[1]; V2[i] = vn[2];
            best = 0.0f;
            ++nb;
        }
        cl[m] = best;
        ++m;
    }
    auto n_b = torch::full({1}, nb, torch::kInt64);
    return {near.narrow(0, 0, m), clear.narrow(0, 0, m), n_b, dP, dL};
}
"""

_mod = None


def module():
    global _mod
    if _mod is None:
        _mod = load_inline("rod_bounce_prototype", cpp_sources=CPP, functions=["bounce"],
                           extra_cflags=["-O3", "-march=native"], verbose=False)
    return _mod


def install():
    """Replace engine.rods.coupling.bounce_back_rods by the C++ pass (float32, CPU, no subset)."""
    import engine.rods.coupling as C
    from engine.rods.rigid_body import angular_velocity
    orig = C.bounce_back_rods
    mod = module()

    def bounce_back_rods(x, v, mass, dt, rods, shape, box, periodic, occupancy, near=None):
        if near is not None or x.dtype != torch.float32 or x.device.type != "cpu" or occupancy.rods.numel() == 0:
            return orig(x, v, mass, dt, rods, shape, box, periodic, occupancy, near=near)
        pos, ax = rods.position.float().contiguous(), rods.axis.float().contiguous()
        vel = (rods.momentum / rods.mass).float().contiguous()
        omg = angular_velocity(rods.angular_momentum, rods.axis, rods.I_perp, rods.I_par).float().contiguous()
        consts = C.membership_constants(box, periodic, shape)
        near_i, clear, nb, dP, dL = mod.bounce(x, v, occupancy.count, occupancy.start, occupancy.rods, pos, ax, vel, omg,
                                               *occupancy.dims, *consts, float(dt), float(mass), float(shape.B1),
                                               float(shape.beta), float(shape.chi), float(shape.length))
        return dP.to(x.dtype), dL.to(x.dtype), int(nb[0]), (near_i, clear)

    C.bounce_back_rods = bounce_back_rods


SCENE = os.path.join(ROOT, "benchmarks", "scenes", "small_slit.yaml")


def _scene(rods=True, compiled=True):
    import yaml
    d = yaml.safe_load(open(SCENE))
    d["run"].update(compile=compiled, check_every=0)
    d["rods"]["enabled"] = rods
    return d


def check():
    """One bounce-back from the same state, engine against prototype: the same near particles and
    bounced count; x, v, clearances and the rods' dP, dL to float32 rounding."""
    from engine import Scene, Simulation
    import engine.rods.coupling as C
    torch.set_num_threads(1)
    sim = Simulation(Scene.from_dict(_scene(compiled=False)))
    sim.run(20, progress=False)
    c = sim.rod_coupling
    c.refresh_occupancy()
    x = sim.x_fluid + sim.v_fluid * sim.scene.fluid.dt
    for i, L in enumerate(c.box):
        x[i] = torch.remainder(x[i], L) if c.periodic[i] else x[i].clamp(1e-6, L - 1e-6)
    v = sim.v_fluid.clone()
    x1, v1, x2, v2 = x.clone(), v.clone(), x.clone(), v.clone()
    args = (1.0, sim.scene.fluid.dt, sim.rods, c.shape, c.box, c.periodic, c.occupancy)
    a = C.bounce_back_rods(x1, v1, *args)
    install()
    b = C.bounce_back_rods(x2, v2, *args)
    out = {"bounced": [a[2], b[2]], "near_equal": bool(torch.equal(a[3][0], b[3][0])),
           "clearance_max_diff": float((a[3][1] - b[3][1]).abs().max()), "x_max_diff": float((x1 - x2).abs().max()),
           "v_max_diff": float((v1 - v2).abs().max()), "dP_max_rel": float((a[0] - b[0]).abs().max() / a[0].abs().max()),
           "dL_max_rel": float((a[1] - b[1]).abs().max() / a[1].abs().max())}
    print(json.dumps(out))
    assert out["near_equal"] and a[2] == b[2] and out["x_max_diff"] < 1e-4 and out["dP_max_rel"] < 1e-5


def time_variant(variant):
    from engine import Scene, Simulation
    from engine.bench import timed_steps
    torch.set_num_threads(1)
    if variant == "cpp":
        install()
    sim = Simulation(Scene.from_dict(_scene(rods=variant != "norods")))
    sim.run(30, progress=False)
    wall, t, kept, left = timed_steps(sim, 40, breakdown=True)
    print(json.dumps({"variant": variant, "ms": 1e3 * wall / kept, "left_out": left,
                      "breakdown": {k: 1e3 * v / kept for k, v in t.items()}}))


def main():
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--variant")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    if a.check:
        return check()
    if a.variant:
        return time_variant(a.variant)
    rows = []
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for _ in range(a.repeats):
        for v in ("torch", "cpp", "norods"):
            out = subprocess.check_output([sys.executable, __file__, "--variant", v], text=True, env=env,
                                          stderr=subprocess.DEVNULL)
            rows.append(json.loads(out.strip().splitlines()[-1]))
            print(json.dumps(rows[-1]))
    base = statistics.median(r["ms"] for r in rows if r["variant"] == "norods")
    for v in ("torch", "cpp", "norods"):
        rs = [r for r in rows if r["variant"] == v]
        ms = statistics.median(r["ms"] for r in rs)
        bb = statistics.median(r["breakdown"].get("bounce_back_rods", 0.0) for r in rs)
        runs = ", ".join(f"{r['ms']:.2f}" for r in rs)
        print(f"| {v} | {ms:.2f} | {ms / base:.2f} | {bb:.2f} | {runs} |")


if __name__ == "__main__":
    main()
