"""One compiled function with its float arguments compiled in as constants (engine.core.kernels
compiles the registered kernels with it; the rods' MD compiles its own functions)."""
from __future__ import annotations

import torch


class CompiledKernel:
    """`torch.compile(fn, dynamic=True)` whose float arguments are compiled in as constants.

    With dynamic shapes, dynamo turns every float argument into a symbolic float that each call
    wraps in a 0-d tensor: ~14 us per float and call on the 2.0 GHz VM, e.g. 205 against 94 us for
    a kernel with 8 float arguments (benchmarks/call_overhead.py; the bounce-back and ghost kernels
    take 10-16). The kernels' floats are run constants (box, dt, mass, radius), so the first call,
    which compiles, specialises them (dynamo's specialize_float); should one change later, the
    recompilation then makes it symbolic, without this patch, so values that vary never recompile
    more than once. Only the first call is patched (a patch costs ~80 us per call): a variant
    compiled later (a single-point input, a new float value) has symbolic floats. A float that
    differs between two callers of one kernel belongs in a tensor argument."""

    def __init__(self, fn, options=None):
        self.fn = torch.compile(fn, dynamic=True, options=options)
        self._first = True

    def __call__(self, *args, **kwargs):
        if self._first:
            with torch._dynamo.config.patch(specialize_float=True):
                out = self.fn(*args, **kwargs)
            self._first = False
            return out
        return self.fn(*args, **kwargs)
