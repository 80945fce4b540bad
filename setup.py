"""The native kernels (engine/native/*.c) as an optional extension: plain C, no Python or torch
headers; where it cannot be built the engine runs its torch implementations (engine.native).
Everything else is in pyproject.toml."""
from setuptools import Extension, setup

setup(ext_modules=[Extension("engine.native._native", sources=["engine/native/cell_order.c"],
                             extra_compile_args=["-O3", "-fno-math-errno"], optional=True)])
