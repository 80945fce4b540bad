"""Counter-based Gaussian random numbers for the per-particle thermal draws.

torch's CPU generator draws normals at ~5 ns each in float32 and ~18 ns in float64 (measured on
the project VM), which makes the thermal draws of MPCD-AT and AT+a the largest single cost of a
step. A counter-based generator computes random number i of a call as a pure function of
(key, i), so it can be fused into one compiled loop (inductor C++/OpenMP on CPU, Triton on
CUDA) with no generator state to carry between threads.

Generator: the "squares" counter-based RNG of B. Widynski (2020, arXiv:2004.06278), 64-bit
output version (five rounds of squaring with a 32-bit rotation), which passes BigCrush. Each
particle uses counters 2i and 2i+1: four 32-bit uniforms, three normals by the Box-Muller
transform. Uniforms and the transform are evaluated in float32 even for float64 runs (the
dynamics is float64; the noise needs no more than 32 bits: tails reach 6.7 sigma). A call's
key is derived from (seed, call number) by splitmix64 and forced odd, so different calls,
different steps and different seeds draw independent streams; the call number is part of the
checkpoint, so a resumed run draws the same numbers.
"""
from __future__ import annotations

import math

import torch

_M32 = 0xFFFFFFFF
_M64 = (1 << 64) - 1


def _rot32(x):
    """Swap the 32-bit halves of int64 x (the arithmetic >> of int64 is masked to be logical)."""
    return ((x >> 32) & _M32) | (x << 32)


def squares64(ctr, key):
    """Widynski's squares64: 64 random bits per (counter, key); int64 arithmetic wraps mod 2^64."""
    x = ctr * key
    y = x
    z = y + key
    x = _rot32(x * x + y)
    x = _rot32(x * x + z)
    x = _rot32(x * x + y)
    t = x * x + z
    x = _rot32(t)
    return t ^ (((x * x + y) >> 32) & _M32)


def normal_rows(o0, o1, o2, key, scale: float):
    """Fill three 1-D tensors with scale * N(0, 1), number i from counters 2i, 2i+1 under `key`
    (0-d int64 tensor). Written in plain torch ops so that torch.compile fuses it into one loop
    (engine.core.kernels)."""
    i = torch.arange(o0.shape[0], dtype=torch.int64, device=o0.device)
    a = squares64(2 * i, key)
    b = squares64(2 * i + 1, key)
    s = 2.0 ** -32
    ua = ((a & _M32) + 1).to(torch.float32) * s                 # (0, 1]
    pa = ((a >> 32) & _M32).to(torch.float32) * (2.0 * math.pi * s)
    ub = ((b & _M32) + 1).to(torch.float32) * s
    pb = ((b >> 32) & _M32).to(torch.float32) * (2.0 * math.pi * s)
    ra = torch.sqrt(-2.0 * torch.log(ua)) * scale
    o0.copy_(ra * torch.cos(pa))
    o1.copy_(ra * torch.sin(pa))
    o2.copy_(torch.sqrt(-2.0 * torch.log(ub)) * torch.cos(pb) * scale)


def normal_row(o, key, scale: float):
    """Fill one 1-D tensor with scale * N(0, 1), number i from counter i under `key` (one
    Box-Muller value per 64-bit draw: radius from the low, phase from the high 32 bits)."""
    i = torch.arange(o.shape[0], dtype=torch.int64, device=o.device)
    a = squares64(i, key)
    s = 2.0 ** -32
    ua = ((a & _M32) + 1).to(torch.float32) * s                 # (0, 1]
    pa = ((a >> 32) & _M32).to(torch.float32) * (2.0 * math.pi * s)
    o.copy_(torch.sqrt(-2.0 * torch.log(ua)) * torch.cos(pa) * scale)


def uniform_pair(o0, o1, key):
    """Fill two 1-D tensors with U[0, 1) numbers from one 64-bit draw per index i (counter i
    under `key`): the low 32 bits into o0, the high 32 bits into o1 (float32 for every dtype)."""
    i = torch.arange(o0.shape[0], dtype=torch.int64, device=o0.device)
    a = squares64(i, key)
    s = 2.0 ** -32
    o0.copy_((a & _M32).to(torch.float32) * s)
    o1.copy_(((a >> 32) & _M32).to(torch.float32) * s)


