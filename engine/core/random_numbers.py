"""Counter-based Gaussian random numbers for the per-particle thermal draws.

torch's CPU generator draws normals at ~5 ns each in float32 and ~18 ns in float64 (measured on
the project VM), which makes the thermal draws of MPCD-AT and AT+a the largest single cost of a
step. A counter-based generator computes random number i of a call as a pure function of
(key, i), so it can be fused into one compiled loop (inductor C++/OpenMP on CPU, Triton on
CUDA) with no generator state to carry between threads.

Generator: Threefry-2x32 with 20 rounds (Salmon, Moraes, Dror & Shaw, "Parallel random numbers:
as easy as 1, 2, 3", SC11, DOI 10.1145/2063384.2063405; the generator of Random123 and JAX), which
passes BigCrush. It uses only 32-bit additions, rotations and xors, which every vector unit has:
AVX2 CPUs have no 64-bit multiply, and GPUs emulate one. Three normals per particle take 1.5
counters (`normal_rows`: the pair of counter (i, 0) for two, half a pair of counter (j, 1) for
the third), by the Box-Muller transform (radius from 31 bits, phase from 24). Uniforms and the transform are evaluated in float32 even for float64 runs
(the dynamics is float64; the noise needs no more than 31 bits: tails reach 6.5 sigma). A call's
64-bit key is derived from (seed, call number) by splitmix64, so different calls, different
steps and different seeds draw independent streams; the call number is part of the checkpoint,
so a resumed run draws the same numbers.
"""
from __future__ import annotations

import math
import warnings

import torch
from engine.core.kernel_registry import kernel

#: inductor options of the counter-based draws (engine.core.kernels: why)
DRAW_OPTIONS = {"realize_opcount_threshold": 4}

_M32 = 0xFFFFFFFF
_M64 = (1 << 64) - 1
GENERATOR = "threefry2x32-20"      # recorded in checkpoints: a resume draws with the same generator

_ROT = (13, 15, 26, 6, 17, 29, 16, 24)     # Threefry-2x32 rotation constants (Random123)
_PARITY = 0x1BD11BDA                       # key-schedule parity constant


def _rotl32(x, r: int):
    """Rotate the 32-bit words x (int32) left by r (the arithmetic >> is masked to be logical)."""
    return (x << r) | ((x >> (32 - r)) & ((1 << r) - 1))


def threefry2x32(c0, c1, k0, k1):
    """Threefry-2x32-20: two 32-bit words (int32, wrapping) per counter (c0, c1) under the key
    (k0, k1); matches Random123's known-answer vectors (tests/core/test_random_numbers.py)."""
    ks = (k0, k1, k0 ^ k1 ^ _PARITY)
    x0 = c0 + k0
    x1 = c1 + k1
    for r in range(20):
        x0 = x0 + x1
        x1 = _rotl32(x1, _ROT[r % 8]) ^ x0
        if r % 4 == 3:                         # key injection s after every 4 rounds
            s = r // 4 + 1
            x0 = x0 + ks[s % 3]
            x1 = x1 + ks[(s + 1) % 3] + s
    return x0, x1


def _key_words(key):
    """The two 32-bit key words (int32) of the 64-bit key (0-d int64 tensor)."""
    return (key & _M32).to(torch.int32), ((key >> 32) & _M32).to(torch.int32)


def _words(n: int, key, device, second: bool = True):
    """The 32-bit words of counters (i, 0) [and (i, 1)] for i < n under the 64-bit key (0-d
    int64 tensor): (a0, a1) [+ (b0, b1)], int32."""
    k0, k1 = _key_words(key)
    i = torch.arange(n, dtype=torch.int32, device=device)
    a = threefry2x32(i, torch.zeros_like(i), k0, k1)
    if not second:
        return a
    return a + threefry2x32(i, torch.ones_like(i), k0, k1)


_S31 = 2.0 ** -31
_S24 = 2.0 ** -24
_TWO_PI = 2.0 * math.pi


def _radius_u(w):
    """(0, 1] from the low 31 bits of w (float32; the smallest value, 2^-31, gives 6.5 sigma)."""
    return ((w & 0x7FFFFFFF).to(torch.float32) + 1.0) * _S31


def _unit(w):
    """[0, 1) from the high 24 bits of w (exact in float32)."""
    return ((w >> 8) & 0xFFFFFF).to(torch.float32) * _S24


