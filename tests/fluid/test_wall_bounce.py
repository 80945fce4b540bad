"""Bounce-back at the slit walls (engine.boundaries.walls.bounce_back_walls, thesis L3225) against
the exact path of a particle under a body force along x: free flight to the wall, v' = -v there,
free flight for the rest of the step."""
import pytest
import torch

from engine.boundaries.walls import bounce_back_walls

LZ, DT = 6.0, 0.1


def _exact(x0, v0, a):
    """Position and velocity after one step from (x0, v0) inside the slit, acceleration a along x."""
    vz = v0[2]
    if vz < 0 and x0[2] + vz * DT < 0:
        tc = -x0[2] / vz
    elif vz > 0 and x0[2] + vz * DT > LZ:
        tc = (LZ - x0[2]) / vz
    else:
        tc = None
    acc = torch.tensor([a, 0.0, 0.0], dtype=torch.float64)
    if tc is None:
        return x0 + v0 * DT + 0.5 * acc * DT ** 2, v0 + acc * DT
    xc, vc = x0 + v0 * tc + 0.5 * acc * tc ** 2, v0 + acc * tc
    tau = DT - tc
    return xc - vc * tau + 0.5 * acc * tau ** 2, -vc + acc * tau


@pytest.mark.parametrize("accel", ["none", "uniform", "per-particle"])
def test_wall_bounce_follows_the_exact_path(accel):
    g = torch.Generator().manual_seed(2)
    n = 400
    x0 = torch.rand(3, n, generator=g, dtype=torch.float64) * torch.tensor([[10.0], [10.0], [LZ]])
    x0[2, :100] = 0.05 * torch.rand(100, generator=g, dtype=torch.float64)          # near the bottom
    x0[2, 100:200] = LZ - 0.05 * torch.rand(100, generator=g, dtype=torch.float64)  # near the top
    v0 = torch.randn(3, n, generator=g, dtype=torch.float64)
    a = {"none": torch.zeros(n, dtype=torch.float64), "uniform": torch.full((n,), 0.7, dtype=torch.float64),
         "per-particle": torch.randn(n, generator=g, dtype=torch.float64)}[accel]
    x = x0 + v0 * DT
    x[0] += 0.5 * a * DT ** 2                                      # the streaming step with the force
    v = v0.clone()
    v[0] += a * DT
    arg = {"none": None, "uniform": 0.7, "per-particle": a}[accel]
    hit = bounce_back_walls(x, v, LZ, DT, accel_x=arg)
    assert 50 < hit.numel() < 200
    for i in range(n):
        xe, ve = _exact(x0[:, i], v0[:, i], float(a[i]))
        torch.testing.assert_close(x[:, i], xe, rtol=0, atol=1e-12)
        torch.testing.assert_close(v[:, i], ve, rtol=0, atol=1e-12)
    assert float(x[2].min()) >= 0.0 and float(x[2].max()) <= LZ
