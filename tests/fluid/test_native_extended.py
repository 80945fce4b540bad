"""The binning's count and the extended rule's particle sums in C (engine/native/cell_sums.c)
against the torch kernels they replace on CPU (engine.fluid.grid.count_cells;
engine.fluid.extended: extended_sides + extended_side_sums, extended_sums, extended_restore_sums),
on a real binning of the extended rule, float32 and float64: the counts and half flags exact,
the sums to the rounding of the type; and one whole extended collision through either path. The
rule's conservation laws run through the native passes in test_collision_conservation.py."""
import pytest
import torch

from engine import Scene, Simulation, native
from engine.fluid import extended as X

pytestmark = pytest.mark.skipif(not native.available(), reason="the native library is not built here")


def _sim(dtype, steps=2):
    sc = Scene.from_dict({"box": {"cells": [7, 6, 5]}, "fluid": {"rule": "extended", "n0": 8, "dt": 0.1},
                          "run": {"dtype": dtype, "seed": 5, "compile": False}})
    sim = Simulation(sc)
    sim.run(steps)
    return sim


def _tol(dtype):
    return 2e-5 if dtype == torch.float32 else 1e-12


@pytest.fixture(scope="module", params=["float32", "float64"])
def sim(request):
    return _sim(request.param)


def _close(a, b, dtype):
    scale = b.abs().max(dim=-1, keepdim=True).values.clamp(min=1.0)
    return float(((a - b).abs() / scale).max()) < _tol(dtype)


def test_native_count_cells_equal_the_torch_kernel(sim):
    b, k = sim.bins, sim.ws.k
    C, dt = b.n_cells, b.r.dtype
    counts, sr = torch.zeros(C, dtype=dt), torch.zeros(3, C, dtype=dt)
    native.count_cells(counts, sr, b.cell, b.r)
    tc, ts = torch.zeros(C, dtype=dt), torch.zeros(3, C, dtype=dt)
    k.count_cells(tc, list(ts.unbind(0)), b.cell, *b.r)
    assert torch.equal(counts, tc) and float(counts.sum()) == b.cell.numel()
    assert _close(sr, ts, dt)
    only = torch.zeros(C, dtype=dt)
    native.count_cells(only, None, b.cell, b.r)
    assert torch.equal(only, tc)


def test_native_extended_sides_equal_the_torch_kernels(sim):
    b, k = sim.bins, sim.ws.k
    C, M, dt = b.n_cells, b.cell.numel(), b.r.dtype
    g = torch.Generator().manual_seed(3)
    v = [sim.v_all[i].clone() for i in range(3)]
    e = [t.contiguous() for t in torch.nn.functional.normalize(torch.randn(3, C, generator=g, dtype=dt), dim=0)]
    xcn = (0.5 * (e[0] + e[1] + e[2])).contiguous()
    inA, wn, out = torch.empty(M, dtype=dt), torch.empty(M, dtype=dt), torch.zeros(3, C, dtype=dt)
    native.extended_sides(out, b.cell, b.r, v, inA, wn, e, xcn)
    tA, tw, to = torch.empty(M, dtype=dt), torch.empty(M, dtype=dt), torch.zeros(3, C, dtype=dt)
    k.extended_sides(tA, tw, b.cell, *b.r, *v, e, xcn)
    k.extended_side_sums(list(to.unbind(0)), b.cell, tA, tw)
    assert torch.equal(inA, tA)                       # the same products and sums: the same halves
    assert 0.3 < float(inA.mean()) < 0.7              # both halves are populated: a real test
    assert torch.allclose(wn, tw, rtol=0, atol=_tol(dt))
    assert torch.equal(out[0], to[0]) and _close(out[1:], to[1:], dt)


