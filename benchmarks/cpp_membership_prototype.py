"""Decision support, not engine code: the bounce-back's search stage (which fluid particles lie in a
cell of the rods' cell list, their clearance from the nearest listed rod and the rod that contains
them) as one hand-written C++ loop (torch.utils.cpp_extension.load_inline, g++ -O3 -march=native),
against the engine's compiled pipeline for the same stage (kernels.rod_cell_count, nonzero, the
gather of the near particles, kernels.rod_inside_first and rod_inside_more with their compaction).
Both run on the particles and rods of a steady step of the small slit; the outputs must agree.

    python benchmarks/cpp_membership_prototype.py [SCENE]

One thread. Prints the median time of each of 200 calls. Needs a C++ compiler and ninja. It
measures what a C++ coupling would gain for one stage; the engine does not use it.
"""
from __future__ import annotations

import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import engine  # noqa: E402,F401
import torch  # noqa: E402

CPP = r"""
#include <torch/extension.h>
#include <cmath>
#include <vector>

// For every point: its unit cell's listed rods (CSR count/start/rods over the C0 x C1 x C2 cells);
// for the points with at least one: the clearance min_k |x - c_k| - R over the listed rods (c_k the
// nearest sphere centre on the axis, minimum image in the periodic directions) and the first listed
// rod that contains the point. Returns (near indices, clearance, rod or -1), compacted.
std::vector<torch::Tensor> search(torch::Tensor x0, torch::Tensor x1, torch::Tensor x2, torch::Tensor count,
                                  torch::Tensor start, torch::Tensor rods, torch::Tensor pos, torch::Tensor ax,
                                  int64_t C0, int64_t C1, int64_t C2, double L0, double L1, double L2,
                                  double m0, double m1, double m2, double spacing, double half_n, double n_max,
                                  double radius) {
    const int64_t N = x0.size(0);
    const float *X0 = x0.data_ptr<float>(), *X1 = x1.data_ptr<float>(), *X2 = x2.data_ptr<float>();
    const int64_t *cnt = count.data_ptr<int64_t>(), *st = start.data_ptr<int64_t>(), *rd = rods.data_ptr<int64_t>();
    const float *P = pos.data_ptr<float>(), *E = ax.data_ptr<float>();     // (R, 3) contiguous
    auto near = torch::empty({N}, torch::kInt64);
    auto clear = torch::empty({N}, torch::kFloat32);
    auto hit = torch::empty({N}, torch::kInt64);
    int64_t *nr = near.data_ptr<int64_t>(), *ht = hit.data_ptr<int64_t>();
    float *cl = clear.data_ptr<float>();
    const float inv_s = 1.0f / std::max((float)spacing, 1e-30f);
    int64_t m = 0;
    for (int64_t i = 0; i < N; ++i) {
        const float a0 = X0[i], a1 = X1[i], a2 = X2[i];
        int64_t c0 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a0), 0), C0 - 1);
        int64_t c1 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a1), 0), C1 - 1);
        int64_t c2 = std::min<int64_t>(std::max<int64_t>((int64_t)std::floor(a2), 0), C2 - 1);
        const int64_t c = c0 + C0 * (c1 + C1 * c2);
        const int64_t k = cnt[c];
        if (k == 0) continue;
        float best = INFINITY;
        int64_t in = -1;
        for (int64_t j = 0; j < k; ++j) {
            const int64_t r = rd[st[c] + j];
            float d0 = a0 - P[3 * r], d1 = a1 - P[3 * r + 1], d2 = a2 - P[3 * r + 2];
            d0 -= (float)(m0 * L0) * std::nearbyint(d0 * (float)(1.0 / L0));
            d1 -= (float)(m1 * L1) * std::nearbyint(d1 * (float)(1.0 / L1));
            d2 -= (float)(m2 * L2) * std::nearbyint(d2 * (float)(1.0 / L2));
            const float e0 = E[3 * r], e1 = E[3 * r + 1], e2 = E[3 * r + 2];
            const float s = d0 * e0 + d1 * e1 + d2 * e2;
            const float q = std::min(std::max(std::nearbyint(s * inv_s + (float)half_n), 0.0f), (float)n_max);
            const float sk = (q - (float)half_n) * (float)spacing;
            const float r0 = d0 - sk * e0, r1 = d1 - sk * e1, r2 = d2 - sk * e2;
            const float cc = std::sqrt(r0 * r0 + r1 * r1 + r2 * r2) - (float)radius;
            if (in < 0 && cc < 0.0f) in = r;
            best = std::min(best, cc);
        }
        nr[m] = i; cl[m] = best; ht[m] = in; ++m;
    }
    return {near.narrow(0, 0, m), clear.narrow(0, 0, m), hit.narrow(0, 0, m)};
}
"""


def main():
    import yaml
    from engine import Scene, Simulation
    from engine.rods.coupling import inside_rods_rows
    from torch.utils.cpp_extension import load_inline
    torch.set_num_threads(1)
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "benchmarks", "scenes", "small_slit.yaml")
    d = yaml.safe_load(open(path))
    d["run"] = {**d.get("run", {}), "compile": True, "check_every": 0}
    sim = Simulation(Scene.from_dict(d))
    sim.run(40)
    # the positions after one more streaming step (x + v dt, folded; clamped between the walls),
    # where the bounce-back searches
    occ, rods, dt = sim.rod_coupling.occupancy, sim.rods, sim.scene.fluid.dt
    x = sim.x_fluid + sim.v_fluid * dt
    for i, L in enumerate(sim.rod_box):
        x[i] = torch.remainder(x[i], L) if sim.rod_periodic[i] else x[i].clamp(1e-6, L - 1e-6)
    x = x.contiguous()
    mod = load_inline("membership_prototype", cpp_sources=CPP, functions=["search"],
                      extra_cflags=["-O3", "-march=native"], verbose=False)
    from engine.rods.coupling import membership_constants
    consts = membership_constants(sim.rod_box, sim.rod_periodic, sim.rod_shape)
    pos, ax = rods.position.float().contiguous(), rods.axis.float().contiguous()

    def cpp():
        return mod.search(x[0], x[1], x[2], occ.count, occ.start, occ.rods, pos, ax, *occ.dims, *consts)

    def engine_stage():
        near = occ.near(x)
        pts = x.index_select(1, near)
        rod, clear = inside_rods_rows(pts[0], pts[1], pts[2], rods.position, rods.axis, sim.rod_shape,
                                      sim.rod_box, sim.rod_periodic, occ)
        return near, clear, rod

    a, b = cpp(), engine_stage()
    assert torch.equal(a[0], b[0]) and torch.equal(a[2], b[2]), "the two searches disagree"
    assert torch.allclose(a[1], b[1], atol=1e-5), "the clearances disagree"

    def med(f, n=200):
        ts = []
        for _ in range(n):
            t = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t)
        return 1e3 * statistics.median(ts)

    for _ in range(2):
        print(f"{x.shape[1]} particles, {int(a[0].numel())} near a rod, {int((a[2] >= 0).sum())} inside: "
              f"engine (compiled kernels, nonzero, gathers) {med(engine_stage):.3f} ms, "
              f"one C++ loop {med(cpp):.3f} ms")


if __name__ == "__main__":
    main()
