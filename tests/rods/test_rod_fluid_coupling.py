"""Squirmer rods coupled to the MPCD fluid: conservation, no fluid inside solutes, swimming."""
import pytest
import torch

from engine import Scene, Simulation
from engine.core.errors import InputError
from engine.rods.coupling import inside_rods


def _scene(rule="at", cells=(30, 16, 16), walls=False, **rods):
    r = {"enabled": True, "count": 1, "aspect_ratio": 2.5, "B1": 0.1}
    r.update(rods)
    return Scene.from_dict({"box": {"cells": list(cells)}, "fluid": {"rule": rule, "n0": 8, "dt": 0.1},
                            "boundaries": {"walls": walls}, "rods": r,
                            "run": {"dtype": "float64", "seed": 5}})


def _inside(sim):
    ins = inside_rods(sim.x_fluid.T, sim.rods.position, sim.rods.axis, sim.rod_shape, sim.rod_box,
                      sim.rod_periodic, sim.rod_occupancy())
    return int((ins >= 0).sum())


@pytest.mark.parametrize("rule", ["at", "at_a", "srd", "extended"])
def test_fluid_plus_rod_momentum_conserved_per_step(rule):
    """Bounce-back, rod ghosts, MD and overlap repair hand every momentum change to the rod:
    fluid + rod linear momentum is conserved to round-off, step by step."""
    sim = Simulation(_scene(rule, chi=-0.5, beta=0.5))
    p0 = sim.total_momentum_with_rods()
    for _ in range(6):
        sim.step()
        p = sim.total_momentum_with_rods()
        assert float((p - p0).abs().max()) < 1e-9
    assert sim.rod_stats["bounced"] > 0
    assert float(sim.rods.momentum.abs().sum()) > 0       # the fluid pushed the rod


def test_no_fluid_particle_inside_rods_or_walls():
    sim = Simulation(_scene(cells=(30, 20, 10), walls=True, confinement="constraint", axis=(1.0, 0.3, 0.0)))
    assert _inside(sim) == 0
    for _ in range(8):
        sim.step()
        assert _inside(sim) == 0
        z = sim.x_fluid[2]
        assert float(z.min()) >= 0 and float(z.max()) <= 10
    # the constraint keeps the rod in its plane
    assert float(sim.rods.momentum[:, 2].abs().max()) == 0.0
    assert float(sim.rods.axis[:, 2].abs().max()) == 0.0


def test_rod_swims_at_the_speed_of_eq15():
    """One neutral rod (alpha = 1.75, B1 = 0.1, MPCD-AT) swims along +e at the surface-average
    speed of eq. (15) (paper 1; thesis L4740), through `validate_swim`. alpha = 1.75 is the regime
    where eq. (15) holds: in a 24-wide box the measured 1.219 +- 0.035 against 1.213
    (benchmarks/results/swim.md); the sphere and the wide box are in the long tier. This box is
    16 wide (2000 steps, a 3 % error), whose backflow and images lower the speed by ~9 %
    (measured 1.10 +- 0.04), so the bound is 3 errors + 12 %. A wrong v0 (2/3 B1), a slip of the
    wrong sign or a rod that does not couple fall far outside it. Seeds 1-5 (the native
    bounce-back): measured 1.04-1.12, stated error 0.029-0.050, so the error bound is 0.06."""
    from engine.validate import validate_swim
    out = validate_swim(rule="at", aspect_ratio=1.75, cells=16, steps=2000, seed=3)
    assert out["stat_error"] < 0.06
    assert abs(out["measured"] - out["theory"]) < 3 * out["stat_error"] + 0.12 * out["theory"], out


