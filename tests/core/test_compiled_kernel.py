"""kernels.CompiledKernel: float arguments specialised at the first call, a changed float
recompiled once as a symbolic value, and the results right throughout."""
import torch

from engine.core.kernels import CompiledKernel


def _axpb(out, x, a: float, b: float):
    out.copy_(a * x + b)


def _graphs():
    from torch._dynamo.utils import counters
    return int(counters["stats"]["unique_graphs"])


def test_floats_specialised_at_the_first_call_then_symbolic_once():
    k = CompiledKernel(_axpb)
    x = torch.linspace(0.0, 1.0, 37, dtype=torch.float64)
    out = torch.empty_like(x)
    n0 = _graphs()
    k(out, x, 0.5, 0.25)
    assert _graphs() == n0 + 1
    torch.testing.assert_close(out, 0.5 * x + 0.25)
    k(out[:20], x[:20], 0.5, 0.25)               # another length: dynamic shapes, no new graph
    k(out, x, 0.5, 0.25)
    assert _graphs() == n0 + 1
    k(out, x, 0.7, 0.25)                         # a changed float: one recompilation ...
    torch.testing.assert_close(out, 0.7 * x + 0.25)
    assert _graphs() == n0 + 2
    for a, b in ((0.9, 0.1), (-2.0, 3.0), (0.5, 0.25)):
        k(out, x, a, b)                          # ... after which floats are symbolic
        torch.testing.assert_close(out, a * x + b)
    assert _graphs() == n0 + 2
