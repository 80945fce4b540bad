"""The compile machinery of the step's fused kernels. The kernels themselves are plain torch
functions that live beside their physics and register with `@kernel` (engine.core.kernel_registry);
this module imports none of them.

Eager, each line is a separate pass over memory; with `run.compile: true` the same functions are
compiled by `torch.compile` (inductor: C++/OpenMP on CPU, Triton on CUDA) into single loops.
Kernels take one 1-D tensor per vector component ("rows" of the (3, N) layout) and per-cell
tables as lists of 1-D rows: inductor vectorises such loops well, and gathers
(`table[k].index_select(0, cell)`) and scatter sums (`out[k].index_add_(0, cell, value)`)
fuse into the same loop, so per-particle intermediates are never written to memory
(measured, L = 64, one core: AT+a sums 30 ms fused against 123 ms as rows + a (15, M)
index_add_; indexing a stacked (K, M) tensor inside a compiled function was several times
slower, hence the row lists). Random numbers come from the torch generator outside the
kernels, or from the counter-based `normal_rows` kernel (run.rng). Outputs are written into
preallocated tensors (arguments mutated in place): no large allocation per step.
"""
from __future__ import annotations

import functools

from engine.core.compiled_kernel import CompiledKernel  # noqa: F401  (also imported from here)
from engine.core.kernel_registry import EAGER, KERNELS, OPTIONS, SERIAL, SPLIT


@functools.lru_cache(maxsize=None)
def eager_kernels():
    """The plain (uncompiled) kernel set: the default wherever no set is passed."""
    return EAGER


# The counter-based draws (engine.core.random_numbers, registered with DRAW_OPTIONS): Threefry's
# 20 rounds make each word a deep graph in which every value is used twice, and inductor, inlining
# unrealised values, visits it again for every use (~65 000 node visits for normal_rows: 88 s to
# compile on the 2.0 GHz AVX2 VM). Realising every value of more than 4 operations cuts that to
# 23.5 s with the same loop speed; with 1.5 Threefry blocks per particle it compiles in 11.5 s and
# draws in 35 ns per particle (one thread). A serial kernel (kernel_registry) is compiled with one
# thread.
def _options(name: str):
    """The inductor options of one compiled kernel (its registered properties)."""
    if name in SERIAL:
        return {"cpp.threads": 1}
    return dict(OPTIONS[name]) if name in OPTIONS else None


class KernelSet:
    """The registered kernels compiled with torch.compile (dynamic shapes, so the particle count may
    change between calls without recompiling), each made on first use and kept. Compiled, the
    split kernels sum in one part per CPU thread (engine.core.parallel_scatter). A kernel is looked
    up when it is first called, so a module registered after the set was made is found."""
    compiled = True

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        try:
            fn = KERNELS[name]
        except KeyError:
            raise AttributeError(f"no kernel {name!r} is registered (is its module imported?)") from None
        made = CompiledKernel(fn, _options(name))
        if name in SPLIT:
            from engine.core.parallel_scatter import SplitScatter
            parallel = CompiledKernel(fn, {"cpp.threads": 1, "cpp_wrapper": True})
            made = SplitScatter(made, parallel, *SPLIT[name])
        setattr(self, name, made)
        return made


def make_kernels(compiled: bool = False):
    """The kernel set: the plain functions (EAGER), or a new set of their compiled versions."""
    return KernelSet() if compiled else EAGER