def test_fluid_density_outside_rods_is_n0():
    """The fluid fills the box outside the rod at n0, and none of it lies inside: the free volume is
    measured independently of RodShape.volume, by Monte Carlo points tested against the rod's
    spheres directly (|x - c_k| < R), 4e5 points (a 0.2 % error on the rod's volume)."""
    sim = Simulation(_scene())
    g = torch.Generator().manual_seed(1)
    box = torch.tensor([30.0, 16.0, 16.0], dtype=torch.float64)
    pts = torch.rand(400_000, 3, generator=g, dtype=torch.float64) * box
    offs = torch.tensor(sim.rod_shape.offsets_list, dtype=torch.float64)
    centres = sim.rods.position[0].double() + offs[:, None] * sim.rods.axis[0].double()     # (N_sq, 3)
    R = float(sim.rod_shape.radius)

    def inside(x):
        d = x[:, None, :] - centres[None]
        d -= box * torch.round(d / box)
        return ((d * d).sum(-1) < R * R).any(1)

    f = float(inside(pts).double().mean())
    V_free = float(box.prod()) * (1 - f)
    err = float(box.prod()) * (f * (1 - f) / pts.shape[0]) ** 0.5
    assert abs(sim.n_fluid - 8 * V_free) < 3 * 8 * err + 8, (sim.n_fluid, 8 * V_free, 8 * err)
    assert not inside(sim.x_fluid.T.double()).any()


@pytest.mark.parametrize("rods,field", [
    ({"spacing": 2.7}, "rods.spacing"),
    ({"chi": 1.5}, "rods.chi"),
    ({"aspect_ratio": 4.75, "count": 1}, "box.cells"),        # rod longer than the 30-cell box
    ({"count": 0, "phi": 0.0}, "rods.phi"),
    ({"confinement": "glue"}, "rods.confinement"),
])
def test_bad_rod_input(rods, field):
    d = {"enabled": True, "count": 1, "aspect_ratio": 2.5}
    d.update(rods)
    box = [20, 20, 16] if field == "box.cells" else [30, 16, 16]
    with pytest.raises(InputError) as exc:
        Scene.from_dict({"box": {"cells": box}, "rods": d})
    assert str(exc.value).startswith(field)


def test_slit_narrower_than_rod_rejected():
    with pytest.raises(InputError) as exc:
        Simulation(Scene.from_dict({"box": {"cells": [60, 60, 5]}, "boundaries": {"walls": True},
                                    "rods": {"enabled": True, "phi": 0.2, "aspect_ratio": 2.5}}))
    assert str(exc.value).startswith("box.cells[2]")


def test_rod_trajectory_written_and_read_by_analysis(tmp_path):
    """`mpcd run` with rods writes the H5MD rod trajectory that analysis.read_rod_trajectory
    reads; a resumed run continues it without duplicates."""
    import yaml
    from analysis import read_rod_trajectory
    from engine.cli import main
    scene = {"box": {"cells": [40, 40, 8]}, "boundaries": {"walls": True},
             "fluid": {"rule": "at", "n0": 4, "dt": 0.1},
             "rods": {"enabled": True, "count": 3, "aspect_ratio": 1.75, "confinement": "constraint",
                      "trajectory_every": 2},
             "run": {"steps": 8, "checkpoint_every": 4, "seed": 2}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--steps", "4", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--resume", "--quiet"]) == 0
    tr = read_rod_trajectory(tmp_path / "r" / "trajectory.h5")
    assert tr.positions.shape == (4, 3, 3)
    assert list(tr.steps) == [2, 4, 6, 8]
    assert abs(tr.geometry.aspect_ratio - 1.75) < 1e-9
    assert (abs(tr.positions[:, :, 2] - 4.0) < 1e-9).all()      # midplane


