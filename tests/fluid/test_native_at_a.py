"""MPCD-AT's and MPCD-AT+a's two passes in C (engine/native/cell_sums.c) against the fused torch
kernels they replace on CPU (engine.fluid.at: at_sums, at_finish; engine.fluid.at_a: at_a_sums,
at_a_finish), on random particles of a real binning, float32 and float64: the same cell sums and
the same new velocities to the rounding of the type (the C sums run in particle order). The whole
collisions' conservation laws run through the native passes in test_collision_conservation.py."""
import pytest
import torch

from engine import Scene, Simulation, native

pytestmark = pytest.mark.skipif(not native.available(), reason="the native library is not built here")


def _sim(dtype):
    sc = Scene.from_dict({"box": {"cells": [7, 6, 5]}, "fluid": {"rule": "at_a", "n0": 6, "dt": 0.1},
                          "run": {"dtype": dtype, "seed": 3, "compile": False}})
    sim = Simulation(sc)
    sim.run(2)
    return sim


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_native_at_a_sums_and_finish_equal_the_torch_kernels(dtype):
    sim = _sim(dtype)
    b, ws = sim.bins, sim.ws
    M, C = sim.v_all.shape[1], b.n_cells
    g = torch.Generator().manual_seed(7)
    dt = sim.v_all.dtype
    r = [t.contiguous() for t in b.r]
    v = [sim.v_all[k].clone() for k in range(3)]
    dv = [torch.randn(M, generator=g, dtype=dt) for _ in range(3)]
    a = torch.zeros(15, C, dtype=dt)
    native.at_a_sums(a, b.cell, r, v, dv)
    t = torch.zeros(15, C, dtype=dt)
    ws.k.at_a_sums(list(t.unbind(0)), b.cell, *r, *v, *dv)
    tol = 2e-5 if dtype == "float32" else 1e-12
    scale = t.abs().max(dim=1, keepdim=True).values.clamp(min=1.0)
    assert ((a - t).abs() / scale).max() < tol
    assert int((b.counts > 0).sum()) > 0.9 * C          # the particles fill the cells: a real test
    tab = [torch.randn(C, generator=g, dtype=dt) for _ in range(9)]
    va = [x.clone() for x in v]
    native.at_a_finish(va, dv, r, b.cell, tab)
    vt = [x.clone() for x in v]
    ws.k.at_a_finish(*vt, *dv, *r, b.cell, tab)
    for k in range(3):
        assert torch.allclose(va[k], vt[k], rtol=0, atol=tol * 10)
        assert not torch.equal(va[k], v[k])


def test_native_at_a_refuses_a_cell_out_of_range():
    sim = _sim("float32")
    b = sim.bins
    M, C = sim.v_all.shape[1], b.n_cells
    cell = b.cell.clone()
    cell[5] = C
    rows = [torch.zeros(M) for _ in range(3)]
    with pytest.raises(ValueError, match="outside"):
        native.at_a_sums(torch.zeros(15, C), cell, rows, rows, rows)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_native_at_sums_and_finish_equal_the_torch_kernels(dtype):
    """MPCD-AT's two passes (engine.fluid.at: at_sums, at_finish) in C against the torch kernels."""
    sim = _sim(dtype)
    b, ws = sim.bins, sim.ws
    M, C = sim.v_all.shape[1], b.n_cells
    g = torch.Generator().manual_seed(8)
    dt = sim.v_all.dtype
    v = [sim.v_all[k].clone() for k in range(3)]
    dv = [torch.randn(M, generator=g, dtype=dt) for _ in range(3)]
    a = torch.zeros(3, C, dtype=dt)
    native.at_sums(a, b.cell, v, dv)
    t = torch.zeros(3, C, dtype=dt)
    ws.k.at_sums(list(t.unbind(0)), b.cell, *v, *dv)
    tol = 2e-5 if dtype == "float32" else 1e-12
    assert ((a - t).abs() / t.abs().max(dim=1, keepdim=True).values.clamp(min=1.0)).max() < tol
    mean = torch.randn(3, C, generator=g, dtype=dt)
    va, vt = [x.clone() for x in v], [x.clone() for x in v]
    native.at_finish(va, dv, b.cell, mean)
    ws.k.at_finish(*vt, *dv, b.cell, list(mean.unbind(0)))
    for k in range(3):
        assert torch.equal(va[k], vt[k])                 # one addition: the same rounding


def test_native_at_passes_refuse_rows_of_another_length():
    sim = _sim("float32")
    b = sim.bins
    M, C = sim.v_all.shape[1], b.n_cells
    rows = [torch.zeros(M) for _ in range(3)]
    short = [torch.zeros(M - 1) for _ in range(3)]
    with pytest.raises(ValueError, match="values were expected"):
        native.at_sums(torch.zeros(3, C), b.cell, rows, short)
    with pytest.raises(ValueError, match="values were expected"):
        native.at_a_finish(rows, rows, short, b.cell, [torch.zeros(C) for _ in range(9)])
