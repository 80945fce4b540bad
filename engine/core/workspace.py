"""Preallocated scratch buffers, reused every step (large allocations cost page faults on CPU)."""
from __future__ import annotations

import torch


class Workspace:
    def __init__(self, device, dtype, kernels=None):
        from engine.core.kernels import eager_kernels
        self.device = device
        self.dtype = dtype
        self.k = kernels or eager_kernels()   # fused per-particle kernels (engine.core.kernels)
        self._store: dict = {}
        self.counter_rng = None   # engine.core.random_numbers.CounterRNG: fused thermal draws (run.rng)

    def get(self, name: str, shape, dtype=None) -> torch.Tensor:
        """A contiguous tensor of `shape` backed by a buffer that only grows (and is always longer
        than the view)."""
        dtype = dtype or self.dtype
        n = 1
        for s in shape:
            n *= int(s)
        key = (name, dtype)
        buf = self._store.get(key)
        if buf is None or buf.numel() < n:
            # with headroom: a buffer exactly as long as the view made torch.compile's duck sizing
            # equate the two sizes and recompile every kernel once the count changed (particle
            # counts with ghosts change every step)
            buf = torch.empty(n + n // 16 + 16, dtype=dtype, device=self.device)
            self._store[key] = buf
        return buf[:n].view(*shape)

    def zeros(self, name: str, shape, dtype=None) -> torch.Tensor:
        t = self.get(name, shape, dtype)
        t.zero_()
        return t

    def nbytes(self) -> int:
        return sum(b.numel() * b.element_size() for b in self._store.values())