@pytest.mark.parametrize("kind", ["bulk", "slit"])
def test_flow_field_accumulator_known_field(kind):
    """The co-moving flow-field accumulator bins a prescribed radial field u_r = cos(theta)/r^2
    (bulk) or cos(phi)/rho^2 (slit) around the rod into the right (r, angle) bins; the multipole
    projection recovers mode 1 with exponent -2 and no mode 2."""
    import math
    import numpy as np
    from analysis.multipoles import BulkMultipoles, SlitMultipoles
    from engine.observables import FlowField
    walls = kind == "slit"
    sc = Scene.from_dict({"box": {"cells": [40, 40, 12 if walls else 40]}, "boundaries": {"walls": walls},
                          "fluid": {"rule": "at", "n0": 6}, "run": {"dtype": "float64"},
                          "rods": {"enabled": True, "count": 1, "aspect_ratio": 1.75,
                                   "axis": [math.cos(0.4), math.sin(0.4), 0.0]},
                          "observables": {"flow_field": {"kind": kind, "r_max": 18, "bins_r": 18}}})
    sim = Simulation(sc)
    ff = next(o for o in sim.observers if isinstance(o, FlowField))
    d = sim.x_fluid - sim.rods.position[0].view(3, 1)
    d -= torch.tensor(sim.rod_box, dtype=d.dtype).view(3, 1) * torch.round(d / torch.tensor(sim.rod_box, dtype=d.dtype).view(3, 1))
    e = sim.rods.axis[0]
    if walls:
        d[2] = 0.0
    r = d.norm(dim=0).clamp(min=1e-9)
    cos = (d * e.view(3, 1)).sum(0) / r
    sim.v_fluid.copy_(d / r * (cos / r ** 2))        # radial field with u_r = cos/r^2
    ff.measure(sim)
    a = ff.arrays()
    proj = (BulkMultipoles if kind == "bulk" else SlitMultipoles)(n_max=2).compute(a["radius"], a["angle"],
                                                                                  np.nan_to_num(a["u"]))
    pl = proj.power_law(1, r_min=6, r_max=17)
    assert abs(pl.exponent + 2.0) < 0.05
    assert np.abs(proj.modes[2][6:17]).max() < 0.05 * np.abs(proj.modes[1][6:17]).max()


def test_rod_overlap_and_fluid_inside_are_detected():
    from engine.core.errors import SimulationError
    sc = Scene.from_dict({"box": {"cells": [40, 24, 16]}, "fluid": {"rule": "at", "n0": 4},
                          "rods": {"enabled": True, "count": 1, "aspect_ratio": 1.75},
                          "run": {"check_every": 1}})
    sim = Simulation(sc)
    sim.run(2)
    # a fluid particle put inside the rod after the step is found by the health check
    sim.x_fluid[:, 0] = sim.rods.position[0] + 0.1
    with pytest.raises(SimulationError, match="fluid particles inside rods"):
        sim.check_health()
    # two rods placed on top of each other
    sc2 = Scene.from_dict({"box": {"cells": [40, 40, 8]}, "boundaries": {"walls": True},
                           "fluid": {"rule": "at", "n0": 4},
                           "rods": {"enabled": True, "count": 2, "aspect_ratio": 1.75}, "run": {"check_every": 1}})
    sim2 = Simulation(sc2)
    sim2.rods.position[1] = sim2.rods.position[0] + torch.tensor([0.5, 0.0, 0.0], dtype=sim2.dtype)
    with pytest.raises(SimulationError, match="rods overlap"):
        sim2.check_health()


def test_fast_swimmers_warn_with_mach_and_reynolds():
    sc = _scene(B1=0.1)
    sim = Simulation(sc)
    assert sim.swimmer_numbers["mach"] < 0.1 and sim.swimmer_numbers["reynolds"] < 1
    with pytest.warns(UserWarning, match="fast swimmers: Ma"):
        Simulation(_scene(B1=0.5))


