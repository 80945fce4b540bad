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
- `rods_containing(...)`: the particles inside a rod and their rod (rod_bounce.c, the bounce
  pass's search), for engine.rods.coupling.repair_overlaps; torch: occupancy.near and
  inside_rods. The same result.
- `at_sums`, `at_finish`, `at_a_sums`, `at_a_finish`: MPCD-AT's and MPCD-AT+a's two passes over
  the particles (cell_sums.c), for engine.fluid.at.collide_at and at_a.collide_at_a; torch: the
  fused kernels of the same names there.
  The same arithmetic, the sums in particle order: equal to the rounding of the type.
- `srd_sums`, `srd_rotate`: SRD's two passes (cell_sums.c), for engine.fluid.srd; torch: the
  kernels scatter_rows and srd_rotate there. Rotation: the same arithmetic; sums to the rounding.
- `count_cells`, `extended_sides`, `extended_colliding`, `extended_sums`, `extended_restore_sums`: the binning's count
  (with the position sums) and the extended rule's particle sums (cell_sums.c), for
  engine.fluid.grid.bin_particles and engine.fluid.extended; torch: the kernels of the same names
  there. Counts exact, sums to the rounding of the type.
- `rod_md(...)`: the rods' K MD substeps of one step (rod_md.c), for engine.rods.md.FusedRodMD
  without one-body forces; torch: md_substep there. `rod_ghost_impulse`: the rod ghosts'
  momentum to their rods (rod_md.c), for engine.rods.coupling.ghost_momentum_to_rods. The same formulas, the force sums in pair
  order: equal to the rounding of the sums.
"""
from __future__ import annotations

import ctypes
import glob
import os
import warnings

import torch

_LIB = None
_TRIED = False
# cell_sums.c's passes of the signature (M, cell, k row and table pointers, C): name -> k
_CELL_PASSES = {"at_sums": 7, "at_finish": 7, "at_a_sums": 10, "at_a_finish": 18, "count_cells": 1,
                "count_cells_sr": 5, "extended_sides": 13, "extended_sums": 7, "extended_count": 1,
                "extended_select": 14, "srd_sums": 4}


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
                for name, k in _CELL_PASSES.items():      # (M, cell, k pointers, C)
                    for suffix in ("f32", "f64"):
                        f = getattr(lib, f"mpcd_{name}_{suffix}")
                        f.restype = ctypes.c_int64
                        f.argtypes = [ctypes.c_int64, ctypes.c_void_p] + [ctypes.c_void_p] * k + [ctypes.c_int64]
                for f in (lib.mpcd_extended_restore_sums_f32, lib.mpcd_extended_restore_sums_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_int64] + [ctypes.c_void_p] * 2 + [ctypes.c_int64]
                                  + [ctypes.c_void_p] * 10 + [ctypes.c_int64])
                for f in (lib.mpcd_rods_containing_f32, lib.mpcd_rods_containing_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_void_p] * 3 + [ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64]
                                  + [ctypes.c_void_p] * 3 + [ctypes.c_int64] * 3 + [ctypes.c_void_p] * 2
                                  + [ctypes.c_double] * 10 + [ctypes.c_void_p] * 2)
                for f in (lib.mpcd_rod_bounce_f32, lib.mpcd_rod_bounce_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_void_p] * 6 + [ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64]
                                  + [ctypes.c_void_p] * 3 + [ctypes.c_int64] * 3 + [ctypes.c_void_p] * 4
                                  + [ctypes.c_double] * 10 + [ctypes.c_void_p, ctypes.c_int64]
                                  + [ctypes.c_double] * 6 + [ctypes.c_void_p] * 5)
                for f in (lib.mpcd_srd_rotate_f32, lib.mpcd_srd_rotate_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_int64] + [ctypes.c_void_p] * 6 + [ctypes.c_int64]
                                  + [ctypes.c_double] * 3)
                for f in (lib.mpcd_rod_ghost_impulse_f32, lib.mpcd_rod_ghost_impulse_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_int64] + [ctypes.c_void_p] * 12 + [ctypes.c_int64]
                                  + [ctypes.c_double] * 7)
                for f in (lib.mpcd_rod_md_f32, lib.mpcd_rod_md_f64):
                    f.restype = ctypes.c_int64
                    f.argtypes = ([ctypes.c_int64] * 2 + [ctypes.c_void_p] * 9 + [ctypes.c_int64, ctypes.c_void_p,
                                  ctypes.c_int64] + [ctypes.c_double] * 8 + [ctypes.c_int64] * 5
                                  + [ctypes.c_void_p] * 2)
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


def runs_for(scene) -> bool:
    """Whether a scene's operations run their C passes: a CPU run, and the library built."""
    return str(scene.run.device) == "cpu" and available()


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


def takes(x: torch.Tensor, v: torch.Tensor) -> bool:
    """Whether the native rod passes take the fluid rows x, v (3, N): CPU, float32 or float64,
    each row contiguous, and the library built."""
    return (x.device.type == "cpu" and x.dtype in (torch.float32, torch.float64) and v.dtype == x.dtype
            and x.stride(1) == 1 and v.stride(1) == 1 and library() is not None)


_OFFSETS = {}


def _offsets(offsets) -> torch.Tensor:
    key = tuple(float(o) for o in offsets)
    if key not in _OFFSETS:
        _OFFSETS[key] = torch.tensor(key, dtype=torch.float64)
    return _OFFSETS[key]


def rod_bounce(x, v, subset, occupancy, pos, axis, vel, omega, constants, offsets, dt, mass, B1, beta, chi, length,
               out=None):
    """The bounce-back pass of rod_bounce.c on the fluid (x, v: (3, N) rows, in place; `takes`
    must hold): `subset` the particles to test (None: every particle in a cell the occupancy
    lists), pos, axis, vel, omega the rods' (R, 3) centres, axes and rigid velocities,
    `constants` those of engine.rods.coupling.membership_constants, `offsets` the spheres' axial
    offsets, `out` an int64 and an x.dtype buffer of at least the tested count (N or the
    subset's) for the tested particles and their clearances. Returns (tested, clearance, bounced,
    dP, dL) as bounce_back_rods does."""
    lib = library()
    f = lib.mpcd_rod_bounce_f32 if x.dtype == torch.float32 else lib.mpcd_rod_bounce_f64
    n = x.shape[1]
    rod = [t.to(x.dtype).contiguous() for t in (pos, axis, vel, omega)]
    count, start, rods = occupancy.count.contiguous(), occupancy.start.contiguous(), occupancy.rods.contiguous()
    sub = None if subset is None else subset.to(torch.int64).contiguous()
    m_max = n if sub is None else sub.numel()
    if out is None or out[0].numel() < m_max or out[1].numel() < m_max:
        out = (torch.empty(m_max, dtype=torch.int64), torch.empty(m_max, dtype=x.dtype))
    near, clear = out
    dPL = torch.zeros(2, pos.shape[0], 3, dtype=torch.float64)
    nb = ctypes.c_int64(0)
    off = _offsets(offsets)
    got = f(x[0].data_ptr(), x[1].data_ptr(), x[2].data_ptr(), v[0].data_ptr(), v[1].data_ptr(), v[2].data_ptr(), n,
            0 if sub is None else sub.data_ptr(), 0 if sub is None else sub.numel(),
            count.data_ptr(), start.data_ptr(), rods.data_ptr(), *occupancy.dims, *(t.data_ptr() for t in rod),
            *(float(c) for c in constants), off.data_ptr(), off.numel(), float(dt), float(mass), float(B1),
            float(beta), float(chi), float(length), near.data_ptr(), clear.data_ptr(), dPL[0].data_ptr(),
            dPL[1].data_ptr(), ctypes.byref(nb))
    if got == -2:
        raise _not_finite()
    if got < 0:
        raise ValueError("rod_bounce: a subset index outside the fluid")
    dPL = dPL.to(x.dtype)
    return near[:got], clear[:got], int(nb.value), dPL[0], dPL[1]


def _not_finite():
    from engine.core.errors import SimulationError
    return SimulationError("a fluid position is NaN/Inf near the rods (likely cause: rods or fluid blew up -- "
                           "too few MD substeps for rods.epsilon, or dt too large)")


def rods_containing(x, subset, occupancy, pos, axis, constants):
    """The particles (columns of x (3, N), `takes` must hold; `subset` the ones to test, None:
    all) inside a rod, and their rod (the first the occupancy lists for the particle's cell):
    (idx, rod), int64, in the order tested."""
    lib = library()
    f = lib.mpcd_rods_containing_f32 if x.dtype == torch.float32 else lib.mpcd_rods_containing_f64
    n = x.shape[1]
    pos, axis = pos.to(x.dtype).contiguous(), axis.to(x.dtype).contiguous()
    count, start, rods = occupancy.count.contiguous(), occupancy.start.contiguous(), occupancy.rods.contiguous()
    sub = None if subset is None else subset.to(torch.int64).contiguous()
    m_max = n if sub is None else sub.numel()
    out = torch.empty(2, m_max, dtype=torch.int64)
    got = f(x[0].data_ptr(), x[1].data_ptr(), x[2].data_ptr(), n, 0 if sub is None else sub.data_ptr(),
            0 if sub is None else sub.numel(), count.data_ptr(), start.data_ptr(), rods.data_ptr(), *occupancy.dims,
            pos.data_ptr(), axis.data_ptr(), *(float(c) for c in constants), out[0].data_ptr(), out[1].data_ptr())
    if got == -2:
        raise _not_finite()
    if got < 0:
        raise ValueError("rods_containing: a subset index outside the fluid")
    return out[0, :got], out[1, :got]


def _same_length(n: int, *rows):
    """The C passes read n values of every row: refuse a shorter or longer one (the torch kernels
    would fail on it too)."""
    for t in rows:
        if t.dim() != 1 or t.shape[0] != n:
            raise ValueError(f"engine.native: a row of {tuple(t.shape)} where {n} values were expected")


def rows_take(*rows) -> bool:
    """Whether the native cell passes take these 1-D tensors: CPU, one float type (float32 or
    float64), contiguous, and the library built."""
    t = rows[0]
    return (t.device.type == "cpu" and t.dtype in (torch.float32, torch.float64)
            and all(r.dtype == t.dtype and r.is_contiguous() for r in rows) and library() is not None)


def _cell_pass(name, cell, rows, table, C):
    """Call cell_sums.c's mpcd_<name>_<f32|f64>(M, cell, *rows, *table, C): `rows` the 1-D
    particle rows (M values each, the cell index's length), `table` the per-cell tensors with
    the number of C-long rows each must hold (contiguous), the type that of the first row."""
    lib = library()
    dtype = rows[0].dtype if rows else table[0][0].dtype
    f = getattr(lib, f"mpcd_{name}_{'f32' if dtype == torch.float32 else 'f64'}")
    M = cell.shape[0]
    if cell.dtype != torch.int64 or cell.dim() != 1:
        raise ValueError(f"engine.native: a cell index of {cell.dtype} {tuple(cell.shape)} where a 1-D int64 was expected")
    _same_length(M, *rows)
    for t in rows:
        if t.dtype != dtype or not t.is_contiguous():
            raise ValueError(f"engine.native: a particle row of {t.dtype} where contiguous {dtype} was expected")
    for t, k in table:
        if not t.is_contiguous() or t.dtype != dtype or t.shape[-1] != C or t.numel() != k * C:
            raise ValueError(f"engine.native: a cell table of {tuple(t.shape)} {t.dtype} where {k} "
                             f"contiguous rows of {C} cells in {dtype} were expected")
    cell = cell.contiguous()
    if f(M, cell.data_ptr(), *(t.data_ptr() for t in rows), *(t.data_ptr() for t, _ in table), C) != 0:
        raise ValueError(f"{name}: a cell index outside [0, {C})")


def count_cells(counts, sr, cell, r):
    """The binning's per-cell count (engine.fluid.grid.count_cells): counts (C,) += 1 per
    particle, and where sr (3, C) is given, sr += r (r: 3 rows of M); both added to."""
    if sr is None:
        _cell_pass("count_cells", cell, [], [(counts, 1)], counts.shape[0])
    else:
        _cell_pass("count_cells_sr", cell, list(r), [(counts, 1), (sr, 3)], counts.shape[0])


def srd_sums(out, cell, v):
    """SRD's per-cell velocity sums (engine.fluid.srd.collide_srd): out (3, C) += v (3 rows of M)."""
    _cell_pass("srd_sums", cell, list(v), [(out, 3)], out.shape[1])


def srd_rotate(v, cell, u, axis, cos_a, sin_a):
    """SRD's rotation, eq. (3.2) (engine.fluid.srd.srd_rotate): v (3 rows of M, in place) <- u +
    R(n, alpha)(v - u), u and axis (3, C) contiguous per-cell tables of v's type."""
    lib = library()
    dtype = v[0].dtype
    f = lib.mpcd_srd_rotate_f32 if dtype == torch.float32 else lib.mpcd_srd_rotate_f64
    M, C = cell.shape[0], u.shape[1]
    _same_length(M, *v)
    for t in (u, axis):
        if t.shape != (3, C) or not t.is_contiguous() or t.dtype != dtype:
            raise ValueError(f"srd_rotate: a cell table of {tuple(t.shape)} {t.dtype} where contiguous (3, {C}) "
                             f"{dtype} was expected")
    if any(t.dtype != dtype or not t.is_contiguous() for t in v):
        raise ValueError("srd_rotate: contiguous velocity rows of one type expected")
    cell = cell.contiguous()
    if f(M, cell.data_ptr(), *(t.data_ptr() for t in v), u.data_ptr(), axis.data_ptr(), C, float(cos_a),
         float(sin_a), 1.0 - float(cos_a)) != 0:
        raise ValueError(f"srd_rotate: a cell index outside [0, {C})")


def extended_sides(out, cell, r, v, inA, wn, e, xcn):
    """The extended rule's halves and their sums (engine.fluid.extended: extended_sides and
    extended_side_sums in one pass): inA, wn (M,) written; out (3, C) += [inA, inA w_n, w_n];
    e (3 rows of C) the cells' plane normals, xcn (C,) their offsets."""
    _cell_pass("extended_sides", cell, [*r, *v, inA, wn], [*((t, 1) for t in e), (xcn, 1), (out, 3)],
               out.shape[1])


def extended_colliding(cell, chi, slot, inA, wn, r):
    """The particles of the extended rule's colliding cells (chi (C,) uint8 nonzero), in
    particle order, gathered with their cell's slot (slot (C,) int64), half flag, w_n and r:
    (idx, cs, ins, wns, rs), as torch.nonzero of the cells' flags gathered by cell, then
    extended.extended_gather. One pass to count them, one to gather."""
    lib = library()
    dtype = inA.dtype
    sfx = "f32" if dtype == torch.float32 else "f64"
    M, C = cell.shape[0], chi.shape[0]
    _same_length(M, inA, wn, *r)
    _same_length(C, slot)
    if chi.dtype != torch.uint8 or slot.dtype != torch.int64 or cell.dtype != torch.int64 or any(
            t.dtype != dtype or not t.is_contiguous() for t in (inA, wn, *r)):
        raise ValueError("extended_colliding: an int64 cell index, uint8 cell flags, int64 slots and contiguous rows "
                         "of one type expected")
    cell, chi, slot = cell.contiguous(), chi.contiguous(), slot.contiguous()
    m = getattr(lib, f"mpcd_extended_count_{sfx}")(M, cell.data_ptr(), chi.data_ptr(), C)
    if m < 0:
        raise ValueError(f"extended_colliding: a cell index outside [0, {C})")
    idx, cs = torch.empty(m, dtype=torch.int64), torch.empty(m, dtype=torch.int64)
    ins, wns, rs = torch.empty(m, dtype=dtype), torch.empty(m, dtype=dtype), torch.empty(3, m, dtype=dtype)
    got = getattr(lib, f"mpcd_extended_select_{sfx}")(
        M, cell.data_ptr(), chi.data_ptr(), slot.data_ptr(), inA.data_ptr(), wn.data_ptr(),
        *(t.data_ptr() for t in r), idx.data_ptr(), cs.data_ptr(), ins.data_ptr(), wns.data_ptr(),
        rs[0].data_ptr(), rs[1].data_ptr(), rs[2].data_ptr(), C)
    if got != m:
        raise ValueError(f"extended_colliding: a cell index outside [0, {C})")
    return idx, cs, ins, wns, rs


def extended_sums(out, cs, ins, wns, mb, rs):
    """The colliding cells' 17 sums of the extended rule with the angular-momentum correction
    (engine.fluid.extended.extended_sums): out (17, K) added to, cs (m,) the particles' slots."""
    _cell_pass("extended_sums", cs, [ins, wns, mb, *rs], [(out, 17)], out.shape[1])


def extended_restore_sums(out, cs, idx, v, rs, vold):
    """The kinetic-energy restoration's 7 sums (engine.fluid.extended.extended_restore_sums):
    out (7, K) added to; cs, idx (m,) the slots and indices of the colliding particles; v: 3 rows
    of N (read at idx); rs, vold: 3 rows of m."""
    lib = library()
    dtype = out.dtype
    f = lib.mpcd_extended_restore_sums_f32 if dtype == torch.float32 else lib.mpcd_extended_restore_sums_f64
    m, K, N = cs.shape[0], out.shape[1], v[0].shape[0]
    _same_length(m, idx, *rs, *vold)
    _same_length(N, *v)
    rows = [*v, *rs, *vold]
    if not out.is_contiguous() or out.shape[0] != 7 or any(t.dtype != dtype or not t.is_contiguous() for t in rows):
        raise ValueError("extended_restore_sums: contiguous rows and a (7, K) table of one type expected")
    cs, idx = cs.contiguous(), idx.contiguous()
    if f(m, cs.data_ptr(), idx.data_ptr(), N, *(t.data_ptr() for t in rows), out.data_ptr(), K) != 0:
        raise ValueError(f"extended_restore_sums: a slot outside [0, {K}) or an index outside [0, {N})")


def at_a_sums(out, cell, r, v, dv):
    """MPCD-AT+a's cell sums (engine.fluid.at_a.at_a_sums): out (15, C) contiguous, added to;
    cell (M,) int64; r, v, dv: 3 rows each of M values."""
    _cell_pass("at_a_sums", cell, [*r, *v, *dv], [(out, 15)], out.shape[1])


def at_a_finish(v, dv, r, cell, g):
    """MPCD-AT+a's new velocities (engine.fluid.at_a.at_a_finish): v (3 rows of M) <- dv + W +
    omega x (r - x_xi), g the 9 per-cell rows [W, omega, x_xi] of C values."""
    _cell_pass("at_a_finish", cell, [*v, *dv, *r], [(t, 1) for t in g], g[0].shape[0])


def at_sums(out, cell, v, dv):
    """MPCD-AT's cell sums (engine.fluid.at.at_sums): out (3, C) contiguous, added to; cell (M,)
    int64; v, dv: 3 rows each of M values."""
    _cell_pass("at_sums", cell, [*v, *dv], [(out, 3)], out.shape[1])


def at_finish(v, dv, cell, mean):
    """MPCD-AT's new velocities (engine.fluid.at.at_finish): v (3 rows of M) <- dv + mean[cell],
    mean (3, C) contiguous."""
    _cell_pass("at_finish", cell, [*v, *dv], [(mean, 3)], mean.shape[1])


def md_takes(state) -> bool:
    """Whether the native MD substeps take a rod state: CPU, float32 or float64, and the library
    built."""
    p = state.position
    return p.device.type == "cpu" and p.dtype in (torch.float32, torch.float64) and library() is not None


def rod_md(state, offsets, i, j, x_ref, K, h, epsilon, radius, box, periodic, walls, constraint, work=None):
    """K MD substeps of length h (rod_md.c) on `state` (engine.rods.rigid_body.RodState, its
    force and torque those at the first substep's start; `md_takes` must hold): WCA over the
    sphere pairs (i, j) (int64, the valid ones only), slit walls, the midplane constraint.
    offsets: the spheres' axial offsets (float64); x_ref (S, 3) float64 the Verlet list's
    reference centres; work: a float64 buffer of >= 6 S values. Updates the state's position, axis,
    momenta, force and torque and returns (energy, least squared pair distance, largest squared
    sphere displacement from x_ref), floats."""
    lib = library()
    st = state
    dt = st.position.dtype
    f = lib.mpcd_rod_md_f32 if dt == torch.float32 else lib.mpcd_rod_md_f64
    R, n = st.position.shape[0], offsets.shape[0]
    S = R * n
    rows = []
    for name in ("position", "axis", "momentum", "angular_momentum", "force", "torque"):
        t = getattr(st, name)
        if t.dtype != dt or not t.is_contiguous() or t.shape != (R, 3):
            t = t.to(dt).reshape(R, 3).contiguous()
            setattr(st, name, t)
        rows.append(t)
    off = offsets.to(torch.float64).contiguous()
    xr = x_ref.to(torch.float64).contiguous()
    if xr.shape != (S, 3):
        raise ValueError(f"rod_md: x_ref of {tuple(xr.shape)} where ({S}, 3) was expected")
    i, j = i.to(torch.int64).contiguous(), j.to(torch.int64).contiguous()
    if work is None or work.numel() < 6 * S or work.dtype != torch.float64:
        work = torch.empty(6 * S, dtype=torch.float64)
    out = torch.empty(3, dtype=torch.float64)
    got = f(R, n, *(t.data_ptr() for t in rows), off.data_ptr(), i.data_ptr(), j.data_ptr(), i.numel(),
            xr.data_ptr(), int(K), float(h), float(st.mass), float(st.I_perp), float(epsilon), float(radius),
            *(float(b) for b in box), *(int(bool(p)) for p in periodic), int(bool(walls)), int(bool(constraint)),
            work.data_ptr(), out.data_ptr())
    if got < 0:
        raise ValueError(f"rod_md: a pair index outside the {S} spheres")
    return float(out[0]), float(out[1]), float(out[2])


def rod_ghost_impulse(out, x, v_before, v_after, rod, pos, mass, box, periodic):
    """The rod ghosts' momentum and angular momentum change to their rods (rod_md.c; the torch
    kernel engine.rods.coupling.rod_ghost_impulse): out (6, R) added to; x, v_before, v_after:
    3 rows of G (one type, contiguous rows); rod (G,) int64; pos (R, 3)."""
    lib = library()
    dtype = out.dtype
    f = lib.mpcd_rod_ghost_impulse_f32 if dtype == torch.float32 else lib.mpcd_rod_ghost_impulse_f64
    G, R = rod.shape[0], out.shape[1]
    rows = [*x, *v_before, *v_after]
    _same_length(G, *rows)
    if out.shape[0] != 6 or not out.is_contiguous() or any(t.dtype != dtype or not t.is_contiguous() for t in rows):
        raise ValueError("rod_ghost_impulse: contiguous ghost rows and a (6, R) table of one type expected")
    p = pos.to(dtype).contiguous()
    rod = rod.to(torch.int64).contiguous()
    flags = [1.0 if q else 0.0 for q in periodic]
    if f(G, rod.data_ptr(), *(t.data_ptr() for t in rows), p.data_ptr(), out.data_ptr(), R, float(mass),
         *(float(b) for b in box), *flags) != 0:
        raise ValueError(f"rod_ghost_impulse: a rod index outside [0, {R})")