@kernel(options=DRAW_OPTIONS)
def normal_rows(o0, o1, o2, key, scale: float):
    """Fill three 1-D tensors of length n with scale * N(0, 1) under `key` (0-d int64 tensor), by
    the Box-Muller transform: o0[i], o1[i] from the pair of counter (i, 0); o2 from the pairs of
    counters (j, 1), j < h = ceil(n/2), whose cosine goes to o2[j] and sine to o2[h + j] (n < 4:
    o2[i] from the cosine of counter (i, 1)). 1.5
    Threefry blocks per particle instead of 2, with no value thrown away: 4.4 against 5.2 ms for
    1.24e5 particles, and 11.5 against 23.6 s to compile (one thread, the 2.0 GHz AVX2 VM,
    measured). Written in plain torch ops so that torch.compile fuses it into two loops
    (engine.core.kernels)."""
    n = o0.shape[0]
    if n < 4:
        # a tiny draw, two blocks a particle: with the halves below, sizes n - h of 0 and 1 and
        # h = 1 would each specialise a compiled graph (one compilation of ~10 s each, measured)
        a0, a1, b0, b1 = _words(n, key, o0.device)
        ra = torch.sqrt(-2.0 * torch.log(_radius_u(a0))) * scale
        pa = _unit(a1) * _TWO_PI
        o0.copy_(ra * torch.cos(pa))
        o1.copy_(ra * torch.sin(pa))
        o2.copy_(torch.sqrt(-2.0 * torch.log(_radius_u(b0))) * torch.cos(_unit(b1) * _TWO_PI) * scale)
        return
    h = (n + 1) // 2
    k0, k1 = _key_words(key)
    i = torch.arange(n, dtype=torch.int32, device=o0.device)
    a0, a1 = threefry2x32(i, torch.zeros_like(i), k0, k1)
    ra = torch.sqrt(-2.0 * torch.log(_radius_u(a0))) * scale
    pa = _unit(a1) * _TWO_PI
    o0.copy_(ra * torch.cos(pa))
    o1.copy_(ra * torch.sin(pa))
    j = torch.arange(h, dtype=torch.int32, device=o0.device)
    b0, b1 = threefry2x32(j, torch.ones_like(j), k0, k1)
    rb = torch.sqrt(-2.0 * torch.log(_radius_u(b0))) * scale
    pb = _unit(b1) * _TWO_PI
    o2[:h].copy_(rb * torch.cos(pb))
    o2[h:].copy_((rb * torch.sin(pb))[:n - h])


def fill_normal_rows(out, sigma: float, gen, kernels, counter_rng=None):
    """Fill the (3, n) tensor `out` with sigma * N(0, 1): from `counter_rng` through the fused
    kernel (`normal_rows`) when given, else from the torch generator `gen`. The one place for the
    thermal draws of the collision and the ghosts."""
    if counter_rng is not None:
        kernels.normal_rows(out[0], out[1], out[2], counter_rng.next_key(), sigma)
        return out
    torch.randn(tuple(out.shape), generator=gen, dtype=out.dtype, device=out.device, out=out)
    if sigma != 1.0:
        out.mul_(sigma)
    return out


@kernel(options=DRAW_OPTIONS)
def normal_row(o, key, scale: float):
    """Fill one 1-D tensor with scale * N(0, 1), number i from counter (i, 0) under `key` (one
    Box-Muller value per counter: radius from the first word, phase from the second)."""
    a0, a1 = _words(o.shape[0], key, o.device, second=False)
    o.copy_(torch.sqrt(-2.0 * torch.log(_radius_u(a0))) * torch.cos(_unit(a1) * _TWO_PI) * scale)


@kernel(options=DRAW_OPTIONS)
def uniform_pair(o0, o1, key):
    """Fill two 1-D tensors with U[0, 1) numbers from the two words of counter (i, 0) under
    `key` (24 bits each, exact in float32, for every dtype)."""
    a0, a1 = _words(o0.shape[0], key, o0.device, second=False)
    o0.copy_(_unit(a0))
    o1.copy_(_unit(a1))


@kernel(options=DRAW_OPTIONS)
def uniform_rows(o0, o1, o2, key):
    """Fill three 1-D tensors with U[0, 1) numbers, number i from counters (i, 0), (i, 1) under
    `key` (24 bits each, exact in float32, for every dtype)."""
    _uniform3(o0, o1, o2, key)


def _uniform3(o0, o1, o2, key):
    """uniform_rows; returns the fourth word (b1), which it leaves unused."""
    a0, a1, b0, b1 = _words(o0.shape[0], key, o0.device)
    o0.copy_(_unit(a0))
    o1.copy_(_unit(a1))
    o2.copy_(_unit(b0))
    return b1