def test_too_few_md_substeps_for_stiff_wca_rejected():
    """Light rods (R = 1.5, n0 = 3) with eps = 1e4 kBT need about 7 substeps at dt = 0.1
    (omega dt / K <= 0.5); 3 substeps made such rods explode in a dense start."""
    d = {"box": {"cells": [32, 32, 6]}, "boundaries": {"walls": True}, "fluid": {"rule": "at", "n0": 3},
         "rods": {"enabled": True, "phi": 0.2, "aspect_ratio": 2.5, "radius": 1.5, "substeps": 3}}
    with pytest.raises(InputError) as exc:
        Simulation(Scene.from_dict(d))
    assert str(exc.value).startswith("rods.substeps: must be at least 7")
    d["rods"]["substeps"] = 7           # stable, but a contact's energy error is ~4 %: warned
    with pytest.warns(UserWarning, match="resolves WCA contacts only coarsely"):
        Simulation(Scene.from_dict(d))
    d["rods"]["substeps"] = 14          # omega dt/K <= 0.25: no warning
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        Simulation(Scene.from_dict(d))


def test_nan_near_rods_is_a_simulation_error():
    from engine.core.errors import SimulationError
    sim = Simulation(_scene())
    sim.x_fluid[0, 3] = float("nan")
    with pytest.raises(SimulationError, match="NaN"):
        sim.step()


def test_inside_rods_split_pass_equals_the_direct_test():
    """inside_rods tests the first candidate rod of each point in one pass and the others in a
    second pass over the points whose cell lists more (candidates padded to a power of two): in a dense
    layer of rods, membership and clearance agree with the direct union-of-spheres test over
    every rod, and enough points have several candidates for the second pass to matter."""
    from engine.rods.coupling import RodOccupancy, sphere_centre_of
    sc = Scene.from_dict({"box": {"cells": [40, 40, 6]}, "boundaries": {"walls": True},
                          "fluid": {"rule": "at", "n0": 5}, "run": {"dtype": "float64", "seed": 3},
                          "rods": {"enabled": True, "phi": 0.5, "radius": 1.5, "aspect_ratio": 3.25,
                                   "confinement": "constraint"}})
    sim = Simulation(sc)
    st = sim.rods
    gen = torch.Generator().manual_seed(1)
    pts = torch.rand(12288, 3, generator=gen, dtype=torch.float64) * torch.tensor(sim.rod_box)
    occ = RodOccupancy(st.position, st.axis, sim.rod_shape, sim.rod_box, sim.rod_periodic)
    rod, clear = inside_rods(pts, st.position, st.axis, sim.rod_shape, sim.rod_box, sim.rod_periodic, occ,
                             clearance=True)
    R = st.position.shape[0]
    d = torch.stack([sphere_centre_of(pts, torch.full((pts.shape[0],), r, dtype=torch.int64), st.position,
                                      st.axis, sim.rod_shape, sim.rod_box, sim.rod_periodic)[1]
                     for r in range(R)], 1) - sim.rod_shape.radius                      # (P, R)
    inside = d < 0
    assert int(inside.any(1).sum()) > 1000
    hit = rod >= 0
    assert torch.equal(hit, inside.any(1))
    assert bool(inside[hit, rod[hit]].all())
    cell = occ.cell_of(pts.T)
    first = occ.rods.index_select(0, occ.start.index_select(0, cell).clamp(max=occ.rods.numel() - 1))
    assert int((hit & (rod != first)).sum()) > 20       # found by the second pass
    listed = torch.isfinite(clear)
    near = d.min(1).values < 0.25             # the occupancy lists every rod within 0.25 of a point
    assert bool(listed[near].all())
    assert torch.allclose(clear[near], d.min(1).values[near], atol=1e-12)


