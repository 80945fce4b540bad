"""MPCD-AT's and MPCD-AT+a's two passes in C (engine/native/cell_sums.c) against the fused torch
kernels they replace on CPU (engine.fluid.at: at_sums, at_finish; engine.fluid.at_a: at_a_sums,
at_a_finish), on random particles of a real binning, float32 and float64: the same cell sums and
the same new velocities to the rounding of the type (the C sums run in particle order). The whole
collisions' conservation laws run through the native passes in test_collision_conservation.py."""
import pytest
import torch

from engine import Scene, Simulation, native

pytestmark = pytest.mark.skipif(not native.available(), reason="the native library is not built here")


class Case:
    """A real binning after two AT+a steps (7 x 6 x 5 cells, n0 6): its cells, positions relative
    to the cells and velocities, random thermal parts dv, and the torch kernels (sim.ws.k)."""

    def __init__(self, dtype):
        sc = Scene.from_dict({"box": {"cells": [7, 6, 5]}, "fluid": {"rule": "at_a", "n0": 6, "dt": 0.1},
                              "run": {"dtype": dtype, "seed": 3, "compile": False}})
        sim = Simulation(sc)
        sim.run(2)
        self.b, self.k = sim.bins, sim.ws.k
        self.M, self.C, self.dt = sim.v_all.shape[1], self.b.n_cells, sim.v_all.dtype
        self.g = torch.Generator().manual_seed(7)
        self.r = [t.contiguous() for t in self.b.r]
        self.v = [sim.v_all[k].clone() for k in range(3)]
        self.dv = [self.randn(self.M) for _ in range(3)]
        self.tol = 2e-5 if dtype == "float32" else 1e-12

    def randn(self, *shape):
        return torch.randn(*shape, generator=self.g, dtype=self.dt)


@pytest.fixture(scope="module", params=["float32", "float64"])
def case(request):
    return Case(request.param)


@pytest.fixture(scope="module")
def case32():
    return Case("float32")


def test_native_at_a_sums_and_finish_equal_the_torch_kernels(case):
    b, C, r, v, dv, tol = case.b, case.C, case.r, case.v, case.dv, case.tol
    a = torch.zeros(15, C, dtype=case.dt)
    native.at_a_sums(a, b.cell, r, v, dv)
    t = torch.zeros(15, C, dtype=case.dt)
    case.k.at_a_sums(list(t.unbind(0)), b.cell, *r, *v, *dv)
    scale = t.abs().max(dim=1, keepdim=True).values.clamp(min=1.0)
    assert ((a - t).abs() / scale).max() < tol
    assert int((b.counts > 0).sum()) > 0.9 * C          # the particles fill the cells: a real test
    tab = [case.randn(C) for _ in range(9)]
    va = [x.clone() for x in v]
    native.at_a_finish(va, dv, r, b.cell, tab)
    vt = [x.clone() for x in v]
    case.k.at_a_finish(*vt, *dv, *r, b.cell, tab)
    for k in range(3):
        assert torch.allclose(va[k], vt[k], rtol=0, atol=tol * 10)
        assert not torch.equal(va[k], v[k])


def test_native_at_a_refuses_a_cell_out_of_range(case32):
    b, M, C = case32.b, case32.M, case32.C
    cell = b.cell.clone()
    cell[5] = C
    rows = [torch.zeros(M) for _ in range(3)]
    with pytest.raises(ValueError, match="outside"):
        native.at_a_sums(torch.zeros(15, C), cell, rows, rows, rows)


def test_native_at_sums_and_finish_equal_the_torch_kernels(case):
    """MPCD-AT's two passes (engine.fluid.at: at_sums, at_finish) in C against the torch kernels."""
    b, C, v, dv, tol = case.b, case.C, case.v, case.dv, case.tol
    a = torch.zeros(3, C, dtype=case.dt)
    native.at_sums(a, b.cell, v, dv)
    t = torch.zeros(3, C, dtype=case.dt)
    case.k.at_sums(list(t.unbind(0)), b.cell, *v, *dv)
    assert ((a - t).abs() / t.abs().max(dim=1, keepdim=True).values.clamp(min=1.0)).max() < tol
    mean = case.randn(3, C)
    va, vt = [x.clone() for x in v], [x.clone() for x in v]
    native.at_finish(va, dv, b.cell, mean)
    case.k.at_finish(*vt, *dv, b.cell, list(mean.unbind(0)))
    for k in range(3):
        assert torch.equal(va[k], vt[k])                 # one addition: the same rounding


def test_native_at_passes_refuse_rows_of_another_length(case32):
    b, M, C = case32.b, case32.M, case32.C
    rows = [torch.zeros(M) for _ in range(3)]
    short = [torch.zeros(M - 1) for _ in range(3)]
    with pytest.raises(ValueError, match="values were expected"):
        native.at_sums(torch.zeros(3, C), b.cell, rows, short)
    with pytest.raises(ValueError, match="values were expected"):
        native.at_a_finish(rows, rows, short, b.cell, [torch.zeros(C) for _ in range(9)])


def test_native_at_passes_refuse_a_cell_table_of_another_shape(case32):
    """A table with fewer rows than the pass writes (or of another type) is refused before C
    writes past its end."""
    b, M, C = case32.b, case32.M, case32.C
    rows = [torch.zeros(M) for _ in range(3)]
    with pytest.raises(ValueError, match="15 contiguous rows"):
        native.at_a_sums(torch.zeros(3, C), b.cell, rows, rows, rows)
    with pytest.raises(ValueError, match="3 contiguous rows"):
        native.at_finish(rows, rows, b.cell, torch.zeros(3, C, dtype=torch.float64))
    with pytest.raises(ValueError, match="cells"):
        native.at_a_finish(rows, rows, rows, b.cell, [torch.zeros(C - (k == 5)) for k in range(9)])