@kernel(options=DRAW_OPTIONS)
def uniform_cells(cell, o0, o1, o2, key, n_cells: int):
    """Points of a homogeneous Poisson process over n_cells equal cells, number i from counters
    (i, 0), (i, 1) under `key`: cell (int64) uniform in [0, n_cells) from the fourth word by
    multiply-shift (bias below n_cells / 2^32), o0..o2 = U[0, 1) positions inside the cell (the
    numbers of `uniform_rows`)."""
    b1 = _uniform3(o0, o1, o2, key)
    cell.copy_(((b1.to(torch.int64) & _M32) * n_cells) >> 32)


def poisson_cell_points(n_cells: int, mean: float, dtype, device, gen, kernels=None, counter_rng=None):
    """Points of a homogeneous Poisson process with `mean` points per cell over n_cells equal
    cells (the ghost particles of eq. (3.16)): the number of points is Poisson(mean n_cells), and
    each point lies in a uniform cell at a uniform place inside it. The counts per cell are then
    independent Poisson(mean), the same distribution as drawing them cell by cell, with one count
    instead of n_cells and no repeat_interleave. Cells and places come from `counter_rng` through
    the fused kernels (`uniform_cells`) when given, else from the torch generator; the count is
    always drawn with the generator. Returns (cell (P,) int64, u (3, P) in [0, 1))."""
    cell, u, _ = poisson_group_points(n_cells, (mean,), dtype, device, gen, kernels, counter_rng)
    return cell, u


def poisson_group_points(n_cells: int, means, dtype, device, gen, kernels=None, counter_rng=None):
    """`poisson_cell_points` for several groups of n_cells cells at once, group g at means[g]
    points per cell (the two wall layers of a slit): one Poisson count per group, then the
    cells and places of all points in one draw, group by group in order. Returns (cell (P,),
    u (3, P), counts per group (list of int))."""
    if int(n_cells) >= 2 ** 31:          # uniform_cells' multiply-shift needs cell * 2^32 < 2^63
        raise ValueError(f"poisson_cell_points: {n_cells} cells (at most 2^31 - 1)")
    totals = [max(float(m), 0.0) * int(n_cells) for m in means]
    counts = [0] * len(totals)
    if any(t > 0 for t in totals):
        lam = torch.tensor(totals, dtype=torch.float64, device=gen.device)
        counts = [int(c) for c in torch.poisson(lam, generator=gen).tolist()]
    P = sum(counts)
    cell = torch.empty(P, dtype=torch.int64, device=device)
    u = torch.empty(3, P, dtype=dtype, device=device)
    if P == 0:
        return cell, u, counts
    if counter_rng is not None:
        kernels.uniform_cells(cell, u[0], u[1], u[2], counter_rng.next_key(), int(n_cells))
    else:
        cell = torch.randint(0, int(n_cells), (P,), generator=gen, device=device)
        torch.rand(3, P, generator=gen, dtype=dtype, device=device, out=u)
    return cell, u, counts


def _splitmix64(z: int) -> int:
    z = (z + 0x9E3779B97F4A7C15) & _M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


class CounterRNG:
    """Keys for successive calls of the draws: key_k = splitmix64(splitmix64(seed) + k)."""

    def __init__(self, seed: int, device):
        self.base = _splitmix64(int(seed) & _M64)
        self.calls = 0
        self.device = device

    def next_key(self) -> torch.Tensor:
        k = _splitmix64((self.base + self.calls) & _M64)
        self.calls += 1
        if k >= 1 << 63:                         # as a signed int64 with the same bits
            k -= 1 << 64
        return torch.tensor(k, dtype=torch.int64, device=self.device)

    def state(self) -> dict:
        return {"base": self.base, "calls": self.calls, "generator": GENERATOR}

    def load_state(self, st: dict):
        """Continue the key sequence of a checkpoint. One written before the generator changed
        (no name: squares64) continues with this generator: the same statistics, but not the
        numbers that the old version would have drawn, which the warning says."""
        self.base, self.calls = int(st["base"]), int(st["calls"])
        old = st.get("generator", "squares64")
        if old != GENERATOR:
            warnings.warn(f"checkpoint drew with the counter-based generator {old}; this version draws "
                          f"with {GENERATOR}: the run continues with the same statistics, not bit for bit "
                          f"as the old version would have", stacklevel=2)