def test_repair_clears_the_lens_between_overlapping_rods():
    """A particle in the overlap of two pressed rods cannot be pushed out of one without
    entering the other; the repair passes and the relocation leave no particle inside."""
    from engine.rods.coupling import RodOccupancy, repair_overlaps
    sc = Scene.from_dict({"box": {"cells": [40, 40, 10]}, "boundaries": {"walls": True},
                          "fluid": {"rule": "at", "n0": 4}, "run": {"dtype": "float64"},
                          "rods": {"enabled": True, "count": 2, "aspect_ratio": 1.75, "substeps": 10}})
    sim = Simulation(sc)
    st = sim.rods
    st.position[0] = torch.tensor([20.0, 20.0, 5.0], dtype=sim.dtype)
    st.position[1] = torch.tensor([20.0, 25.5, 5.0], dtype=sim.dtype)     # 0.5 overlap in y
    st.axis[:] = torch.tensor([1.0, 0.0, 0.0], dtype=sim.dtype)
    sim.x_fluid[:, :50] = (torch.tensor([20.0, 22.75, 5.0], dtype=sim.dtype).view(3, 1)
                           + 0.05 * torch.randn(3, 50, dtype=sim.dtype))
    occ = RodOccupancy(st.position, st.axis, sim.rod_shape, sim.rod_box, sim.rod_periodic)
    assert _inside(sim) >= 50
    p0 = sim.v_fluid.sum(1) + st.momentum.sum(0)
    dP, dL, n, relocated = repair_overlaps(sim.x_fluid, sim.v_fluid, 1.0, st, sim.rod_shape, sim.rod_box,
                                           sim.rod_periodic, occ)
    assert n >= 50 and _inside(sim) == 0
    assert torch.allclose(sim.v_fluid.sum(1) + st.momentum.sum(0) + dP.sum(0), p0, atol=1e-9)


@pytest.mark.parametrize("rule,dt", [("at_a", 0.02), ("extended", 0.005)])
def test_clearance_skin_gives_the_same_trajectory_as_a_full_search(rule, dt):
    """The bounce-back and the repair test only the particles whose clearance bound from the rods
    fell below the rods' motion (a Verlet skin, engine.core.simulation). Searching every particle near a
    rod at every step instead must give the same trajectory, bit for bit: several rods in a slit,
    colliding (WCA), fast swimmers, a sort every 5 steps. No particle ends a step inside a rod."""
    runs = []
    for full in (False, True):
        sc = Scene.from_dict({"box": {"cells": [30, 30, 12]}, "boundaries": {"walls": True},
                              "fluid": {"rule": rule, "n0": 6, "dt": dt},
                              "rods": {"enabled": True, "count": 6, "aspect_ratio": 2.5, "B1": 0.3, "chi": -0.5,
                                       "phi": 0.35, "confinement": "constraint", "substeps": 20},
                              "run": {"dtype": "float64", "seed": 11, "sort_every": 5}})
        sim = Simulation(sc)
        tested = []
        for _ in range(25):
            sim.step()
            assert _inside(sim) == 0
            tested.append(sim.rod_stats.get("tested", 0))
            if full:
                sim.rod_coupling.clearance = None
        runs.append((sim, tested))
    (a, ta), (b, tb) = runs
    assert torch.equal(a.x_fluid, b.x_fluid) and torch.equal(a.v_fluid, b.v_fluid)
    assert torch.equal(a.rods.position, b.rods.position) and torch.equal(a.rods.momentum, b.rods.momentum)
    assert a.rod_stats["bounced"] == b.rod_stats["bounced"] > 0
    # the skin tests far fewer particles than the full search
    assert ta[-1] - ta[4] < 0.5 * (tb[-1] - tb[4])


