"""Fluid + rod angular (and linear) momentum through the rods' operations, periodic and in a slit (issue 43).

The box has periodic seams, across which a global angular momentum is not defined, so each
operation is checked where it acts, about the rod's centre c with minimum-image lever arms (the
rod is far from every seam):
- the bounce-back (`bounce_back_rods`) and the rods' MD (`rod_md`) conserve fluid + rod L to
  round-off, for every rule (they are the same for all); in the slit the MD's confinement to the
  midplane is an external torque, and L_z alone is conserved;
- the collision with the rod's ghosts, then `rod_ghost_momentum`, conserves it for the rules that
  conserve each cell's angular momentum (MPCD-AT+a, extended with the correction): summed over
  whole collision cells around the rod, which hold every ghost. MPCD-AT does not, and is the
  negative control.
"""
import pytest
import torch

from engine import Scene, Simulation


def _sim(rule, walls):
    f = {"rule": rule, "n0": 8, "dt": 0.1 if rule != "extended" else 0.02}
    if rule in ("at_a", "extended"):
        f["angular_momentum"] = True
    box = [20, 20, 14] if walls else [20, 20, 20]
    rods = {"enabled": True, "count": 1, "aspect_ratio": 1.75, "radius": 1.5, "B1": 0.1, "chi": -0.5,
            "beta": 0.5, "axis": [0.6, 0.8, 0.0]}
    if walls:
        rods["confinement"] = "constraint"
    return Scene.from_dict({"box": {"cells": box}, "fluid": f, "rods": rods,
                            "boundaries": {"walls": {"enabled": walls, "ghosts": "thermal"}},
                            "run": {"dtype": "float64", "seed": 5}}), torch.tensor(box, dtype=torch.float64)


def _lever(x, c, box):
    d = x - c
    return d - box * torch.round(d / box)


def _rod_L(sim, c, box):
    X = _lever(sim.rods.position.double(), c, box)
    P = sim.rods.momentum.double() + sim.rod_coupling.dP.double()
    return (torch.cross(X, P, dim=1).sum(0) + sim.rods.angular_momentum.double().sum(0)
            + sim.rod_coupling.dL.double().sum(0))


def _fluid_L(sim, c, box, select=None):
    d = _lever(sim.x_fluid.T.double(), c, box)
    p = sim.scene.fluid.mass * sim.v_fluid.T.double()
    if select is not None:
        d, p = d[select], p[select]
    return torch.cross(d, p, dim=1).sum(0)


@pytest.mark.parametrize("walls", [False, True], ids=["periodic", "slit"])
@pytest.mark.parametrize("rule", ["at", "at_a", "extended"])
def test_rod_operations_conserve_fluid_plus_rod_angular_momentum(rule, walls):
    sc, box = _sim(rule, walls)
    sim = Simulation(sc)
    m = sim.scene.fluid.mass
    checked = {"bounce_back_rods": 0, "rod_md": 0, "collision": 0}
    for _ in range(5):
        c = sim.rods.position[0].double().clone()
        v_before = None
        for op in sim._ops:
            if op.name in ("bounce_back_rods", "rod_md"):
                P0 = sim.total_momentum_with_rods()
                L0 = _fluid_L(sim, c, box) + _rod_L(sim, c, box)
                rod0 = _rod_L(sim, c, box)
                op(sim)
                L1 = _fluid_L(sim, c, box) + _rod_L(sim, c, box)
                scale = max(float((_rod_L(sim, c, box) - rod0).abs().max()), 1.0)
                # in the slit the confinement holds the rod in the midplane: an external force and
                # torque that remove its z momentum and in-plane angular momentum, so only L_z holds
                comp = slice(2, 3) if walls and op.name == "rod_md" else slice(0, 3)
                assert float((L1 - L0)[comp].abs().max()) < 1e-10 * scale, (op.name, L1 - L0)
                # linear momentum too (in the slit: x and y; the confinement takes the rod's p_z)
                dP = sim.total_momentum_with_rods() - P0
                assert float(dP[slice(0, 2) if walls else slice(0, 3)].abs().max()) < 1e-9, (op.name, dP)
                checked[op.name] += 1
            elif op.name.startswith("collide"):
                v_before = sim.v_fluid.T.double().clone()
                op(sim)
            elif op.name == "rod_ghost_momentum":
                rod0 = _rod_L(sim, c, box)
                op(sim)
                dL_rod = _rod_L(sim, c, box) - rod0
                # whole collision cells around the rod: every ghost's cell, no seam, no wall
                cell = sim.bins.cell[:sim.n_fluid]
                near = _lever(sim.x_fluid.T.double(), c, box).norm(dim=1) < 4.5
                cells = torch.unique(cell[near])
                sel = torch.isin(cell, cells)
                d = _lever(sim.x_fluid.T.double(), c, box)[sel]
                dL_fluid = m * torch.cross(d, sim.v_fluid.T.double()[sel] - v_before[sel], dim=1).sum(0)
                err = float((dL_fluid + dL_rod).abs().max())
                if rule == "at":
                    assert err > 1e-3 * float(dL_rod.abs().max()), "MPCD-AT should not conserve L"
                else:
                    assert err < 1e-9 * max(float(dL_rod.abs().max()), 1.0), (dL_fluid, dL_rod)
                assert float(dL_rod.abs().max()) > 0          # the ghosts did exchange momentum
                checked["collision"] += 1
            else:
                op(sim)
        sim.n_ghost = 0
        sim.step_count += 1
        sim.time += sim.scene.fluid.dt
    assert all(n == 5 for n in checked.values()), checked
    assert sim.rod_stats["bounced"] > 0
