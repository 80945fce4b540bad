"""Random grid shift and cell binning (thesis L2680: shift every step for Galilean invariance).

The shift s is drawn uniformly in [0, a0)^3, equivalent to [-a0/2, a0/2) modulo a cell. A
particle at x lies in cell floor(x + s); `r = x + s - floor(x + s)` is its position inside the
cell, in [0, 1)^3. Using r (not x) for centres of mass and inertia tensors makes cells that
wrap across the periodic boundary consistent without any unwrapping.

Periodic directions use an *extended* index range: x in [0, L) gives floor(x + s) in [0, L+1],
so the grid has L + 2 layers and the per-cell sums of layers L, L+1 are folded onto layers 0, 1
(`Grid.fold`) and copied back (`Grid.mirror`) before they are gathered. This avoids a modulo
per particle in the hot path.

With slit walls (normal z, at z = 0 and z = Lz) the z direction is not periodic: there are
Lz + 1 cell layers, the first and the last cut by the walls; the wall parts of cut cells are
filled with ghost particles (`fill_wall_ghosts`).
With Lees-Edwards shear, particles whose shifted y lands in the top layer(s) are binned as the
image below the box: x - offset and v_x - shear_rate*Ly (thesis L6915).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from engine import native
from engine.core.errors import SimulationError
from engine.core.operation import Operation
from engine.fluid import rules
from engine.core.kernel_registry import kernel


class Grid:
    """Collision grid of a box of `cells` with optional slit walls normal to z."""

    def __init__(self, cells, walls: bool):
        self.cells = tuple(int(c) for c in cells)
        self.walls = walls
        Lx, Ly, Lz = self.cells
        self.periodic = (True, True, not walls)
        # index range per direction (extended by 2 layers where periodic, Lz + 1 layers in a slit)
        self.shape = (Lx + 2, Ly + 2, Lz + 2 if not walls else Lz + 1)
        nx, ny, nz = self.shape
        self.n_cells = nx * ny * nz
        self.n_physical = Lx * Ly * (Lz if not walls else Lz + 1)
        self.strides = (1, nx, nx * ny)

    def _view(self, t):
        nx, ny, nz = self.shape
        return t.view(*t.shape[:-1], nz, ny, nx)

    def fold(self, sums: torch.Tensor) -> torch.Tensor:
        """Add the extended layers onto their periodic images, then copy the totals back, so
        every index of a physical cell holds that cell's sum. sums: (..., n_cells), in place."""
        v = self._view(sums)
        for d, periodic in enumerate(self.periodic):
            if not periodic:
                continue
            L = self.cells[d]
            ax = v.dim() - 1 - d            # x is the last axis
            for k in (0, 1):
                v.select(ax, k).add_(v.select(ax, L + k))
        self.mirror(sums)
        return sums

    def mirror(self, t: torch.Tensor) -> torch.Tensor:
        """Copy physical layers 0, 1 into the extended layers L, L+1 (per-cell random numbers
        and derived per-cell quantities must agree on every index of a cell)."""
        v = self._view(t)
        for d, periodic in enumerate(self.periodic):
            if not periodic:
                continue
            L = self.cells[d]
            ax = v.dim() - 1 - d
            for k in (0, 1):
                v.select(ax, L + k).copy_(v.select(ax, k))
        return t

    def index_max(self, dtype, device) -> torch.Tensor:
        """Largest valid index per direction, (3, 1)."""
        key = (dtype, str(device))
        if getattr(self, "_imax_key", None) != key:
            self._imax = torch.tensor([[s - 1] for s in self.shape], dtype=dtype, device=device)
            self._imax_key = key
        return self._imax

    def physical_mask(self, device) -> torch.Tensor:
        """Bool (n_cells,) true on one index per physical cell (for cell statistics); built once
        per device."""
        key = str(device)
        if getattr(self, "_phys_key", None) == key:
            return self._phys
        m = torch.zeros(self.shape[::-1], dtype=torch.bool, device=device)
        Lx, Ly, Lz = self.cells
        m[: (Lz if not self.walls else Lz + 1), :Ly, :Lx] = True
        self._phys, self._phys_key = m.reshape(-1), key
        return self._phys