@pytest.mark.parametrize("rng", ["torch", "counter"])
def test_rod_ghosts_fill_cut_cells_with_rigid_motion_plus_noise(rng):
    """Ghosts (eq. 3.16) of a rod moving with V and omega, no slip (B1 = 0): every ghost lies inside
    the rod; their number agrees between the torch and the counter-based generator (Poisson
    error); their velocities minus the rigid motion V + omega x d are Maxwell-Boltzmann at kT."""
    import math
    from engine.core.random_numbers import CounterRNG
    from engine.rods.coupling import fill_rod_ghosts
    from engine.core.kernels import make_kernels
    sc = Scene.from_dict({"box": {"cells": [30, 20, 20]}, "fluid": {"rule": "at", "n0": 10},
                          "rods": {"enabled": True, "count": 1, "aspect_ratio": 2.5, "B1": 0.0,
                                   "axis": [0.8, 0.6, 0.0]}, "run": {"dtype": "float64", "seed": 2}})
    sim = Simulation(sc)
    st = sim.rods
    st.momentum = st.mass * torch.tensor([[0.3, -0.1, 0.2]], dtype=torch.float64)
    st.angular_momentum = torch.tensor([[0.0, 0.05, 0.02]], dtype=torch.float64) * 1e4
    assert 0.01 < float(st.angular_velocity.norm()) < 0.2
    kT = 1.7
    counts, dev = {}, []
    for which in ("torch", rng):
        gen = torch.Generator().manual_seed(4)
        crng = CounterRNG(9, "cpu") if which == "counter" else None
        n = []
        for rep in range(20):
            shift = torch.rand(3, generator=gen, dtype=torch.float64) - 0.5
            x, v, rod = fill_rod_ghosts(shift, 10, kT, 1.0, st, sim.rod_shape, sim.rod_box, sim.rod_periodic, gen,
                                        torch.float64, "cpu", kernels=make_kernels(False), counter_rng=crng)
            assert (inside_rods(x.T, st.position, st.axis, sim.rod_shape, sim.rod_box, sim.rod_periodic,
                                sim.rod_occupancy()) >= 0).all()
            d = x.T - st.position
            rigid = st.velocity + torch.linalg.cross(st.angular_velocity.expand_as(d), d, dim=-1)
            if which == rng:
                dev.append(v.T - rigid)
            n.append(x.shape[1])
        counts[which] = sum(n)
    G = counts["torch"]
    assert G > 20 * 500
    assert abs(counts[rng] - G) < 4 * math.sqrt(2 * G)
    w = torch.cat(dev)
    assert float(w.mean(0).abs().max()) < 4 * math.sqrt(kT / w.shape[0])
    assert abs(float(w.var(0).mean()) / kT - 1) < 4 * math.sqrt(2 / (3 * w.shape[0]))


