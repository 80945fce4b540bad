"""SRD's two passes in C (engine/native/cell_sums.c) against the torch kernels they replace on
CPU (engine.fluid.srd: scatter_rows for the cells' velocity sums, srd_rotate), on a real binning,
float32 and float64: the sums to the rounding of the type, the rotation exact; and one whole
collision through either path. SRD's conservation laws run through the native passes in
test_collision_conservation.py."""
import math

import pytest
import torch

from engine import Scene, Simulation, native
from engine.fluid import srd as S

pytestmark = pytest.mark.skipif(not native.available(), reason="the native library is not built here")


def _sim(dtype):
    sc = Scene.from_dict({"box": {"cells": [7, 6, 5]}, "fluid": {"rule": "srd", "n0": 8, "dt": 0.1},
                          "run": {"dtype": dtype, "seed": 2, "compile": False}})
    sim = Simulation(sc)
    sim.run(2)
    return sim


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_native_srd_passes_equal_the_torch_kernels(dtype):
    sim = _sim(dtype)
    b, k = sim.bins, sim.ws.k
    C, dt = b.n_cells, sim.v_all.dtype
    v = [sim.v_all[i].clone() for i in range(3)]
    a, t = torch.zeros(3, C, dtype=dt), torch.zeros(3, C, dtype=dt)
    native.srd_sums(a, b.cell, v)
    k.scatter_rows(list(t.unbind(0)), b.cell, v)
    tol = 2e-5 if dtype == "float32" else 1e-12
    assert float(((a - t).abs() / t.abs().max(dim=1, keepdim=True).values.clamp(min=1.0)).max()) < tol
    g = torch.Generator().manual_seed(9)
    u = torch.randn(3, C, generator=g, dtype=dt)
    n = torch.nn.functional.normalize(torch.randn(3, C, generator=g, dtype=dt), dim=0).contiguous()
    ca, sa = math.cos(math.radians(130.0)), math.sin(math.radians(130.0))
    va, vt = [x.clone() for x in v], [x.clone() for x in v]
    native.srd_rotate(va, b.cell, u, n, ca, sa)
    k.srd_rotate(*vt, b.cell, list(u.unbind(0)), list(n.unbind(0)), ca, sa)
    for i in range(3):
        assert torch.equal(va[i], vt[i])            # the same operations in the same order
        assert not torch.equal(va[i], v[i])
    with pytest.raises(ValueError, match="cell table"):
        native.srd_rotate(va, b.cell, u[:, :-1].contiguous(), n, ca, sa)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_an_srd_collision_is_the_same_through_either_path(dtype, both_paths):
    sim = _sim(dtype)
    v0 = sim.v_all.clone()
    out = {k: v for k, (_, v) in both_paths(sim, lambda v: S.collide_srd(v, sim.bins, sim.gen, sim.ws, 130.0)).items()}
    assert not torch.equal(out["native"], v0)
    tol = 1e-5 if dtype == "float32" else 1e-12
    assert torch.allclose(out["native"], out["torch"], rtol=0, atol=tol)