@dataclass
class Binning:
    cell: torch.Tensor      # (M,) int64 cell index of every collision particle
    r: torch.Tensor         # (3, M) position inside the cell, [0, 1)^3
    n_cells: int
    counts: torch.Tensor    # (n_cells,) particles per cell (fluid + ghosts), folded
    grid: Grid
    le_index: torch.Tensor | None = None   # particles binned as Lees-Edwards images
    le_dvx: float = 0.0
    sr: torch.Tensor | None = None         # (3, n_cells) sums of r, folded, where requested

    def cell_sum(self, values: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
        """Per-cell sums of (K, M) values, folded over the periodic images: (K, n_cells)."""
        if out is None:
            out = torch.zeros(values.shape[0], self.n_cells, dtype=values.dtype, device=values.device)
        else:
            out.zero_()
        out.index_add_(1, self.cell, values)
        return self.grid.fold(out)

    def gather(self, per_cell: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
        """Per-particle values of per-cell (K, n_cells) quantities: (K, M)."""
        if out is None:
            return per_cell.index_select(per_cell.dim() - 1, self.cell)
        return torch.index_select(per_cell, per_cell.dim() - 1, self.cell, out=out)


def bin_particles(x: torch.Tensor, shift: torch.Tensor, grid: Grid, ws,
                  le_offset: float = 0.0, le_dvx: float = 0.0, v: torch.Tensor | None = None,
                  position_sums: bool = False) -> Binning:
    """Bin collision particles at x (3, M) (fluid in the box, ghosts in the walls) into the
    shifted grid. With Lees-Edwards shear (le_dvx != 0) the image particles' v_x is shifted in
    place by -le_dvx; `unbin_lees_edwards` undoes it after the collision. `position_sums`: also
    the per-cell sums of r in the counting loop (Binning.sr; None under Lees-Edwards shear, whose
    image particles are re-binned afterwards)."""
    M = x.shape[1]
    Lx, Ly, Lz = grid.cells
    nx, ny, nz = grid.shape
    r = ws.get("bin_r", (3, M))
    cell = ws.get("bin_cell", (M,), torch.int64)
    counts = ws.zeros("bin_counts", (grid.n_cells,))
    s3 = shift.view(3, 1)
    cmax = grid.index_max(x.dtype, x.device)
    m = [float(n - 1) for n in grid.shape]
    shear = le_dvx != 0.0 or le_offset != 0.0
    sr = ws.zeros("bin_sr", (3, grid.n_cells)) if position_sums and not shear else None
    try:
        ws.k.bin_cells(x[0], x[1], x[2], shift[0], shift[1], shift[2], r[0], r[1], r[2], cell,
                       m[0], m[1], m[2], nx, nx * ny)
        if native.rows_take(r[0], r[1], r[2], counts):     # in C on CPUs (engine.native, cell_sums.c)
            native.count_cells(counts, sr, cell, r)
        else:
            ws.k.count_cells(counts, [] if sr is None else list(sr.unbind(0)), cell, r[0], r[1], r[2])
    except (RuntimeError, IndexError, ValueError):   # an index out of range: a NaN/Inf position
        raise SimulationError("a particle position is NaN/Inf or outside the box when binning "
                              "(likely cause: NaN velocities from dt too large or an extreme force)") from None
    le_index = None
    if shear:
        # particles whose shifted y lies in the top layer(s) are the images below the box
        le_index = torch.nonzero(x[1] + shift[1] >= Ly).squeeze(1)
        if le_index.numel():
            xs = x[:, le_index] + s3
            c = torch.minimum(torch.floor(xs).clamp(min=0.0), cmax)
            xi = xs[0] - le_offset
            xi = xi - Lx * torch.floor(xi / Lx)
            cx = torch.floor(xi).clamp(0, Lx - 1)
            r[0, le_index] = xi - cx
            moved = (cx + nx * c[1] + nx * ny * c[2]).to(torch.int64)
            counts.index_add_(0, cell.index_select(0, le_index), torch.ones_like(xi), alpha=-1)
            counts.index_add_(0, moved, torch.ones_like(xi))
            cell[le_index] = moved
            if v is not None and le_dvx != 0.0:
                v[0, le_index] -= le_dvx
    grid.fold(counts)
    if sr is not None:
        grid.fold(sr)
    return Binning(cell=cell, r=r, n_cells=grid.n_cells, counts=counts, grid=grid,
                   le_index=le_index, le_dvx=le_dvx, sr=sr)


# ---------------------------------------------------------------- plan operations
class GridShift(Operation):
    """Draw the random grid shift s in [0, a0)^3 for this step's collision cells (Ihle & Kroll's
    shift, which restores Galilean invariance; thesis L2680). Writes sim.shift; no buffers."""
    name = "grid_shift"

    def what(self):
        return "random grid shift in [0, a0)^3 (Galilean invariance, thesis L2680)"

    def __call__(self, sim):
        sim.shift = torch.rand(3, generator=sim.gen, dtype=sim.dtype, device=sim.device)


class BinCells(Operation):
    """Bin every particle (fluid and ghosts) into the shifted collision grid: its cell index and its
    position inside the cell, and the per-cell counts (with the position sums where the rule
    needs them, Rule.position_sums; Lees-Edwards images when sheared). Buffers: the cell index
    (N+G, int64), positions in the cell (3, N+G), counts (C)."""
    name = "bin_cells"

    def how(self):
        return ("the cell counts" + (" and position sums" if rules.get(self.scene.fluid.rule).position_sums else "")
                + " in C on the CPU (engine/native/cell_sums.c), the binning as a torch kernel"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "cell index and position inside the cell" + (", Lees-Edwards images" if self.s.le else "")

    def scratch(self):
        s = self.s
        out = {"bin_cell": ("cell index (N+G) int64", (s.M,), torch.int64),
               "bin_r": ("position in cell (3, N+G)", (3, s.M), None), "bin_counts": ("cell counts (C)", (s.C,), None)}
        if rules.get(self.scene.fluid.rule).position_sums and not s.le:
            out["bin_sr"] = ("sums of r (3, C)", (3, s.C), None)
        return out

    def __call__(self, sim):
        try:
            sim.bin()
        except SimulationError as exc:
            if sim.rods is not None and not all(bool(torch.isfinite(t).all()) for t in (
                    sim.rods.position, sim.rods.momentum, sim.rods.angular_momentum)):
                raise SimulationError(
                    f"step {sim.step_count + 1}: the rod state is NaN/Inf (and has spread to the fluid) "
                    f"(likely cause: too few rods.substeps for rods.epsilon = {sim.scene.rods.epsilon:g}, "
                    f"or dt too large)") from None
            raise SimulationError(f"step {sim.step_count + 1}: {exc}") from None


class SortByCell(Operation):
    """Reorder the fluid particles by collision cell (every scene.sort_interval() steps) so that a
    cell's particles are close in memory, in the stable order of their cell indices (a counting
    sort, engine.native.cell_order); rod clearances follow the permutation. Buffers: the
    permutation and the counting sort's cell offsets (N + C, int64), scratch (3, N)."""
    name = "sort_by_cell"

    def __init__(self, scene, sizes):
        super().__init__(scene, sizes)
        self.every = scene.sort_interval()

    def how(self):
        from engine import native
        return ("a counting sort in C on the CPU (engine/native/cell_order.c), torch's stable sort on a GPU"
                if native.runs_for(self.scene) else "")

    def what(self):
        return "reorder particles by cell for memory locality"

    def scratch(self):
        return {"sort_perm": ("permutation (N) int64", (self.s.N,), torch.int64),
                "sort_start": ("cell offsets of the counting sort (C + 1) int64", (self.s.C + 1,), torch.int64)}

    def held(self):
        return {"sort scratch (3, N)": 3 * self.s.N * self.s.isz}

    def when(self):
        return f"first step, then every {self.every} steps"

    def __call__(self, sim):
        if sim.step_count % self.every:
            return
        # the stable order of the cell indices: a counting sort (engine.native), or torch's stable
        # sort where the native library is not there, with the same permutation
        n, C = sim.n_fluid, sim.bins.grid.n_cells
        perm = native.cell_order(sim.bins.cell[:n], C, perm=sim.ws.get("sort_perm", (n,), torch.int64),
                                 start=sim.ws.get("sort_start", (C + 1,), torch.int64))
        for t in (sim.x_fluid, sim.v_fluid):
            for i in range(3):        # row by row: the fluid rows are views of a larger buffer
                t[i].copy_(t[i].index_select(0, perm))
        if sim.rods is not None:      # the rods' clearance bounds are per particle
            sim.rod_coupling.permute(perm)


@kernel
def bin_cells(x0, x1, x2, s0, s1, s2, r0, r1, r2, cell, m0: float, m1: float, m2: float,
              nx: int, nxy: int):
    """Shifted cell coordinates: c = floor(x + s) clamped to the index range [0, m] (guards float
    rounding at the edges), r = x + s - c (position inside the cell) and the linear
    extended-grid index cell = c0 + nx c1 + nxy c2 (int64)."""
    xs0, xs1, xs2 = x0 + s0, x1 + s1, x2 + s2
    c0 = torch.floor(xs0).clamp(0.0, m0)
    c1 = torch.floor(xs1).clamp(0.0, m1)
    c2 = torch.floor(xs2).clamp(0.0, m2)
    r0.copy_(xs0 - c0)
    r1.copy_(xs1 - c1)
    r2.copy_(xs2 - c2)
    cell.copy_(c0.to(torch.int64) + nx * c1.to(torch.int64) + nxy * c2.to(torch.int64))


@kernel(split=((0, 1), (2, 3, 4, 5)))
def count_cells(counts, sr, cell, r0, r1, r2):
    """Particles per cell index (counts zeroed by the caller; a NaN position gives an
    out-of-range index, which index_add_ refuses) and, where the rule needs them (sr: 3 rows,
    else an empty list), the sums of r in the same serial loop. Kept apart from the parallel
    bin_cells loop: one loop for both was slower (benchmarks/micro_kernels.py)."""
    counts.index_add_(0, cell, torch.ones_like(r0))
    for o, val in zip(sr, (r0, r1, r2)):
        o.index_add_(0, cell, val)


@kernel(split=((0,), (1, 2)))
def scatter_rows(out, cell, rows):
    """Per-cell sums: out[k] += rows[k] scattered by cell (lists of 1-D tensors). Row by row,
    1-D index_add_ is twice as fast as one (K, M) index_add_ along dim 1 (eager, measured)."""
    for o, val in zip(out, rows):
        o.index_add_(0, cell, val)


@kernel
def gather_rows(out, cell, table):
    """out[k] = table[k][cell] (lists of 1-D tensors)."""
    for o, t in zip(out, table):
        o.copy_(t.index_select(0, cell))