@pytest.mark.parametrize("rng", ["torch", "counter"])
def test_rod_ghosts_have_density_n0_in_the_rod_part_of_cut_cells(rng):
    """The ghosts (eq. 3.16) are a Poisson process of density n0 in the part of the rod that lies
    in shifted cells not entirely inside it: over 30 grid shifts their number agrees with n0 times
    that volume, measured apart by Monte Carlo (uniform points in the rod's bounding box, membership
    by inside_rods, each point's cell centre against the rod's waist), within the Poisson error;
    and their axial places and distances from the axis have the Monte Carlo points' distributions."""
    import math
    import numpy as np
    from scipy import stats
    from engine.core.random_numbers import CounterRNG
    from engine.rods.coupling import fill_rod_ghosts
    from engine.core.kernels import make_kernels
    sc = Scene.from_dict({"box": {"cells": [30, 24, 24]}, "fluid": {"rule": "at", "n0": 8},
                          "rods": {"enabled": True, "count": 1, "radius": 1.5, "aspect_ratio": 3.0, "B1": 0.0,
                                   "axis": [0.48, 0.6, 0.64]}, "run": {"dtype": "float64", "seed": 3}})
    sim = Simulation(sc)
    st, shape = sim.rods, sim.rod_shape
    c, e = st.position[0].numpy(), st.axis[0].numpy()
    half = 0.5 * shape.length - shape.radius
    r_core = math.sqrt(shape.radius ** 2 - 0.25 * shape.spacing ** 2) - 0.8661
    gen = torch.Generator().manual_seed(8)
    mc = np.random.default_rng(1)
    crng = CounterRNG(5, "cpu") if rng == "counter" else None
    occ = sim.rod_occupancy()
    expected, var_mc, got, ax_g, ax_m, rad_g, rad_m = 0.0, 0.0, 0, [], [], [], []
    ext = half + shape.radius
    for rep in range(30):
        shift = torch.rand(3, generator=gen, dtype=torch.float64) - 0.5
        x, _, rod = fill_rod_ghosts(shift, 8.0, 1.0, 1.0, st, shape, sim.rod_box, sim.rod_periodic, gen,
                                    torch.float64, "cpu", kernels=make_kernels(False), counter_rng=crng)
        assert (rod == 0).all()
        d = x.T.numpy() - c
        d -= np.array(sim.rod_box) * np.round(d / np.array(sim.rod_box))
        got += d.shape[0]
        ax_g.append(d @ e)
        rad_g.append(np.linalg.norm(d - np.outer(d @ e, e), axis=1))
        # Monte Carlo: uniform points in the cube around the rod
        m = 40_000
        q = c + mc.uniform(-ext, ext, (m, 3))
        ins = inside_rods(torch.from_numpy(q), st.position, st.axis, shape, sim.rod_box, sim.rod_periodic, occ) >= 0
        s = shift.numpy()
        g = np.floor(q + s) + 0.5 - s - c
        t = np.clip(g @ e, -half, half)
        cut = np.linalg.norm(g - np.outer(t, e), axis=1) > r_core
        ok = ins.numpy() & cut
        scale = 8.0 * (2 * ext) ** 3                  # n0 x the cube's volume
        expected += scale * ok.mean()
        var_mc += scale ** 2 * ok.mean() * (1 - ok.mean()) / m
        dq = q[ok] - c
        ax_m.append(dq @ e)
        rad_m.append(np.linalg.norm(dq - np.outer(dq @ e, e), axis=1))
    sigma = math.sqrt(expected + var_mc)             # Poisson count + Monte Carlo error
    assert abs(got - expected) < 4 * sigma, (got, expected, sigma)
    assert stats.ks_2samp(np.concatenate(ax_g), np.concatenate(ax_m)).pvalue > 1e-3
    assert stats.ks_2samp(np.concatenate(rad_g), np.concatenate(rad_m)).pvalue > 1e-3


@pytest.mark.parametrize("rule, ghosts", [("at", "mirror"), ("at_a", "mirror"), ("srd", "thermal")])
def test_fluid_sharing_cells_with_ghosts_is_at_kT(rule, ghosts):
    """The ghosts' thermal part: for MPCD-AT and AT+a the collision draws it (the ghosts carry
    their mean velocity only, and their dv has variance 2 kT/m: fluid.cells.GHOST_NOISE_IN_COLLISION);
    SRD keeps the ghosts' own Maxwell-Boltzmann velocities. Either way, the fluid particles that
    share a cell with wall ghosts or with rod ghosts (a passive rod in a slit) are at kT after
    the collision. Too little ghost noise (dv of variance kT/m) cools a fluid particle of a cell
    with n_g ghosts among N by kT n_g / N^2, ~8 % here, far beyond the error. (SRD, which has no
    thermostat, runs 2.7 % hot in this slit with the mirror ghosts, whose reflected wall-flow
    average carries noise; with the zero-mean ghosts at 1.000, measured.)"""
    import math
    kT = 1.3
    sc = Scene.from_dict({"box": {"cells": [16, 10, 6]}, "fluid": {"rule": rule, "n0": 5, "dt": 0.1, "kT": kT},
                          "boundaries": {"walls": {"enabled": True, "ghosts": ghosts}},
                          "rods": {"enabled": True, "count": 1, "radius": 1.5, "aspect_ratio": 3.25, "B1": 0.0,
                                   "confinement": "constraint", "axis": [1.0, 0.0, 0.0]},
                          "run": {"dtype": "float64", "seed": 3}})
    sim = Simulation(sc)
    assert sim.ghost_noise_in_collision == (rule != "srd")
    sim.run(10)
    temps = {"wall": [], "rod": []}
    for _ in range(60):
        sim.run(2)
        N = sim.n_fluid
        cell = sim.bins.cell[N:]                              # the last collision's ghosts: cells
        z = sim._x[2, N:N + cell.shape[0]]                    # and heights
        behind = (z < 0) | (z > 6)                            # wall ghosts: behind a wall
        v = sim.v_fluid
        for kind, mine in (("wall", behind), ("rod", ~behind)):
            near = torch.isin(sim.bins.cell[:N], torch.unique(cell[mine]))
            temps[kind].append(float((v[:, near] ** 2).mean()) / kT)     # mass 1, fluid at rest
    for kind, t in temps.items():
        t = torch.tensor(t)
        err = float(t.std()) / math.sqrt(len(t))
        assert 0 < err < 0.01
        assert abs(float(t.mean()) - 1.0) < 4 * err + 0.003, (kind, float(t.mean()), err)


