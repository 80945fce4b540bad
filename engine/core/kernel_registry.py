"""The registry of the step's fused kernels: each physics module marks its kernels with
`@kernel` beside the physics they compute; engine.core.kernels compiles what is registered.

A kernel is a plain torch function over 1-D rows (engine.core.kernels' module docstring). Its
properties, stated where it is defined:
- `serial`: it scatters (index_add_) into per-cell or per-rod sums. Compiled for a CPU, a parallel
  loop makes inductor use atomic float adds (474 ms against 24 ms serial for AT+a's 15 sums at
  L = 64 on 2 threads, measured), so it is compiled single-threaded (inductor cpp.threads = 1; no
  effect on CUDA, whose atomics are fast).
- `split = (outputs, inputs)`: a serial kernel that runs one part per CPU thread
  (engine.core.parallel_scatter.SplitScatter): the positions of its accumulated outputs and of its
  per-particle inputs.
- `options`: other inductor options (the counter-based draws realise deep values:
  engine.core.random_numbers).

This module imports nothing of the engine, so physics modules and the compile machinery both
depend on it and on nothing of each other.
"""
from __future__ import annotations

import types

#: name -> the plain function
KERNELS: dict = {}
#: names of the serial kernels
SERIAL: set = set()
#: name -> (output positions, per-particle input positions) of the split serial kernels
SPLIT: dict = {}
#: name -> inductor options besides cpp.threads
OPTIONS: dict = {}


def kernel(fn=None, *, serial: bool = False, split: tuple | None = None, options: dict | None = None):
    """Register `fn` as a kernel (as `@kernel` or `@kernel(serial=True, ...)`); returns `fn`."""
    def add(f):
        name = f.__name__
        if name in KERNELS and KERNELS[name] is not f:
            raise ValueError(f"kernel {name!r} is registered twice ({KERNELS[name].__module__}, {f.__module__})")
        KERNELS[name] = f
        if serial or split:
            SERIAL.add(name)
        if split:
            SPLIT[name] = split
        if options:
            OPTIONS[name] = dict(options)
        return f
    return add(fn) if fn is not None else add


class _Eager(types.SimpleNamespace):
    """The plain kernels by name, looked up at call time (the default kernel set)."""
    compiled = False

    def __getattr__(self, name):
        try:
            return KERNELS[name]
        except KeyError:
            raise AttributeError(f"no kernel {name!r} is registered (is its module imported?)") from None


#: the plain (uncompiled) kernels: what a physics function uses when it is given no kernel set
EAGER = _Eager()
