"""The engine's native kernels (plain C, engine/native/*.c), built by `pip install` as an optional
extension (setup.py) and called through ctypes on CPU tensors. Each has a torch implementation
that gives the same result bit for bit; it is used on GPUs, for CPU tensors the native call
cannot take, and where the library was not built (a machine without a C compiler), which is
said once.

- `cell_order(key, n_keys)`: the stable order of cell indices (a counting sort), the permutation
  that puts particles in cell order (engine.fluid.grid.SortByCell); torch: torch.sort(stable=True).
"""
from __future__ import annotations

import ctypes
import glob
import os
import warnings

import torch

_LIB = None
_TRIED = False


def library():
    """The loaded native library, or None (then said once)."""
    global _LIB, _TRIED
    if not _TRIED:
        _TRIED = True
        here = os.path.dirname(os.path.abspath(__file__))
        paths = sorted(glob.glob(os.path.join(here, "_native*.so")) + glob.glob(os.path.join(here, "_native*.pyd")))
        if os.environ.get("MPCD_NATIVE", "1") == "0":
            paths = []
        for p in paths:
            try:
                lib = ctypes.CDLL(p)
                lib.mpcd_cell_order.restype = ctypes.c_int64
                lib.mpcd_cell_order.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64,
                                                ctypes.c_void_p, ctypes.c_void_p]
                _LIB = lib
                break
            except OSError:
                continue
        if _LIB is None and os.environ.get("MPCD_NATIVE", "1") != "0":
            warnings.warn("engine.native: the native library was not built (no C compiler at `pip install`?); "
                          "the torch implementations run instead (the same results, slower sorting)",
                          RuntimeWarning, stacklevel=2)
    return _LIB


def available() -> bool:
    return library() is not None


def cell_order(key: torch.Tensor, n_keys: int, perm: torch.Tensor | None = None,
               start: torch.Tensor | None = None) -> torch.Tensor:
    """The permutation (int64) that sorts the 1-D int64 `key` (values in [0, n_keys)) stably:
    equal to torch.sort(key, stable=True).indices. `perm` (n) and `start` (n_keys + 1), int64,
    contiguous: buffers for the native call to fill (the result is then a view of `perm`)."""
    lib = library() if key.device.type == "cpu" else None
    if lib is None or key.dtype != torch.int64 or key.dim() != 1 or not key.is_contiguous():
        return torch.sort(key, stable=True).indices
    n = key.numel()
    perm = torch.empty(n, dtype=torch.int64) if perm is None else perm[:n]
    start = torch.empty(int(n_keys) + 1, dtype=torch.int64) if start is None else start[:int(n_keys) + 1]
    if lib.mpcd_cell_order(key.data_ptr(), n, int(n_keys), perm.data_ptr(), start.data_ptr()) != 0:
        raise ValueError(f"cell_order: a key outside [0, {n_keys})")
    return perm
