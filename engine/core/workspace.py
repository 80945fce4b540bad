"""The step's scratch buffers, named, reused every step (large allocations cost page faults on CPU).

Each operation reserves the buffers it fetches by name when the simulation attaches it
(Operation.attach, at the scene's bounds: M = N + G_max particles); the workspace records the
owner of each buffer and whether one had to grow during the run, so that `mpcd plan --allocated`
and the tests can tell what each operation really holds."""
from __future__ import annotations

import torch


def headroom(n: int) -> int:
    """The length of a flat buffer for views of n elements: longer than the view (a buffer exactly
    as long made torch.compile's duck sizing equate the two sizes and recompile every kernel once
    the count changed; particle counts with ghosts change every step)."""
    return n + n // 16 + 16


def flat_rows(shape, dtype, device) -> torch.Tensor:
    """A fresh contiguous tensor of `shape` as a view of a longer flat buffer, the layout of
    Workspace.get: rows of both go to the same compiled kernels (random_numbers.normal_rows),
    whose guards read the rows' base, so a kernel fed rows of a plain (3, G) tensor by one caller
    and of a workspace buffer by another compiled twice (a guard on the base's second dimension)."""
    n = 1
    for s in shape:
        n *= int(s)
    return torch.empty(headroom(n), dtype=dtype, device=device)[:n].view(*shape)


class Workspace:
    def __init__(self, device, dtype, kernels=None):
        from engine.core.kernel_registry import EAGER
        self.device = device
        self.dtype = dtype
        self.k = kernels or EAGER   # fused per-particle kernels (engine.core.kernels)
        self._store: dict = {}
        self._owner: dict = {}     # (name, dtype) -> the operation that reserved it (None: fetched unreserved)
        self.grown: set = set()    # keys whose buffer had to grow after its reservation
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
            if buf is None:
                self._owner.setdefault(key, None)
            elif self._owner.get(key) is not None:
                self.grown.add(key)
            buf = torch.empty(headroom(n), dtype=dtype, device=self.device)     # (headroom: see there)
            self._store[key] = buf
        return buf[:n].view(*shape)

    def reserve(self, name: str, shape, dtype=None, owner: str | None = None) -> torch.Tensor:
        """Allocate buffer `name` for views up to `shape` now, owned by `owner` (an operation's
        name); a later `get` of at most this size returns a view of it."""
        t = self.get(name, shape, dtype)
        self._owner[(name, dtype or self.dtype)] = owner
        return t

    def nbytes_of(self, name: str, dtype=None) -> int:
        """Bytes of buffer `name` as allocated (0 if it is not)."""
        buf = self._store.get((name, dtype or self.dtype))
        return 0 if buf is None else buf.numel() * buf.element_size()

    def ledger(self) -> list:
        """[(name, dtype, owner, bytes)] of every buffer held; owner None: fetched by the step
        without a reservation."""
        return [(k[0], k[1], self._owner.get(k), b.numel() * b.element_size()) for k, b in self._store.items()]

    def zeros(self, name: str, shape, dtype=None) -> torch.Tensor:
        t = self.get(name, shape, dtype)
        t.zero_()
        return t

    def nbytes(self) -> int:
        return sum(b.numel() * b.element_size() for b in self._store.values())
