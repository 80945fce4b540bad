"""Stability suite (issue 6, second part): stiff and extreme cases, each run and judged.

Every case function returns a list of rows (plain dicts): the case, its parameters, what was
measured and an ``outcome`` with a one-line ``detail``. Outcomes:

* ``stable``   -- ran to the end, finite, the case's criteria met (listed per case);
* ``unstable`` -- ran but a criterion failed (energy drift, overlap, temperature, momentum);
* ``failed``   -- the engine stopped with a SimulationError (message in ``detail``);
* ``rejected`` -- the engine refused the input (InputError, message in ``detail``);
* ``warned``   -- ran, and the engine warned (fast swimmers);
* ``caught`` / ``missed`` -- failure-detection cases: a provoked failure was (not) stopped with
  a message naming the step and the quantity.

`studies/stability_suite.py` runs the full-size suite (`snakemake --cores 1 stability`);
tests/test_stability.py runs small versions and asserts the physics. Sizes are keyword
arguments so both use the same code.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np
import torch

from engine.core import checkpoint
from engine import theory
from engine.core.errors import InputError, SimulationError
from engine.rods.geometry import RodShape
from engine.core.scene import Scene
from engine.core.simulation import Simulation

F64 = torch.float64
#: an overlap deeper than this fraction of the contact distance 2R is "beyond the bound"
#: (the engine's own health check, Simulation._check_rods, stops at the same bound)
OVERLAP_BOUND = 0.2
#: relative energy error of an isolated two-rod collision (max over the collision) counted as stable
ENERGY_DRIFT_LIMIT = 1e-2


def _row(case, outcome, detail="", **kw):
    r = {"case": case}
    r.update(kw)
    r["outcome"] = outcome
    r["detail"] = detail
    return r


def _run_guarded(sim, steps, callback=None, every=0):
    """Run; returns (None, wall) or (SimulationError message, wall)."""
    t0 = time.perf_counter()
    try:
        sim.run(steps, callback=callback, callback_every=every)
    except SimulationError as exc:
        return str(exc), time.perf_counter() - t0
    return None, time.perf_counter() - t0


# ----------------------------------------------------------------------------- 1. WCA vs substeps
def two_rod_collision(epsilon, substeps, dt=0.1, n0=10.0, alpha=2.5, radius=3.0, speed=0.14, time_units=10.0):
    """Isolated rods (no fluid): rod 0 along x hits rod 1 (along y) side-on, off-centre, at
    relative speed `speed` (default 0.14: two rods of B1 = 0.1 swimming head-on at ~v0 each). Returns the maximum relative energy
    error over the collision, the final one, and the smallest sphere distance / 2R."""
    from engine.rods.rigid_body import RigidRodIntegrator, RodState
    from engine.rods.steric import rod_wca_bruteforce
    sh = RodShape(aspect_ratio=alpha, radius=radius)
    box = (4 * sh.length, 4 * sh.length, 4 * sh.length)
    c = 0.5 * box[0]
    gap = 0.05
    # rod 1 (along y, shifted by 0.3 R) sits `gap` beyond contact with rod 0's front sphere
    pos = torch.tensor([[c, c, c], [c + 0.5 * sh.length + radius + gap, c + 0.3 * radius, c]], dtype=F64)
    ax = torch.tensor([[1.0, 0, 0], [0, 1.0, 0]], dtype=F64)
    st = RodState.from_shape(sh, n0, pos, ax)
    st.momentum[0, 0] = 0.5 * speed * st.mass
    st.momentum[1, 0] = -0.5 * speed * st.mass
    last = {}

    def wca(p, a):          # two rods: all sphere pairs directly (engine.rods.steric's reference path)
        last["r"] = rod_wca_bruteforce(p, a, sh, epsilon, box)
        return last["r"]

    integ = RigidRodIntegrator(dt, substeps, forces=[wca])
    integ.compute_forces(st)
    e0 = float(st.kinetic_energy() + st.potential)
    de, dmin, vmax = 0.0, float("inf"), 0.0
    finite = True
    for _ in range(int(round(time_units / dt))):
        integ.step(st)
        e = float(st.kinetic_energy() + st.potential)
        if not math.isfinite(e):
            finite = False
            break
        de = max(de, abs(e - e0) / e0)
        dmin = min(dmin, float(last["r"].min_pair_distance))
        vmax = max(vmax, float(st.potential))
    e_end = float(st.kinetic_energy() + st.potential)
    return {"collision_over": bool(finite and float(st.potential) < 1e-3 * e0),"energy_drift_max": de if finite else float("inf"),
            "energy_drift_final": abs(e_end - e0) / e0 if finite else float("inf"),
            "min_distance_over_2R": dmin / (2 * radius), "max_potential_over_E0": vmax / e0, "finite": finite,
            "rod_mass": st.mass, "collision_energy_kT": e0}


def wca_substeps(epsilons=(1e2, 1e3, 1e4, 1e5), substeps=(1, 2, 3, 5, 10, 20, 50), dt=0.1, n0=10.0, alpha=2.5,
                 speed=0.14, time_units=10.0):
    """WCA epsilon 1e2-1e5 kBT against MD substeps K: energy drift and maximum overlap of a
    two-rod collision; the engine's minimum K (theory.md_substeps_needed, omega dt/K <= 0.5) for
    comparison. Stable: finite, max energy error < 1e-2 of the collision energy, overlap < 20 % of 2R."""
    rows = []
    sh = RodShape(aspect_ratio=alpha)
    mass = sh.mass(n0)
    for eps in epsilons:
        k_min = theory.md_substeps_needed(eps, sh.radius, mass, dt)
        for k in substeps:
            t0 = time.perf_counter()
            r = two_rod_collision(eps, k, dt=dt, n0=n0, alpha=alpha, speed=speed, time_units=time_units)
            overlap = 1.0 - r["min_distance_over_2R"]
            if not r["finite"]:
                out, why = "unstable", "energy became NaN/Inf"
            elif overlap > OVERLAP_BOUND:
                out, why = "unstable", f"overlap {overlap:.2f} x 2R beyond the bound {OVERLAP_BOUND}"
            elif r["energy_drift_max"] > ENERGY_DRIFT_LIMIT:
                out, why = "unstable", f"energy error {r['energy_drift_max']:.2g} > {ENERGY_DRIFT_LIMIT:g}"
            else:
                out, why = "stable", f"energy error {r['energy_drift_max']:.2g}, overlap {overlap:.3f} x 2R"
            rows.append(_row("wca_substeps", out, why, epsilon=eps, substeps=k, dt=dt, n0=n0, alpha=alpha,
                             speed=speed, engine_min_substeps=k_min, engine_accepts=k >= k_min,
                             overlap_over_2R=overlap, wall_s=time.perf_counter() - t0, **r))
    return rows


# ----------------------------------------------------------------------------- helpers with fluid
def _rod_scene(cells, rule="at", n0=10.0, dt=None, walls=False, steps=100, seed=1, dtype="float32",
               observables=None, check_every=1, **rods):
    fluid = {"rule": rule, "n0": n0}
    if dt is not None:
        fluid["dt"] = dt
    else:
        fluid["dt"] = {"at_a": 0.02, "extended": 0.005}.get(rule, 0.1)
    r = {"enabled": True}
    r.update(rods)
    if "substeps" not in r and (walls or r.get("count", 0) != 1):
        sh = Scene.from_dict({"box": {"cells": list(cells)}, "fluid": fluid,
                              "rods": {**r, "substeps": 1}, "boundaries": {"walls": walls}}).rods.shape()
        r["substeps"] = theory.md_substeps_needed(r.get("epsilon", 1e4), sh.radius, sh.mass(n0), fluid["dt"])
    return Scene.from_dict({"box": {"cells": list(cells)}, "boundaries": {"walls": walls}, "fluid": fluid, "rods": r,
                            "observables": observables or {"every": 10},
                            "run": {"steps": steps, "seed": seed, "dtype": dtype, "check_every": check_every}})


def _min_rod_distance(sim):
    """Smallest centre distance between spheres of different rods (minimum image), all pairs."""
    st, sh = sim.rods, sim.rod_shape
    n = st.position.shape[0]
    if n < 2:
        return float("inf")
    off = sh.offsets(dtype=st.position.dtype, device=st.position.device)
    x = (st.position.unsqueeze(1) + off.view(1, -1, 1) * st.axis.unsqueeze(1)).reshape(-1, 3)
    rod = torch.arange(n, device=x.device).repeat_interleave(off.numel())
    d = x.unsqueeze(1) - x.unsqueeze(0)
    for i in range(3):
        if sim.rod_periodic[i]:
            d[..., i] -= sim.rod_box[i] * torch.round(d[..., i] / sim.rod_box[i])
    r = d.norm(dim=-1)
    r[rod.unsqueeze(1) == rod.unsqueeze(0)] = float("inf")
    return float(r.min())


def _momentum_scale(sim):
    f = sim.scene.fluid
    return math.sqrt(sim.n_fluid * f.mass * f.kT)


# ----------------------------------------------------------------------------- 2. dense start
def dense_start(phi=0.77, alpha=4.75, cells=(58, 36, 9), n0=10.0, rule="at", steps=100, seed=1, substeps=None,
                epsilon=1e4):
    """Lattice start at phi = 0.77, alpha = 4.75 (the densest state-diagram point) in a slit,
    midplane constraint; every step: smallest sphere distance between rods, fluid particles
    inside rods (the engine's check_every = 1). Stable: no SimulationError, overlap < 20 % of 2R."""
    kw = {} if substeps is None else {"substeps": substeps}
    sc = _rod_scene(cells, rule=rule, n0=n0, walls=True, steps=steps, seed=seed, phi=phi, aspect_ratio=alpha,
                    confinement="constraint", epsilon=epsilon, **kw)
    sim = Simulation(sc)
    d0 = _min_rod_distance(sim)
    dmins = []

    def cb(s):
        dmins.append(_min_rod_distance(s))

    err, wall = _run_guarded(sim, steps, cb, 1)
    two_r = 2 * sim.rod_shape.radius
    dmin = min(dmins) if dmins else float("nan")
    overlap = 1.0 - dmin / two_r
    params = dict(phi_target=phi, phi=float(sim.rods.position.shape[0] * sim.rod_shape.midplane_area
                                            / (cells[0] * cells[1])),
                  alpha=alpha, cells=list(cells), n0=n0, rule=rule, steps=steps, steps_done=sim.step_count,
                  n_rods=int(sim.rods.position.shape[0]), substeps=sc.rods.substeps, epsilon=epsilon,
                  start_min_distance_over_2R=d0 / two_r, min_distance_over_2R=dmin / two_r,
                  overlap_over_2R=overlap, repaired=sim.rod_stats["repaired"],
                  relocated=sim.rod_stats.get("relocated", 0), wall_s=wall)
    if err:
        return [_row("dense_start", "failed", err, **params)]
    if overlap > OVERLAP_BOUND:
        return [_row("dense_start", "unstable", f"overlap {overlap:.2f} x 2R", **params)]
    return [_row("dense_start", "stable", f"{steps} steps, deepest overlap {max(overlap, 0):.3f} x 2R, "
                 f"{params['relocated']} fluid particles relocated out of rod lenses", **params)]


# ----------------------------------------------------------------------------- single-rod runs
def single_rod(cells=None, rule="at", n0=10.0, dt=None, steps=300, seed=1, alpha=2.5, chi=0.0, B1=0.1,
               dtype="float32", temperature=False):
    """One rod in a periodic bulk box (rod along x): swim speed <v.e>/v0, fluid+rod momentum
    drift (per sqrt(N m kT)), kinetic temperature, health checked every step."""
    from engine.stats import block_error
    sh = RodShape(aspect_ratio=alpha, chi=chi, B1=B1)
    if cells is None:
        cells = (int(math.ceil(sh.length)) + 32, 16, 16)
    obs = {"every": 1, "temperature": True} if temperature else {"every": 10}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sc = _rod_scene(cells, rule=rule, n0=n0, dt=dt, steps=steps, seed=seed, dtype=dtype, count=1,
                        aspect_ratio=alpha, chi=chi, B1=B1, trajectory_every=1, observables=obs, check_every=10)
        sim = Simulation(sc)
    warned = [str(w.message) for w in caught if "fast swimmers" in str(w.message)]
    p0 = sim.total_momentum_with_rods()
    err, wall = _run_guarded(sim, steps)
    traj = next(o for o in sim.observers if o.name == "rod_trajectory")
    a = np.asarray(traj.values)
    out = {"cells": list(cells), "rule": rule, "n0": n0, "dt": sc.fluid.dt, "alpha": sh.aspect_ratio, "chi": chi,
           "B1": B1, "steps": steps, "steps_done": sim.step_count, "wall_s": wall, "error": err,
           "warnings": warned, "swimmer_numbers": dict(sim.swimmer_numbers)}
    v0 = 2.0 / 3.0 * B1
    skip = min(len(a) // 5, int(math.ceil(20.0 / sc.fluid.dt)))
    if len(a) > skip + 10:
        v = (a[skip:, 2, 0, :] * a[skip:, 1, 0, :]).sum(-1)
        m, e = block_error(v / v0)
        out["v_over_v0"], out["v_over_v0_err"] = float(m), float(e)
        eta = sim.swimmer_numbers["eta"]
        meas = theory.swimmer_numbers(sh.radius, sh.length, m * v0, n0, eta, sc.fluid.kT, sc.fluid.mass)
        out["mach_measured"], out["reynolds_measured"] = meas["mach"], meas["reynolds"]
    out["momentum_drift"] = float((sim.total_momentum_with_rods() - p0).norm()) / _momentum_scale(sim)
    out["finite"] = bool(torch.isfinite(sim.v_fluid).all() and torch.isfinite(sim.rods.position).all())
    if temperature:
        t = next(o for o in sim.observers if o.name == "temperature").series()
        if t.size:
            out["kT"] = float(np.mean(t[len(t) // 5:]))
    return out


def half_passive(chis=(-1.0, 1.0), rule="at", steps=300, alpha=2.5, cells=None):
    """chi = -1 (pusher: only the back half drives the fluid) and chi = +1 (puller: only the
    front half). Stable: no SimulationError, finite, momentum conserved to < 1e-4 of
    sqrt(N m kT), the rod swims forward (v/v0 > 0)."""
    rows = []
    for chi in chis:
        r = single_rod(cells=cells, rule=rule, steps=steps, alpha=alpha, chi=chi)
        rows.append(_judge_single("half_passive", r, require_forward=True))
    return rows


def largest_aspect_ratio(rule="at", steps=300, cells=None):
    """The longest rod the engine allows, alpha = 1 + (N_sq - 1) 0.85 R / (2R) = 4.825 for 10
    spheres (spacing d = 0.85 R; the papers go to 4.75), single rod in bulk."""
    from engine.rods.geometry import MAX_SPACING_OVER_R
    a_max = 1.0 + 9 * MAX_SPACING_OVER_R / 2.0
    r = single_rod(cells=cells, rule=rule, steps=steps, alpha=a_max)
    row = _judge_single("largest_aspect_ratio", r, require_forward=True)
    try:
        RodShape(aspect_ratio=a_max * 1.01)
        row["beyond_max"] = "accepted"
    except InputError as exc:
        row["beyond_max"] = f"rejected: {exc}"
    return [row]


def _judge_single(case, r, require_forward=False, kT_tol=None):
    if r["error"]:
        return _row(case, "failed", r["error"], **r)
    if not r["finite"]:
        return _row(case, "unstable", "NaN/Inf", **r)
    if r["momentum_drift"] > 1e-4:
        return _row(case, "unstable", f"momentum drift {r['momentum_drift']:.2g} of sqrt(N m kT)", **r)
    if require_forward and not r.get("v_over_v0", 0.0) > 0:
        return _row(case, "unstable", f"rod does not swim forward (v/v0 = {r.get('v_over_v0')})", **r)
    if kT_tol is not None and "kT" in r and abs(r["kT"] - 1.0) > kT_tol:
        return _row(case, "unstable", f"kT = {r['kT']:.4f} off by more than {kT_tol:g}", **r)
    if r["warnings"]:
        return _row(case, "warned", r["warnings"][0], **r)
    v = f"v/v0 = {r['v_over_v0']:.3f} ± {r['v_over_v0_err']:.3f}, " if "v_over_v0" in r else ""
    kt = f"kT = {r['kT']:.4f}, " if "kT" in r else ""
    return _row(case, "stable", f"{v}{kt}momentum drift {r['momentum_drift']:.1e}", **r)


# ----------------------------------------------------------------------------- 5. dt edges
DT_EDGES = {"at": (0.01, 0.1, 0.5, 1.0), "extended": (0.001, 0.005, 0.02, 0.05), "at_a": (0.005, 0.02, 0.1)}


def dt_edges(dts=None, time_units=20.0, max_steps=1500, alpha=1.75, cells=(24, 16, 16)):
    """dt at the edges of each rule's useful range with one rod: health, kT, momentum, swim
    speed; plus what limits the range: mean free path lambda = dt sqrt(kT/m), Schmidt number
    Sc = nu / D (MPCD-AT, D = kT dt [n/(n-1+e^-n) - 1/2] / m, thesis eq. 3.10 family) and, for the
    extended rule, beta/beta_id (eq. 43) -- its advantage fades as dt grows."""
    rows = []
    for rule, values in (dts or DT_EDGES).items():
        for dt in values:
            steps = int(min(max_steps, max(100, round(time_units / dt))))
            r = single_rod(cells=cells, rule=rule, dt=dt, steps=steps, alpha=alpha, n0=20.0 if rule == "extended"
                           else 10.0, temperature=True)
            n = r["n0"]
            r["mean_free_path"] = dt
            eta = r["swimmer_numbers"]["eta"]
            if rule == "at":
                D = dt * (n / (n - 1 + math.exp(-n)) - 0.5)
                r["schmidt"] = eta / n / D
            if rule == "extended":
                r["beta_ratio_theory"] = float(theory.extended_compressibility_ratio(n, dt, 0.01))
            r["eta_theory"] = eta
            # the extended rule's angular-momentum correction cools by ~1 % at n0 = 20 (README)
            rows.append(_judge_single("dt_edges", r, kT_tol=0.05))
    return rows


# ----------------------------------------------------------------------------- 6. small n0
def small_n0(n0s=(0.5, 1.0, 2.0, 3.0), rules=("at", "at_a", "extended", "srd"), cells=8, steps=400, seed=3):
    """Sparse fluids: many cells hold 0 or 1 particles. float64, periodic box, the temperature
    observable on. Stable: finite, total momentum conserved to round-off (< 1e-9 of
    sqrt(N m kT)), kT within 5 % (10 % for the extended rule, whose angular-momentum correction
    cools sparse cells)."""
    rows = []
    for rule in rules:
        for n0 in n0s:
            dt = {"at_a": 0.02, "extended": 0.005}.get(rule, 0.1)
            sc = Scene.from_dict({"box": {"cells": [cells] * 3}, "fluid": {"rule": rule, "n0": n0, "dt": dt},
                                  "observables": {"every": 1, "temperature": True},
                                  "run": {"steps": steps, "seed": seed, "dtype": "float64", "check_every": 10}})
            sim = Simulation(sc)
            p0 = sim.total_momentum()
            occ = []

            def cb(s):
                if len(occ) < 50:     # occupancy of the collision cells of this step (shifted grid)
                    L = torch.tensor(s.cells, dtype=s.dtype).view(3, 1)
                    c = torch.floor(torch.remainder(s.x_fluid + s.shift.view(3, 1), L)).long()
                    c = torch.minimum(c, L.long() - 1)
                    idx = c[0] + s.cells[0] * (c[1] + s.cells[1] * c[2])
                    cnt = torch.bincount(idx, minlength=int(s.volume))
                    occ.append((float((cnt == 0).double().mean()), float((cnt == 1).double().mean())))

            err, wall = _run_guarded(sim, steps, cb, 1)
            dp = float((sim.total_momentum() - p0).norm()) / _momentum_scale(sim)
            t = next(o for o in sim.observers if o.name == "temperature").series()
            kT = float(np.mean(t[len(t) // 4:])) if t.size else float("nan")
            finite = bool(torch.isfinite(sim.v_fluid).all())
            f0 = float(np.mean([o[0] for o in occ])) if occ else float("nan")
            f1 = float(np.mean([o[1] for o in occ])) if occ else float("nan")
            params = dict(rule=rule, n0=n0, dt=dt, cells=cells, steps=steps, n_particles=sim.n_fluid,
                          empty_cell_fraction=f0, single_cell_fraction=f1, poisson_empty=math.exp(-n0),
                          poisson_single=n0 * math.exp(-n0), momentum_drift=dp, kT=kT, finite=finite, wall_s=wall)
            tol = 0.10 if rule == "extended" else 0.05
            if err:
                rows.append(_row("small_n0", "failed", err, **params))
            elif not finite or not math.isfinite(kT):
                rows.append(_row("small_n0", "unstable", "NaN/Inf velocities", **params))
            elif dp > 1e-9:
                rows.append(_row("small_n0", "unstable", f"momentum drift {dp:.2g}", **params))
            elif abs(kT - 1.0) > tol:
                rows.append(_row("small_n0", "unstable", f"kT = {kT:.3f} (tolerance {tol:g})", **params))
            else:
                rows.append(_row("small_n0", "stable", f"kT = {kT:.4f}, momentum drift {dp:.1e}, "
                                 f"{100 * f0:.0f} % empty / {100 * f1:.0f} % single cells", **params))
    return rows


# ----------------------------------------------------------------------------- 7. precision
def precision(rules=("srd", "at", "at_a", "extended"), cells=8, steps=20000, n0=10.0, seed=5, samples=50):
    """float32 against float64 over a long run of a periodic fluid: total-momentum drift
    |P(t) - P(0)| (max over the run, per sqrt(N m kT)) and temperature drift (mean kinetic
    kT of the last tenth minus the first tenth; SRD conserves energy exactly, so its drift is
    pure round-off; the thermostatted rules fluctuate). Stable: float64 momentum drift < 1e-10,
    float32 < 1e-3, mean kT within 2 % of fluid.kT, and for SRD |kT drift| < 1e-4."""
    rows = []
    for rule in rules:
        dt = {"at_a": 0.02, "extended": 0.005}.get(rule, 0.1)
        n0_r = 20.0 if rule == "extended" else n0
        for dtype in ("float32", "float64"):
            sc = Scene.from_dict({"box": {"cells": [cells] * 3}, "fluid": {"rule": rule, "n0": n0_r, "dt": dt},
                                  "run": {"steps": steps, "seed": seed, "dtype": dtype, "check_every": 1000}})
            sim = Simulation(sc)
            p0 = sim.total_momentum()
            scale = _momentum_scale(sim)
            drift, kts = [], []

            def cb(s):
                drift.append(float((s.total_momentum() - p0).norm()) / scale)
                kts.append(2 * s.kinetic_energy() / (3 * s.n_fluid))

            err, wall = _run_guarded(sim, steps, cb, max(1, steps // samples))
            k = max(1, len(kts) // 10)
            kdrift = float(np.mean(kts[-k:]) - np.mean(kts[:k])) if kts else float("nan")
            kmean = float(np.mean(kts)) if kts else float("nan")
            params = dict(rule=rule, dtype=dtype, n0=n0_r, dt=dt, cells=cells, steps=steps, kT_mean=kmean,
                          momentum_drift_max=max(drift) if drift else float("nan"),
                          momentum_drift_final=drift[-1] if drift else float("nan"),
                          kT_start=float(np.mean(kts[:k])) if kts else float("nan"),
                          kT_end=float(np.mean(kts[-k:])) if kts else float("nan"), kT_drift=kdrift, wall_s=wall)
            lim = 1e-10 if dtype == "float64" else 1e-3
            if err:
                rows.append(_row("precision", "failed", err, **params))
            elif not params["momentum_drift_max"] <= lim:
                rows.append(_row("precision", "unstable", f"momentum drift {params['momentum_drift_max']:.2g} "
                                 f"> {lim:g}", **params))
            elif not abs(kmean - 1.0) < 0.02:
                rows.append(_row("precision", "unstable", f"mean kT {kmean:.4f}", **params))
            elif rule == "srd" and not abs(kdrift) < 1e-4:
                rows.append(_row("precision", "unstable", f"SRD (energy-conserving) kT drift {kdrift:+.2g}", **params))
            else:
                rows.append(_row("precision", "stable", f"momentum drift {params['momentum_drift_max']:.1e}, "
                                 f"kT drift {kdrift:+.1e} over {steps} steps", **params))
    return rows


# ----------------------------------------------------------------------------- 8. fast swimmers
def fast_swimmers(B1s=(0.05, 0.1, 0.3, 1.0), steps=200, alpha=2.5, cells=None):
    """Swimmers at increasing slip B1: Mach number Ma = v / sqrt(kT/m) and Reynolds number
    Re = rho v R / eta at the eq. (15) estimate (what the engine checks at set-up) and at the
    measured speed; the engine warns above Ma = 0.1 or Re = 1 (theory.MACH_LIMIT,
    REYNOLDS_LIMIT). Outcome `warned` above the limits, `stable` below."""
    rows = []
    for B1 in B1s:
        r = single_rod(cells=cells, steps=steps, alpha=alpha, B1=B1)
        sn = r["swimmer_numbers"]
        r["mach_estimate"], r["reynolds_estimate"] = sn["mach"], sn["reynolds"]
        r["mach_limit"], r["reynolds_limit"] = theory.MACH_LIMIT, theory.REYNOLDS_LIMIT
        rows.append(_judge_single("fast_swimmers", r))
    return rows


# ----------------------------------------------------------------------------- 9. failure detection
def _expect(case, what, fn, must_contain):
    """Run `fn`; `caught` if it raises SimulationError whose message has 'step N' and every
    word of `must_contain`."""
    try:
        fn()
    except SimulationError as exc:
        msg = str(exc)
        ok = msg.startswith("step ") and all(w in msg for w in must_contain)
        return _row(case, "caught" if ok else "missed", msg, provoked=what)
    return _row(case, "missed", "no SimulationError raised", provoked=what)


def failure_detection(tmp_dir=None):
    """Provoke each failure the engine must stop on and check the message (step, quantity,
    likely cause): NaN fluid velocity, temperature run-away (SRD without thermostat under a
    strong body force), rods overlapping (integrator substeps cut below the stiff-WCA need
    in a head-on collision), fluid inside a rod, NaN rod momentum; and through `mpcd run`, that a
    failed run writes its failing state (failed_state.pt; checkpoint.pt stays the last good
    one) and marks run.json failed with the message."""
    rows = []

    def nan_fluid():
        sim = Simulation(Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "at", "n0": 5},
                                          "run": {"check_every": 5}}))
        sim.run(3)
        sim.v_fluid[0, 7] = float("nan")
        sim.run(10)
    rows.append(_expect("failure_detection", "NaN fluid velocity", nan_fluid, ["NaN"]))

    def runaway():
        sim = Simulation(Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "srd", "n0": 5},
                                          "boundaries": {"body_force": {"kind": "uniform", "g": [0.5, 0, 0]}},
                                          "run": {"check_every": 10}}))
        sim.run(2000)
    rows.append(_expect("failure_detection", "temperature run-away (SRD, g = 0.5, no thermostat)", runaway,
                        ["temperature run-away", "likely cause"]))

    def overlap():
        # soft rods (eps = 1 kBT) swimming head-on (B1 = 1): the propulsion force far exceeds
        # the WCA barrier, the rods push into each other and the health check stops the run
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")          # fast swimmers, on purpose
            sc = _rod_scene((60, 40, 8), n0=4.0, walls=True, count=2, aspect_ratio=1.75, epsilon=1.0, B1=1.0,
                            confinement="constraint", check_every=1)
            sim = Simulation(sc)
        st = sim.rods
        st.position[0] = torch.tensor([20.0, 20.0, 4.0], dtype=sim.dtype)
        st.position[1] = torch.tensor([20.0 + sim.rod_shape.length + 0.05, 20.0, 4.0], dtype=sim.dtype)
        st.axis[0] = torch.tensor([1.0, 0.0, 0.0], dtype=sim.dtype)
        st.axis[1] = torch.tensor([-1.0, 0.0, 0.0], dtype=sim.dtype)
        sim.run(100)
    rows.append(_expect("failure_detection", "rods overlapping (eps = 1 kBT, B1 = 1, swimming head-on)",
                        overlap, ["rods overlap", "likely cause"]))

    def inside():
        sc = _rod_scene((40, 24, 16), n0=4.0, count=1, aspect_ratio=1.75, check_every=1)
        sim = Simulation(sc)
        sim.run(2)
        sim.x_fluid[:, 0] = sim.rods.position[0] + 0.1
        sim.check_health()        # a step would repair it first; the check finds it between steps
    rows.append(_expect("failure_detection", "fluid particle put inside a rod (health check)", inside,
                        ["inside rods", "likely cause"]))

    def nan_rod():
        sc = _rod_scene((40, 24, 16), n0=4.0, count=1, aspect_ratio=1.75, check_every=1)
        sim = Simulation(sc)
        sim.run(1)
        sim.rods.momentum[0, 0] = float("nan")
        sim.run(2)
    rows.append(_expect("failure_detection", "NaN rod momentum", nan_rod, ["NaN"]))

    rows.append(failed_run_writes_checkpoint(tmp_dir))
    return rows


def failed_run_writes_checkpoint(tmp_dir=None):
    """`mpcd run` of a scene that runs away: exit code 1, checkpoint.pt at the failing step,
    run.json status 'failed' with the message."""
    import json
    import os
    import tempfile

    import yaml

    from engine.cli import main
    own = tmp_dir is None
    d = tempfile.mkdtemp(prefix="mpcd_stability_") if own else str(tmp_dir)
    scene = {"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "srd", "n0": 5},
             "boundaries": {"body_force": {"kind": "uniform", "g": [0.5, 0, 0]}},
             "observables": {"every": 10, "temperature": True},
             "run": {"steps": 5000, "check_every": 10, "checkpoint_every": 0}}
    path = os.path.join(d, "runaway.yaml")
    with open(path, "w") as fh:
        yaml.safe_dump(scene, fh)
    out = os.path.join(d, "run")
    rc = main(["run", path, "--out", out, "--quiet"])
    ck = os.path.join(out, "failed_state.pt")
    meta = json.load(open(os.path.join(out, "run.json")))
    step = checkpoint.load(ck)["step"] if os.path.exists(ck) else None
    no_checkpoint = not os.path.exists(os.path.join(out, "checkpoint.pt"))   # checkpoint_every = 0: no good state
    ok = (rc == 1 and step is not None and no_checkpoint and meta.get("status") == "failed"
          and f"step {step}" in meta.get("message", ""))
    if own:
        import shutil
        shutil.rmtree(d, ignore_errors=True)
    return _row("failure_detection", "caught" if ok else "missed", meta.get("message", ""),
                provoked="`mpcd run` temperature run-away: failed_state.pt + run.json failed", exit_code=rc,
                checkpoint_step=step, status=meta.get("status"))


CASES = {"wca_substeps": wca_substeps, "dense_start": dense_start, "half_passive": half_passive,
         "largest_aspect_ratio": largest_aspect_ratio, "dt_edges": dt_edges, "small_n0": small_n0,
         "precision": precision, "fast_swimmers": fast_swimmers, "failure_detection": failure_detection}