def test_occupancy_lists_every_rod_closer_than_its_margin_and_no_layer_beyond():
    """RodOccupancy lists a rod in the cell of every point closer than `margin` to the rod's
    capsule (random rods, half of them at integer heights, random points); and it lists no cell
    that only touches that distance at its edge: a rod of R = 1.5 at z = 3 between walls at 0 and
    6 reaches the layers 1..4 only (the top layer z in [5, 6) was listed, the bottom one not)."""
    from engine.rods.coupling import RodOccupancy
    from engine.rods.geometry import RodShape
    shape = RodShape(n_spheres=10, radius=1.5, aspect_ratio=3.25)
    box, periodic = [24.0, 20.0, 6.0], (True, True, False)
    gen = torch.Generator().manual_seed(7)
    R = 12
    pos = torch.rand(R, 3, generator=gen, dtype=torch.float64) * torch.tensor(box)
    pos[:, 2] = 3.0
    pos[::2, :2] = torch.round(pos[::2, :2])              # ends and boxes at integers too
    phi = torch.rand(R, generator=gen, dtype=torch.float64) * 6.283
    tilt = torch.where(torch.arange(R) % 3 == 0, 0.3, 0.0).to(torch.float64)
    ax = torch.stack((torch.cos(phi) * torch.cos(tilt), torch.sin(phi) * torch.cos(tilt), torch.sin(tilt)), 1)
    occ = RodOccupancy(pos, ax, shape, box, periodic)
    pts = torch.rand(200000, 3, generator=gen, dtype=torch.float64) * torch.tensor(box)
    cell = occ.cell_of(pts.T)
    cnt, st = occ.count.index_select(0, cell), occ.start.index_select(0, cell)
    for r in range(R):
        d = pts - pos[r]
        d[:, :2] -= torch.tensor(box[:2], dtype=torch.float64) * torch.round(d[:, :2] / torch.tensor(box[:2]))
        s = (d @ ax[r]).clamp(-shape.half_span, shape.half_span)
        dist = (d - s[:, None] * ax[r]).norm(dim=1) - shape.radius      # from the capsule
        close = torch.nonzero(dist < occ.margin).squeeze(1)
        assert close.numel() > 1000
        listed = torch.zeros(close.numel(), dtype=torch.bool)
        for j in range(int(occ.max_per_cell)):
            ok = cnt[close] > j
            idx = (st[close] + j).clamp(max=occ.rods.numel() - 1)
            listed |= ok & (occ.rods[idx] == r)
        assert bool(listed.all()), f"rod {r}: {int((~listed).sum())} points closer than the margin not listed"
    flat = RodOccupancy(pos[1::3], ax[1::3], shape, box, periodic)        # axes in the midplane
    layers = torch.arange(flat.count.numel()) // int(box[0] * box[1])
    covered = torch.unique(layers[flat.count > 0]).tolist()
    assert covered == [1, 2, 3, 4]
