"""The native kernels (engine/native/*.c) as an optional extension: plain C, no Python or torch
headers; where it cannot be built the engine runs its torch implementations (engine.native).
-ffp-contract=off: no fused multiply-adds, so that a kernel rounds as its torch implementation
does on every CPU. Everything else is in pyproject.toml."""
from setuptools import Extension, setup

setup(ext_modules=[Extension("engine.native._native",
                             sources=["engine/native/cell_order.c", "engine/native/rod_bounce.c",
                                      "engine/native/cell_sums.c", "engine/native/rod_md.c"],
                             extra_compile_args=["-O3", "-fno-math-errno", "-ffp-contract=off"],
                             libraries=["m"], optional=True)])