def test_native_extended_cell_sums_equal_the_torch_kernels(sim):
    k, dt = sim.ws.k, sim.v_all.dtype
    g = torch.Generator().manual_seed(4)
    m, K, N = 500, 40, sim.v_all.shape[1]
    cs = torch.randint(0, K, (m,), generator=g)
    idx = torch.randperm(N, generator=g)[:m]
    ins = (torch.rand(m, generator=g) < 0.5).to(dt)
    wns, mb = torch.randn(m, generator=g, dtype=dt), torch.randn(m, generator=g, dtype=dt)
    rs = torch.rand(3, m, generator=g, dtype=dt)
    a, t = torch.zeros(17, K, dtype=dt), torch.zeros(17, K, dtype=dt)
    native.extended_sums(a, cs, ins, wns, mb, list(rs))
    k.extended_sums(list(t.unbind(0)), cs, ins, wns, mb, rs[0], rs[1], rs[2], True)
    assert _close(a, t, dt)
    vold = torch.randn(3, m, generator=g, dtype=dt)
    v = [sim.v_all[i] for i in range(3)]
    a, t = torch.zeros(7, K, dtype=dt), torch.zeros(7, K, dtype=dt)
    native.extended_restore_sums(a, cs, idx, v, list(rs), list(vold))
    k.extended_restore_sums(list(t.unbind(0)), cs, idx, *v, *rs, *vold)
    assert _close(a, t, dt)
    with pytest.raises(ValueError, match="outside"):
        native.extended_restore_sums(torch.zeros(7, K, dtype=dt), cs, idx + N, v, list(rs), list(vold))


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_an_extended_collision_is_the_same_through_either_path(dtype, both_paths):
    """One whole collision (angular-momentum correction, kT restored) from the same binning and
    random state: the C passes and the torch kernels give the same colliding cells and the same
    velocities to the rounding of the type."""
    sim = _sim(dtype, steps=3)
    v0 = sim.v_all.clone()
    out = both_paths(sim, lambda v: X.collide_extended(v, sim.bins, sim.gen, sim.ws).clone())
    assert torch.equal(out["native"][0], out["torch"][0]) and int(out["native"][0].sum()) > 10
    assert not torch.equal(out["native"][1], v0)
    assert torch.allclose(out["native"][1], out["torch"][1], rtol=0, atol=50 * _tol(getattr(torch, dtype)))


def test_native_colliding_particles_equal_nonzero_and_the_gather(sim):
    """The colliding cells' particles found and gathered in C: the indices of torch.nonzero over
    the cells' flags gathered by cell, and the same slot, half, w_n and r (copies: exact)."""
    b, k, dt = sim.bins, sim.ws.k, sim.v_all.dtype
    C, M = b.n_cells, b.cell.numel()
    g = torch.Generator().manual_seed(6)
    chi = (torch.rand(C, generator=g) < 0.3).to(torch.uint8)
    slot = torch.randint(0, 50, (C,), generator=g)
    inA = (torch.rand(M, generator=g) < 0.5).to(dt)
    wn = torch.randn(M, generator=g, dtype=dt)
    idx, cs, ins, wns, rs = native.extended_colliding(b.cell, chi, slot, inA, wn, list(b.r))
    ti = torch.nonzero(chi.index_select(0, b.cell)).squeeze(1)
    assert torch.equal(idx, ti) and 0.1 * M < idx.numel() < 0.5 * M
    tc, tA, tw = torch.empty(ti.numel(), dtype=torch.int64), torch.empty(ti.numel(), dtype=dt), torch.empty(ti.numel(), dtype=dt)
    tr = torch.empty(3, ti.numel(), dtype=dt)
    k.extended_gather(tc, tA, tw, tr[0], tr[1], tr[2], ti, b.cell, slot, inA, wn, *b.r)
    assert torch.equal(cs, tc) and torch.equal(ins, tA) and torch.equal(wns, tw) and torch.equal(rs, tr)
    bad = b.cell.clone()
    bad[3] = C
    with pytest.raises(ValueError, match="outside"):
        native.extended_colliding(bad, chi, slot, inA, wn, list(b.r))
