"""Per-cell scatter sums on several CPU cores without atomics.

The particle index range is cut into one contiguous part per thread. Each part is summed by the
serial compiled kernel: part 0 into the caller's tables, the others into zeroed scratch tables,
which are then added to the caller's. Why not simpler:
- a compiled loop that scatters in parallel makes inductor use atomic float adds, 20x slower
  (engine.core.kernels.SERIAL);
- a compiled kernel holds the GIL, except when it is built with inductor's C++ wrapper
  (`cpp_wrapper`), which releases it. So the parts run at the same time in a small thread pool.

Only CPU tensors with at least `MIN_PART` particles per part are split; CUDA and one-thread runs
call the serial kernel unchanged. The parts depend only on the particle count and the number of
threads, so a run is deterministic for a given thread count. Across thread counts the sums agree
to round-off (float addition in another order).

The idle OpenMP workers of the parallel kernels spin for milliseconds after each loop and then
compete with the pool's threads for the cores. `engine/__init__.py` therefore sets
GOMP_SPINCOUNT=30000 (a short spin, then sleep; measured there) unless the environment sets a policy.
"""
from __future__ import annotations

import concurrent.futures
import os
import threading

import torch

MIN_PART = 1 << 16      # particles per part below which splitting does not pay
MAX_PARTS = 16

_pool: concurrent.futures.ThreadPoolExecutor | None = None
_pool_size = 0
_pool_lock = threading.Lock()


def _forget_pool():
    """In a forked child the pool's threads do not exist: start a new pool there."""
    global _pool, _pool_size, _pool_lock
    _pool, _pool_size, _pool_lock = None, 0, threading.Lock()


os.register_at_fork(after_in_child=_forget_pool)


def _executor(workers: int) -> concurrent.futures.ThreadPoolExecutor:
    global _pool, _pool_size
    with _pool_lock:
        if _pool is None or _pool_size < workers:
            if _pool is not None:
                _pool.shutdown(wait=True)
            _pool = concurrent.futures.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="mpcd-scatter")
            _pool_size = workers
        return _pool


def n_parts(n: int, device) -> int:
    """Number of parts for n particles on `device`: one per intra-op thread on CPU (at most
    MAX_PARTS, each of at least MIN_PART particles), 1 elsewhere."""
    if device.type != "cpu":
        return 1
    return max(1, min(torch.get_num_threads(), MAX_PARTS, n // MIN_PART))


def _flat(x) -> list:
    return list(x) if isinstance(x, (list, tuple)) else [x]


def _runs(tensors: list) -> list:
    """The tensors grouped into runs that lie back to back in memory (rows of one table), each
    as one flat view: one add per run instead of one per row."""
    out, run = [], []
    for t in tensors:
        if (run and t.is_contiguous() and run[-1].is_contiguous() and t.dtype == run[-1].dtype
                and t.untyped_storage().data_ptr() == run[-1].untyped_storage().data_ptr()
                and t.storage_offset() == run[-1].storage_offset() + run[-1].numel()):
            run.append(t)
            continue
        if run:
            out.append(run)
        run = [t]
    if run:
        out.append(run)
    return [r[0] if len(r) == 1 else torch.as_strided(r[0], (sum(x.numel() for x in r),), (1,))
            for r in out]


class SplitScatter:
    """Calls a scatter kernel part by part over the particle index.

    out_args: positions of the accumulated outputs (a tensor or a list of tensors that the
    kernel adds into); particle_args: positions of the per-particle inputs (a 1-D tensor or a
    list of them, all of one length); `serial` and `parallel` are the kernel compiled as usual
    and with the C++ wrapper (releases the GIL)."""

    def __init__(self, serial, parallel, out_args: tuple, particle_args: tuple):
        self.serial, self.parallel = serial, parallel
        self.out_args, self.particle_args = out_args, particle_args
        self._scratch: dict = {}       # part -> flat buffer, all zeros between calls
        self._warm = False

    def _part_args(self, args, outs: list, part: int, lo: int, hi: int) -> list:
        """The arguments of one part: the per-particle inputs sliced to [lo, hi); parts after the
        first get views of their zeroed scratch buffer for the outputs (`outs`, flattened)."""
        a = list(args)
        for i in self.particle_args:
            x = args[i]
            a[i] = [t[lo:hi] for t in x] if isinstance(x, (list, tuple)) else x[lo:hi]
        if part:
            n = sum(t.numel() for t in outs)
            buf = self._scratch.get(part)
            if buf is None or buf.numel() < n or buf.dtype != outs[0].dtype or buf.device != outs[0].device:
                buf = torch.zeros(max(n, 1), dtype=outs[0].dtype, device=outs[0].device)
                self._scratch[part] = buf
            off = 0
            for i in self.out_args:
                views = []
                for t in _flat(args[i]):
                    views.append(buf[off:off + t.numel()].view(t.shape))
                    off += t.numel()
                a[i] = views if isinstance(args[i], (list, tuple)) else views[0]
        return a

    def _run_parts(self, parts: list):
        """All parts; the first call (which compiles) in this thread one after the other, later
        calls in the pool. An error is raised once every part has ended."""
        if not self._warm:
            for a in parts:
                self.parallel(*a)
            self._warm = True
            return
        pool = _executor(len(parts) - 1)
        futures = [pool.submit(self.parallel, *a) for a in parts[1:]]
        error = None
        try:
            self.parallel(*parts[0])
        except BaseException as e:
            error = e
        for f in futures:
            try:
                f.result()
            except BaseException as e:
                error = error or e
        if error is not None:
            raise error

    def __call__(self, *args):
        first = _flat(args[self.particle_args[0]])[0]
        n = first.shape[0]
        p = n_parts(n, first.device)
        outs = [t for i in self.out_args for t in _flat(args[i])]
        if p < 2 or any(t.dtype != outs[0].dtype for t in outs):   # (one scratch buffer per part)
            return self.serial(*args)
        bounds = [n * k // p for k in range(p + 1)]
        parts = [self._part_args(args, outs, k, bounds[k], bounds[k + 1]) for k in range(p)]
        try:
            self._run_parts(parts)
        except BaseException:
            self._scratch.clear()    # partly summed: no longer zero
            raise
        dst = _runs(outs)
        n_out = sum(d.numel() for d in dst)
        for k in range(1, p):
            buf, off = self._scratch[k], 0
            for d in dst:
                d.add_(buf[off:off + d.numel()].view(d.shape))
                off += d.numel()
            buf[:n_out].zero_()
        return None