def uniform_rows(o0, o1, o2, key):
    """Fill three 1-D tensors with U[0, 1) numbers, number i from counters 2i, 2i+1 under `key`
    (32 bits each, in float32 for every dtype)."""
    _uniform3(o0, o1, o2, key)


def _uniform3(o0, o1, o2, key):
    """uniform_rows; returns the second 64-bit draw, whose high 32 bits are left unused."""
    i = torch.arange(o0.shape[0], dtype=torch.int64, device=o0.device)
    a = squares64(2 * i, key)
    b = squares64(2 * i + 1, key)
    s = 2.0 ** -32
    o0.copy_((a & _M32).to(torch.float32) * s)
    o1.copy_(((a >> 32) & _M32).to(torch.float32) * s)
    o2.copy_((b & _M32).to(torch.float32) * s)
    return b


def uniform_cells(cell, o0, o1, o2, key, n_cells: int):
    """Points of a homogeneous Poisson process over n_cells equal cells, number i from counters
    2i, 2i+1 under `key`: cell (int64) uniform in [0, n_cells) from the high 32 bits of the second
    draw by multiply-shift (bias below n_cells / 2^32), o0..o2 = U[0, 1) positions inside the cell
    (32 bits each, the numbers of `uniform_rows`)."""
    b = _uniform3(o0, o1, o2, key)
    cell.copy_((((b >> 32) & _M32) * n_cells) >> 32)


def poisson_cell_points(n_cells: int, mean: float, dtype, device, gen, kernels=None, counter_rng=None):
    """Points of a homogeneous Poisson process with `mean` points per cell over n_cells equal
    cells (the ghost particles of eq. (3.16)): the number of points is Poisson(mean n_cells), and
    each point lies in a uniform cell at a uniform place inside it. The counts per cell are then
    independent Poisson(mean), the same distribution as drawing them cell by cell, with one count
    instead of n_cells and no repeat_interleave. Cells and places come from `counter_rng` through
    the fused kernels (`uniform_cells`) when given, else from the torch generator; the count is
    always drawn with the generator. Returns (cell (P,) int64, u (3, P) in [0, 1))."""
    if int(n_cells) >= 2 ** 31:          # uniform_cells' multiply-shift needs cell * 2^32 < 2^63
        raise ValueError(f"poisson_cell_points: {n_cells} cells (at most 2^31 - 1)")
    total = float(mean) * int(n_cells)
    P = 0
    if total > 0:
        lam = torch.tensor([total], dtype=torch.float64, device=gen.device)
        P = int(torch.poisson(lam, generator=gen).item())
    cell = torch.empty(P, dtype=torch.int64, device=device)
    u = torch.empty(3, P, dtype=dtype, device=device)
    if P == 0:
        return cell, u
    if counter_rng is not None:
        kernels.uniform_cells(cell, u[0], u[1], u[2], counter_rng.next_key(), int(n_cells))
    else:
        cell = torch.randint(0, int(n_cells), (P,), generator=gen, device=device)
        torch.rand(3, P, generator=gen, dtype=dtype, device=device, out=u)
    return cell, u


def _splitmix64(z: int) -> int:
    z = (z + 0x9E3779B97F4A7C15) & _M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


class CounterRNG:
    """Keys for successive calls of `normal_rows`: key_k = splitmix64(splitmix64(seed) + k) | 1."""

    def __init__(self, seed: int, device):
        self.base = _splitmix64(int(seed) & _M64)
        self.calls = 0
        self.device = device

    def next_key(self) -> torch.Tensor:
        k = _splitmix64((self.base + self.calls) & _M64) | 1
        self.calls += 1
        if k >= 1 << 63:                         # as a signed int64 with the same bits
            k -= 1 << 64
        return torch.tensor(k, dtype=torch.int64, device=self.device)

    def state(self) -> dict:
        return {"base": self.base, "calls": self.calls}

    def load_state(self, st: dict):
        self.base, self.calls = int(st["base"]), int(st["calls"])
