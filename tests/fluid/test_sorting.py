"""Sorting particles by cell (run.sort_every) is a memory-layout optimisation: it must not change
the physics. SRD draws its random numbers per cell, so a sorted run is the same trajectory up to
the summation order of the per-cell sums; rules with per-particle draws assign the draws to
other particles after a sort, so their runs agree statistically."""
import math

import torch

from engine import Simulation


def _by_identity(sim):
    """Particle states ordered by x (float64 positions of different particles never tie)."""
    st = torch.cat((sim.x_fluid, sim.v_fluid), 0)
    return st[:, torch.argsort(st[0])]


def test_srd_sorted_run_is_the_same_trajectory(make_scene):
    runs = []
    for sort_every in (0, 1):
        sc = make_scene("srd", cells=(6, 7, 8), n0=7, run={"sort_every": sort_every, "seed": 4})
        sim = Simulation(sc)
        sim.run(6)
        runs.append(sim)
    a, b = runs
    assert not torch.equal(a.x_fluid, b.x_fluid)            # the sorted run really reordered
    assert torch.allclose(_by_identity(a), _by_identity(b), rtol=0, atol=1e-9)


def test_at_a_sorted_run_statistically_identical(make_scene):
    """Temperature and per-step momentum conservation with and without sorting; the mean
    temperatures agree within their statistical errors."""
    temps = []
    for sort_every in (0, 3):
        sc = make_scene("at_a", cells=(8, 8, 8), n0=6, dt=0.05, run={"sort_every": sort_every, "seed": 9})
        sc.fluid.kT = 1.2
        sim = Simulation(sc)
        p0 = sim.total_momentum().clone()
        kt = []
        for _ in range(30):
            sim.run(1)
            assert torch.allclose(sim.total_momentum(), p0, rtol=0, atol=1e-9)
            kt.append(float((sim.v_fluid ** 2).mean()))
        temps.append(torch.tensor(kt))
    # kT estimate from 3N components: relative error sqrt(2/3N) per snapshot (snapshots correlated:
    # use the single-snapshot error, conservative for the mean)
    n = 3 * 8 * 8 * 8 * 6
    err = 1.2 * math.sqrt(2 / n)
    for t in temps:
        assert abs(float(t.mean()) - 1.2) < 4 * err
    assert abs(float(temps[0].mean() - temps[1].mean())) < 4 * math.sqrt(2) * err


def test_sort_interval_follows_the_thermal_travel(make_scene):
    """run.sort_every = auto: a reordering whenever a thermal particle crossed two cells,
    2 / (dt sqrt(kT/m)) steps; an integer is taken as given; anything else is refused."""
    import pytest
    from engine.core.errors import InputError
    from engine.core.scene import Scene
    assert make_scene("srd", dt=0.1).sort_interval() == 20
    assert make_scene("extended", dt=0.005).sort_interval() == 400
    sc = make_scene("at", dt=0.1)
    sc.fluid.kT = 4.0
    assert sc.sort_interval() == 10
    assert make_scene("srd", run={"sort_every": 7}).sort_interval() == 7
    assert make_scene("srd", run={"sort_every": 0}).sort_interval() == 0
    for bad in ("often", -1, 2.5, True):
        with pytest.raises(InputError, match="run.sort_every"):
            Scene.from_dict({"run": {"sort_every": bad}})


def test_first_step_sorts_by_cell(make_scene):
    """The initial placement is random; the first step already leaves the fluid sorted by the
    cells of that step's shifted grid (at the extended rule's default interval of 400 steps)."""
    from engine.fluid.grid import bin_particles
    sc = make_scene("extended", cells=(6, 6, 6), n0=5, dt=0.005)
    sim = Simulation(sc)
    assert sim.scene.sort_interval() == 400
    x0 = sim.x_fluid.clone()
    sim.run(1)
    # the positions after the step (streaming comes first), binned with the step's shift
    b = bin_particles(sim.x_fluid.clone(), sim.shift, sim.grid, sim.ws)
    c = b.cell
    assert bool((c[1:] >= c[:-1]).all())
    assert not bool((bin_particles(x0, sim.shift, sim.grid, sim.ws).cell.diff() >= 0).all())
