"""The engine's native kernels (plain C, engine/native/*.c), built by `pip install` as an optional
extension (setup.py) and called through ctypes on CPU tensors. Each has a torch implementation
that gives the same result bit for bit; it is used on GPUs, for CPU tensors the native call
cannot take, and where the library was not built (a machine without a C compiler), which is
said once.

- `cell_order(key, n_keys)`: the stable order of cell indices (a counting sort), the permutation
  that puts particles in cell order (engine.fluid.grid.SortByCell); torch: torch.sort(stable=True).
- `rod_bounce(...)`: the fluid's bounce-back on the rods in one pass (rod_bounce.c), for
  engine.rods.coupling.bounce_back_rods; torch: the search kernels and rod_bounce_hits there. The
  same arithmetic in the same type, summed in another order: equal to the rounding of the type.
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
                for f in (lib.mpcd_rod_bounce_f32, lib.mpcd_rod_bounce_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_void_p] * 6 + [ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64]
                                  + [ctypes.c_void_p] * 3 + [ctypes.c_int64] * 3 + [ctypes.c_void_p] * 4
                                  + [ctypes.c_double] * 10 + [ctypes.c_void_p, ctypes.c_int64]
                                  + [ctypes.c_double] * 6 + [ctypes.c_void_p] * 5)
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


def cell_order(key: torch.Tensor, n_keys: int) -> torch.Tensor:
    """The permutation (int64) that sorts the 1-D int64 `key` (values in [0, n_keys)) stably:
    equal to torch.sort(key, stable=True).indices."""
    lib = library() if key.device.type == "cpu" else None
    if lib is None or key.dtype != torch.int64 or key.dim() != 1 or not key.is_contiguous():
        return torch.sort(key, stable=True).indices
    n = key.numel()
    perm = torch.empty(n, dtype=torch.int64)
    start = torch.empty(int(n_keys) + 1, dtype=torch.int64)
    if lib.mpcd_cell_order(key.data_ptr(), n, int(n_keys), perm.data_ptr(), start.data_ptr()) != 0:
        raise ValueError(f"cell_order: a key outside [0, {n_keys})")
    return perm


def rod_bounce(x, v, subset, occupancy, pos, axis, vel, omega, constants, offsets, dt, mass, B1, beta, chi, length):
    """The bounce-back pass of rod_bounce.c on the fluid (x, v: (3, N) rows of one buffer, in
    place): `subset` the particles to test (None: every particle in a cell the occupancy lists),
    pos, axis, vel, omega the rods' (R, 3) centres, axes and rigid velocities, `constants` those
    of engine.rods.coupling.membership_constants, `offsets` the spheres' axial offsets. Returns
    (tested, clearance, bounced, dP, dL) as bounce_back_rods does; None where the native pass
    cannot take these tensors (then the torch path runs)."""
    lib = library()
    if lib is None or x.device.type != "cpu" or x.dtype not in (torch.float32, torch.float64):
        return None
    if x.stride(1) != 1 or v.stride(1) != 1 or occupancy.count.dtype != torch.int64:
        return None
    f = lib.mpcd_rod_bounce_f32 if x.dtype == torch.float32 else lib.mpcd_rod_bounce_f64
    n = x.shape[1]
    rows = [x[0], x[1], x[2], v[0], v[1], v[2]]
    rod = [t.to(x.dtype).contiguous() for t in (pos, axis, vel, omega)]
    count, start, rods = occupancy.count.contiguous(), occupancy.start.contiguous(), occupancy.rods.contiguous()
    sub = None if subset is None else subset.to(torch.int64).contiguous()
    m_max = n if sub is None else sub.numel()
    near = torch.empty(m_max, dtype=torch.int64)
    clear = torch.empty(m_max, dtype=x.dtype)
    R = pos.shape[0]
    dP = torch.zeros(R, 3, dtype=torch.float64)
    dL = torch.zeros(R, 3, dtype=torch.float64)
    nb = torch.zeros(1, dtype=torch.int64)
    off = torch.tensor(list(offsets), dtype=torch.float64)
    got = f(*(t.data_ptr() for t in rows), n, 0 if sub is None else sub.data_ptr(), 0 if sub is None else sub.numel(),
            count.data_ptr(), start.data_ptr(), rods.data_ptr(), *occupancy.dims, *(t.data_ptr() for t in rod),
            *(float(c) for c in constants), off.data_ptr(), off.numel(), float(dt), float(mass), float(B1),
            float(beta), float(chi), float(length), near.data_ptr(), clear.data_ptr(), dP.data_ptr(), dL.data_ptr(),
            nb.data_ptr())
    if got == -2:
        from engine.core.errors import SimulationError
        raise SimulationError("a fluid position is NaN/Inf near the rods (likely cause: rods or fluid blew up -- "
                              "too few MD substeps for rods.epsilon, or dt too large)")
    if got < 0:
        raise ValueError("rod_bounce: a subset index outside the fluid")
    return near[:got], clear[:got], int(nb[0]), dP.to(x.dtype), dL.to(x.dtype)
