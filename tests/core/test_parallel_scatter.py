"""Scatter sums split over the particle index (engine.core.parallel_scatter): the parts' tables add up
to the one-pass sums, whatever the number of parts, and a failing part leaves nothing behind."""
import pytest
import torch

import engine.fluid  # noqa: F401  (registers the rules' kernels)
from engine.core import kernel_registry as R
from engine.core.kernel_registry import EAGER as kernels
from engine.core import parallel_scatter
from engine.core.parallel_scatter import SplitScatter


@pytest.fixture
def small_parts(monkeypatch):
    """Parts of 64 particles and 3 intra-op threads, so that small arrays are split in 3."""
    monkeypatch.setattr(parallel_scatter, "MIN_PART", 64)
    n = torch.get_num_threads()
    torch.set_num_threads(3)
    yield
    torch.set_num_threads(n)


def _data(M=5000, C=300, seed=0):
    g = torch.Generator().manual_seed(seed)
    cell = torch.randint(0, C, (M,), generator=g).sort().values   # sorted, as in a run
    cell[::7] = torch.randint(0, C, (cell[::7].numel(),), generator=g)   # and some not
    rows = torch.randn(9, M, generator=g, dtype=torch.float64)
    return cell, rows


def test_split_sums_equal_one_pass(small_parts):
    """at_a_sums (15 rows of one table) and count_cells (two outputs: counts and the 3 rows of
    sum r, or no rows) give the one-pass sums to round-off, on the first (compiling) call and
    on the threaded calls after it; the scratch tables are zero again after each call."""
    cell, x = _data()
    C = 300
    k = SplitScatter(kernels.at_a_sums, kernels.at_a_sums, *R.SPLIT["at_a_sums"])
    ref = torch.zeros(15, C, dtype=torch.float64)
    kernels.at_a_sums(list(ref.unbind(0)), cell, *x)
    for call in range(3):
        out = torch.zeros(15, C, dtype=torch.float64)
        k(list(out.unbind(0)), cell, *x)
        assert torch.allclose(out, ref, rtol=1e-12, atol=1e-11)
        assert parallel_scatter.n_parts(cell.numel(), cell.device) == 3
        assert len(k._scratch) == 2 and all(bool((b == 0).all()) for b in k._scratch.values())
    c = SplitScatter(kernels.count_cells, kernels.count_cells, *R.SPLIT["count_cells"])
    for with_sr in (True, False):
        n_ref, s_ref = torch.zeros(C, dtype=torch.float64), torch.zeros(3, C, dtype=torch.float64)
        kernels.count_cells(n_ref, list(s_ref.unbind(0)) if with_sr else [], cell, x[0], x[1], x[2])
        for call in range(2):
            n, s = torch.zeros(C, dtype=torch.float64), torch.zeros(3, C, dtype=torch.float64)
            c(n, list(s.unbind(0)) if with_sr else [], cell, x[0], x[1], x[2])
            assert torch.equal(n, n_ref) and n.sum() == cell.numel()
            assert torch.allclose(s, s_ref, rtol=1e-12, atol=1e-11)


def _at_sums(k, cell, x, start=0.0):
    """at_sums through k into a (3, 300) table filled with `start`; returns the table."""
    out = torch.full((3, 300), start, dtype=torch.float64)
    k(list(out.unbind(0)), cell, *x[:6])
    return out


def _split_at_sums():
    return SplitScatter(kernels.at_sums, kernels.at_sums, *R.SPLIT["at_sums"])


def test_outputs_accumulate(small_parts):
    """The kernels add into their outputs (the caller zeroes them): so do the split ones."""
    cell, x = _data()
    k = _split_at_sums()
    _at_sums(k, cell, x)   # warm: the threaded path from here on
    assert torch.allclose(_at_sums(k, cell, x, 1.0), _at_sums(kernels.at_sums, cell, x, 1.0), rtol=1e-12, atol=1e-11)


def test_failing_part_raises_and_recovers(small_parts):
    """An out-of-range cell index (a NaN position) in the last part raises the kernel's error
    after all parts ended; the next call is right again (no half-summed scratch left)."""
    cell, x = _data()
    k = _split_at_sums()
    _at_sums(k, cell, x)   # warm: the threaded path from here on
    bad = cell.clone()
    bad[-1] = 10 ** 6
    with pytest.raises((RuntimeError, IndexError)):
        _at_sums(k, bad, x)
    assert torch.allclose(_at_sums(k, cell, x), _at_sums(kernels.at_sums, cell, x), rtol=1e-12, atol=1e-11)


def test_compiled_split_kernel(small_parts):
    """The compiled set: extended_side_sums runs split (its parts built with inductor's C++
    wrapper) and agrees with the eager one-pass sums to float32 round-off."""
    cell, x = _data(M=4000)
    inA = (x[0] > 0).float()
    wn = x[1].float()
    from engine.core.kernels import make_kernels
    k = make_kernels(True).extended_side_sums
    assert isinstance(k, SplitScatter)
    ref = torch.zeros(3, 300)
    kernels.extended_side_sums(list(ref.unbind(0)), cell, inA, wn)
    for call in range(2):
        out = torch.zeros(3, 300)
        k(list(out.unbind(0)), cell, inA, wn)
        assert torch.allclose(out, ref, rtol=1e-5, atol=1e-4)


def test_not_split_off_cpu_or_small():
    """One part for small arrays on CPU and for any array off the CPU (CUDA's scatter sums
    run in parallel on their own)."""
    assert parallel_scatter.n_parts(100, torch.device("cpu")) == 1
    assert parallel_scatter.n_parts(10 ** 9, torch.device("meta")) == 1


def test_forked_child_gets_a_new_pool(small_parts):
    """After a fork the child's split sums still run (the pool's threads were not copied into
    the child: without a new pool it would wait for them forever)."""
    import os
    import time
    cell, x = _data()
    k = _split_at_sums()
    for _ in range(2):
        _at_sums(k, cell, x)
    ref = _at_sums(kernels.at_sums, cell, x)
    pid = os.fork()
    if pid == 0:   # the child exits with 0 when its sums are right
        ok = False
        try:
            torch.set_num_threads(3)   # torch drops to one thread in a forked child
            assert parallel_scatter.n_parts(cell.numel(), cell.device) == 3
            ok = bool(torch.allclose(_at_sums(k, cell, x), ref, rtol=1e-12, atol=1e-11))
        finally:
            os._exit(0 if ok else 1)
    t0 = time.monotonic()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - t0 > 60:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            pytest.fail("the forked child hung in the split sums")
        time.sleep(0.05)
    assert os.waitstatus_to_exitcode(status) == 0
