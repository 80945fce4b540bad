"""Validation cases: the engine's measured equation of state and viscosities against theory.

Each case builds a scene, runs it, and returns one JSON-able dict with at least
measured, theory, rel_error, stat_error (of measured), wall_s, particle_steps_per_s and the
parameters used. `mpcd validate NAME --json` prints it.

Defaults (box, steps) are chosen so that the statistical error is <= 3 % in well under
10 minutes on 2 cores (measured figures in README).
"""
from __future__ import annotations

import math
import time

import numpy as np

from engine import theory
from engine.fluid import rules

#: progress lines (steps, rate, time left) on stderr; `mpcd validate` switches them on
PROGRESS = False
from engine.core.scene import Scene
from engine.core.simulation import Simulation
from engine.stats import block_error

def fluid_params(rule, **over):
    """The papers' fluid section of `rule` (its Rule, engine.fluid.rules), `over` on top."""
    return rules.paper_parameters(rule, **over)


def _steps_for_time(t_units, dt):
    return int(math.ceil(t_units / dt))


def _finish(out, sim, t0, steps):
    wall = time.perf_counter() - t0
    out["wall_s"] = wall
    out["particle_steps"] = float(sim.n_fluid) * steps
    out["particle_steps_per_s"] = out["particle_steps"] / sim.wall_s if sim.wall_s else float("nan")
    out["rel_error"] = (out["measured"] - out["theory"]) / out["theory"] if out["theory"] else float("nan")
    out["rel_stat_error"] = out["stat_error"] / abs(out["theory"]) if out["theory"] else float("nan")
    return out


def _scene(fluid, cells, steps, equilibration, seed, device, dtype, compile=False, **extra):
    d = {"box": {"cells": list(cells)}, "fluid": fluid,
         "run": {"steps": steps, "equilibration": equilibration, "seed": seed, "device": device, "dtype": dtype,
                 "compile": bool(compile)}}
    for k, v in extra.items():
        d[k] = v
    return Scene.from_dict(d)


def validate_eos(rule="extended", n0=None, dt=None, c=None, probability=None, cells=8, steps=None,
                 seed=1, device="cpu", dtype="float32", compressibility=False, dn=2.0, **_):
    """Total pressure P = n kT + collisional momentum flux (eq. 11 of paper I) against theory
    (eq. 21 for the bounded extended rule, n kT for SRD/AT/AT+a). With `compressibility`,
    also beta/beta_id = kT / (dP/dn) from runs at n0 +- dn (eq. 43)."""
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    L = int(cells)
    steps = steps or 4000
    eq = max(200, _steps_for_time(5.0, f["dt"]) if rule != "extended" else 200)

    def measure(n):
        ff = dict(f, n0=n)
        sc = _scene(ff, (L, L, L), steps, eq, seed, device, dtype,
                    observables={"every": 1, "pressure": True})
        sim = Simulation(sc)
        sim.run(eq + steps, progress=PROGRESS)
        s = sim.summary()
        return sim, s["P"], s["P_err"]

    t0 = time.perf_counter()
    sim, P, Perr = measure(f["n0"])
    th = rules.pressure(f)
    pid = f["n0"] * f.get("kT", 1.0)
    out = {"case": "eos", "rule": rule, **f, "cells": [L, L, L], "steps": steps, "equilibration": eq,
           "seed": seed, "device": device, "dtype": dtype, "quantity": "P/P_id",
           "measured": P / pid, "theory": th["ratio"], "stat_error": Perr / pid,
           "P": P, "P_err": Perr, "P_theory": th["total"]}
    total_steps = eq + steps
    if compressibility:
        simp, Pp, Ppe = measure(f["n0"] + dn)
        simm, Pm, Pme = measure(f["n0"] - dn)
        dPdn = (Pp - Pm) / (2 * dn)
        dPdn_err = math.hypot(Ppe, Pme) / (2 * dn)
        kT = f.get("kT", 1.0)
        beta = kT / dPdn
        out["beta_ratio"] = beta
        out["beta_ratio_err"] = beta * dPdn_err / dPdn
        out["beta_ratio_theory"] = (theory.extended_compressibility_ratio(
            f["n0"], f["dt"], f.get("c", 0.01), f.get("probability", "bounded"), kT=kT)
            if rule == "extended" else 1.0)
        sim.wall_s += simp.wall_s + simm.wall_s
        total_steps *= 3
    return _finish(out, sim, t0, total_steps)


# defaults for the shear and Poiseuille cases, per rule: box edge and run length in MPCD time


def validate_shear(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                   shear_rate=None, seed=1, device="cpu", dtype="float32", **_):
    """Viscosity from Lees-Edwards shear: eta = (sigma_kin + sigma_coll)/rate with the kinetic
    part eq. (34) and the collisional part eq. (24) of paper I (thesis L6445, L6751)."""
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    L = int(cells or rules.get(rule).validation["shear"][0])
    steps = steps or _steps_for_time(rules.get(rule).validation["shear"][1], f["dt"])
    # the paper's rate 0.00625 at L = 64 moves the Lees-Edwards images by +-0.4: keep that
    rate = float(shear_rate) if shear_rate else 0.4 / L
    eq = _steps_for_time(20.0, f["dt"])
    sc = _scene(f, (L, L, L), steps, eq, seed, device, dtype,
                boundaries={"lees_edwards": {"shear_rate": rate}},
                observables={"every": 1, "shear_stress": True})
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(eq + steps, progress=PROGRESS)
    a = sim.observers[0].series()
    kin, ekin = block_error(a[:, 0])
    coll, ecoll = block_error(a[:, 1])
    tot, etot = block_error(a[:, 2])
    th = rules.viscosity(f)
    out = {"case": "shear", "rule": rule, **f, "cells": [L, L, L], "steps": steps, "equilibration": eq,
           "shear_rate": rate, "seed": seed, "device": device, "dtype": dtype, "quantity": "eta",
           "measured": tot / rate, "stat_error": etot / rate,
           "eta_kinetic": kin / rate, "eta_kinetic_err": ekin / rate, "eta_kinetic_theory": th["kinetic"],
           "eta_collisional": coll / rate, "eta_collisional_err": ecoll / rate,
           "eta_collisional_theory": th["collisional"]}
    _viscosity_reference(out, f)
    return _finish(out, sim, t0, eq + steps)


def poiseuille_profile(y, L, n0, g, eta, mass=1.0):
    """Double Poiseuille flow in a periodic L x 2L x L box, force +g (y < L), -g (y > L):
    v_x = (rho g / 2 eta) y (L - y) on [0, L], mirrored with opposite sign on [L, 2L]."""
    y = np.asarray(y, dtype=float)
    rho = n0 * mass
    up = y < L
    yy = np.where(up, y, y - L)
    return np.where(up, 1.0, -1.0) * rho * g / (2 * eta) * yy * (L - yy)


def _viscosity_reference(out, f):
    """The reference of a viscosity case: the first of rules.viscosity_references (exact
    theory, else measured reference, else approximation), its kind and source, and all others."""
    refs = rules.viscosity_references(f)
    out.update(theory=refs[0]["value"], theory_error=refs[0]["error"], reference_kind=refs[0]["kind"],
               reference_name=refs[0]["name"], references=refs)
    return out


def _mode_error(series, tau, sample_dt):
    """Mean and error of a flow mode's amplitude (a time series sampled every sample_dt): the
    block error (with its autocorrelation floor), raised to std sqrt(2 tau / T) where that is
    larger. The mode's thermal fluctuations decay with the relaxation time tau of its start-up
    (Onsager regression), so the integrated autocorrelation time is tau; runs of a few tens of tau
    are too short for the blocking plateau (six seeds of a Kolmogorov flow over 25 tau gave
    chi^2 = 16.6 for 5 dof with the block error alone)."""
    m, e = block_error(series)
    T = len(series) * sample_dt
    floor = float(np.std(series, ddof=1)) * math.sqrt(2.0 * tau / T) if len(series) > 1 else float("nan")
    return m, max(e, floor)


def _startup(sim, t, amp, tau_guess, steps_total):
    """Measured start-up of a flow from rest: fit amp(t) = A (1 - exp(-t/tau)) (stats.relaxation_fit)
    and discard the first DISCARD_RELAXATION_TIMES tau. Returns (first sample kept, info)."""
    from engine.stats import DISCARD_RELAXATION_TIMES, relaxation_fit
    a_inf, tau, tau_err = relaxation_fit(t, amp, tau_guess)
    t_discard = DISCARD_RELAXATION_TIMES * tau
    first = int(np.searchsorted(t, t_discard))
    info = {"relaxation_time": tau, "relaxation_time_error": tau_err, "relaxation_time_theory": tau_guess,
            "relaxation_time_source": "measured" if np.isfinite(tau_err) else "theory (fit failed)",
            "discarded_time": float(t_discard), "equilibration": int(round(t_discard / sim.scene.fluid.dt)),
            "steps": int(steps_total - round(t_discard / sim.scene.fluid.dt)),
            # less than a third of the run left after the transient: the average is not reliable
            "transient_ok": bool(first < 2 * len(t) // 3)}
    return min(first, len(t) - 2), info


def validate_poiseuille(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                        g=None, seed=1, device="cpu", dtype="float32", callback=None, callback_every=0, **_):
    """Viscosity from a double Poiseuille flow (paper I sec. V A 2, thesis L6925): periodic
    L x 2L x L box, body force +-g; eta from a least-squares fit of the two parabolic profiles
    (equivalent to eta = dp L / (8 v_max) with dp/L = n0 m g, but using every bin). The flow
    starts from rest; the start-up of its slowest mode is fitted (relaxation time
    tau = rho L^2 / (pi^2 eta)) and the first 7 measured tau are discarded, so no reference value
    enters the measurement. `steps` is the run after 8 expected tau of start-up.
    `callback(sim)` is called every `callback_every` steps (Simulation.run), e.g. to evaluate the
    running average at several run lengths of one run."""
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    L = int(cells or rules.get(rule).validation["poiseuille"][0])
    steps = steps or _steps_for_time(rules.get(rule).validation["poiseuille"][1], f["dt"])
    eta_guess = rules.viscosity(f)["total"]   # sets only the force and the start-up length
    if g is None:   # v_max about 0.05 (Mach number ~0.05)
        g = 0.05 * 8 * eta_guess / (f["n0"] * L * L)
    tau = f["n0"] * L * L / (math.pi ** 2 * eta_guess)
    startup = _steps_for_time(8 * tau, f["dt"])
    every = 5
    sc = _scene(f, (L, 2 * L, L), startup + steps, 0, seed, device, dtype,
                boundaries={"body_force": {"kind": "double_poiseuille", "g": [g, 0.0, 0.0]}},
                observables={"every": every, "profiles": [{"quantity": "vx", "axis": "y", "bins": 2 * L}]})
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(startup + steps, progress=PROGRESS, callback=callback, callback_every=callback_every)
    prof = sim.observers[0].series()                     # (T, 2L)
    y = (np.arange(2 * L) + 0.5)
    shape = poiseuille_profile(y, L, f["n0"], g, 1.0)     # profile for eta = 1
    # v = shape / eta  ->  least squares for 1/eta per sample, then block errors over time
    inv_eta = (prof @ shape) / (shape @ shape)
    tt = (np.arange(len(inv_eta)) + 1) * every * f["dt"]
    first, info = _startup(sim, tt, inv_eta, tau, startup + steps)
    m, e = _mode_error(inv_eta[first:], info["relaxation_time"], every * f["dt"])
    eta = 1.0 / m
    vmax = np.asarray(prof[first:].mean(0))
    out = {"case": "poiseuille", "rule": rule, **f, "cells": [L, 2 * L, L], **info,
           "g": g, "seed": seed, "device": device, "dtype": dtype, "quantity": "eta",
           "measured": eta, "stat_error": eta * e / m,
           "v_max_measured": float(0.5 * (vmax[:L].max() - vmax[L:].min())),
           "profile_y": y.tolist(), "profile_vx": vmax.tolist()}
    _viscosity_reference(out, f)
    out["v_max_theory"] = f["n0"] * g * L * L / (8 * out["theory"])
    return _finish(out, sim, t0, startup + steps)


# box cross-section L, wavelength Ly and run length (time units) per rule


def kolmogorov_shape(Ly: int, bins: int):
    """sin(2 pi y / Ly) averaged over each of `bins` equal bins in y (the profile observer
    averages over its bins: the bin average of sin is sin(centre) sinc(k w / 2))."""
    w = Ly / bins
    yc = (np.arange(bins) + 0.5) * w
    k = 2.0 * math.pi / Ly
    return np.sin(k * yc) * np.sinc(k * w / (2.0 * math.pi))


def validate_kolmogorov(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                        g=None, seed=1, device="cpu", dtype="float32", length=None, **_):
    """Viscosity from Kolmogorov flow: periodic L x Ly x L box, body force g sin(k y) along x with
    k = 2 pi / Ly. The steady flow is u_x = A sin(k y) with A = n m g / (eta k^2), so
    eta = n m g / (k^2 A): one smooth mode, no force jumps, no walls. A is the least-squares
    amplitude of the measured profile on the bin-averaged sine. The flow starts from rest; its
    start-up A (1 - exp(-t/tau)), tau = rho / (eta k^2), is fitted, giving a second, dynamic
    estimate of eta, and the first 7 measured tau are discarded. `cells` = L, `length` = Ly,
    `steps` = the run after 8 expected tau (defaults per rule: the Rule's `validation`)."""
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    dL, dLy, dT = rules.get(rule).validation["kolmogorov"]
    L, Ly = int(cells or dL), int(length or dLy)
    steps = steps or _steps_for_time(dT, f["dt"])
    k = 2.0 * math.pi / Ly
    eta_guess = rules.viscosity(f)["total"]       # sets only the force and the start-up length
    rho = f["n0"] * f.get("mass", 1.0)
    if g is None:   # amplitude about 0.1 (Mach number 0.1, Reynolds number rho A / (eta k) < 1)
        g = 0.1 * eta_guess * k * k / rho
    tau = rho / (eta_guess * k * k)
    startup = _steps_for_time(8 * tau, f["dt"])
    every = 5
    sc = _scene(f, (L, Ly, L), startup + steps, 0, seed, device, dtype,
                boundaries={"body_force": {"kind": "kolmogorov", "g": [g, 0.0, 0.0]}},
                observables={"every": every, "profiles": [{"quantity": "vx", "axis": "y", "bins": Ly}]})
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(startup + steps, progress=PROGRESS)
    prof = sim.observers[0].series()                      # (T, Ly)
    shape = kolmogorov_shape(Ly, Ly)
    amp = (prof @ shape) / (shape @ shape)
    tt = (np.arange(len(amp)) + 1) * every * f["dt"]
    first, info = _startup(sim, tt, amp, tau, startup + steps)
    m, e = _mode_error(amp[first:], info["relaxation_time"], every * f["dt"])
    eta = rho * g / (k * k * m)
    out = {"case": "kolmogorov", "rule": rule, **f, "cells": [L, Ly, L], **info, "g": g, "wave_number": k,
           "seed": seed, "device": device, "dtype": dtype, "quantity": "eta",
           "measured": eta, "stat_error": eta * e / abs(m), "amplitude": m, "amplitude_error": e,
           "eta_from_relaxation": rho / (k * k * info["relaxation_time"]),
           "eta_from_relaxation_error": rho / (k * k) * info["relaxation_time_error"] / info["relaxation_time"] ** 2}
    _viscosity_reference(out, f)
    return _finish(out, sim, t0, startup + steps)


def validate_swim(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                  aspect_ratio=2.5, chi=0.0, beta=0.0, B1=0.1, seed=1, device="cpu", dtype="float32", compile=False,
                  **_):
    """Swim speed of one squirmer rod in a periodic bulk box, <v . e> in units of v0 = 2/3 B1,
    against the surface-average estimate eq. (15) of paper 1 (thesis L4740, which
    overestimates) and the papers' simulations (1.1-1.2 v0, paper II L8329).
    Box: (l_S + 2W) x W x W with W = `cells` (default 8R = 24), rod along x at the centre;
    the first 20 MPCD time units are discarded (start-up)."""
    from engine.rods.geometry import RodShape
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    shape = RodShape(aspect_ratio=aspect_ratio if aspect_ratio != 1 else None,
                     spacing=0.0 if aspect_ratio == 1 else None, n_spheres=10, chi=chi, beta=beta, B1=B1)
    W = int(cells or 24)
    Lx = int(math.ceil(shape.length)) + 2 * W
    steps = steps or _steps_for_time(300.0, f["dt"])
    eq = _steps_for_time(20.0, f["dt"])
    rods = {"enabled": True, "count": 1, "n_spheres": 10, "aspect_ratio": shape.length / (2 * shape.radius),
            "chi": chi, "beta": beta, "B1": B1, "axis": [1.0, 0.0, 0.0], "trajectory_every": 1}
    sc = _scene(f, (Lx, W, W), steps, eq, seed, device, dtype, compile=compile, rods=rods)
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(eq + steps, progress=PROGRESS)
    traj = np.asarray(sim.observers[0].values)             # (T, 4, 1, 3)
    v_along = (traj[:, 2, 0, :] * traj[:, 1, 0, :]).sum(-1)
    v0 = 2.0 / 3.0 * B1
    m, e = block_error(v_along / v0)
    out = {"case": "swim", "rule": rule, **f, "cells": [Lx, W, W], "steps": steps, "equilibration": eq,
           "aspect_ratio": shape.length / (2 * shape.radius), "chi": chi, "beta": beta, "B1": B1,
           "seed": seed, "device": device, "dtype": dtype, "quantity": "v/v0",
           "measured": m, "stat_error": e, "theory": theory.rod_swim_speed_estimate(shape) / v0,
           "theory_name": "eq. (15) surface average (an overestimate)", "papers": [1.1, 1.2],
           "bounced_per_step": sim.rod_stats["bounced"] / (eq + steps)}
    return _finish(out, sim, t0, eq + steps)


MULTIPOLES = {  # name: (mode n, expected exponent) -- physics.md sec. 4
    "bulk": {"source_dipole": (1, -3.0), "force_dipole": (2, -2.0), "force_quadrupole": (3, -3.0)},
    "slit": {"source_dipole": (1, -2.0), "force_dipole": (2, -3.0), "force_quadrupole": (3, -4.0)},
}


def validate_multipoles(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                        aspect_ratio=4.0, chi=-1.0, kind="bulk", dz=None, B1=0.1, seed=1, device="cpu",
                        dtype="float32", compile=False, callback=None, callback_every=0, **_):
    """Flow-field multipoles of one rod (paper 1 L4074-L4300; paper II L8125): the axisymmetric
    (bulk) or height-averaged (slit) radial velocity around the rod in its co-moving frame,
    projected on P_n(cos theta) or cos(n phi) (analysis.BulkMultipoles / SlitMultipoles) and
    fitted by free power laws beyond the rod (r > l_S/2 + R). `measured` is the exponent of the
    leading mode (bulk: force dipole, expected -2; slit: source dipole, expected -2);
    `exponents` maps every mode to (exponent, error). The papers average 5e6-1e7 steps in
    boxes of L = 100-200; the defaults here are a small, short check. `callback(sim)`, called
    every `callback_every` steps (as in validate_poiseuille), sees the partial averages
    (studies/error_vs_runtime.py uses it for error against run length)."""
    from analysis.multipoles import BulkMultipoles, SlitMultipoles
    from engine.rods.geometry import RodShape
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    shape = RodShape(aspect_ratio=aspect_ratio, n_spheres=10, chi=chi, B1=B1)
    W = int(cells or 48)
    walls = kind == "slit"
    Lz = int(dz or 18) if walls else W
    steps = steps or _steps_for_time(400.0, f["dt"])
    eq = _steps_for_time(20.0, f["dt"])
    rods = {"enabled": True, "count": 1, "aspect_ratio": aspect_ratio, "chi": chi, "B1": B1,
            "axis": [1.0, 0.0, 0.0], "confinement": "constraint" if walls else "none", "trajectory_every": 10}
    sc = _scene(f, (W, W, Lz), steps, eq, seed, device, dtype, compile=compile, rods=rods,
                boundaries={"walls": walls},
                observables={"every": 2, "flow_field": {"kind": kind, "r_max": 0.5 * W, "bins_r": 48}})
    t0 = time.perf_counter()
    sim = Simulation(sc)
    sim.run(eq + steps, progress=PROGRESS, callback=callback, callback_every=callback_every)
    ff = next(o for o in sim.observers if o.name == "flow_field").arrays()
    proj = (BulkMultipoles if kind == "bulk" else SlitMultipoles)(n_max=3).compute(ff["radius"], ff["angle"],
                                                                                  np.nan_to_num(ff["u"]))
    r_min = 0.5 * shape.length + shape.radius
    exps = {}
    for name, (n, expected) in MULTIPOLES[kind].items():
        pl = proj.power_law(n, r_min=r_min, r_max=0.45 * W)
        exps[name] = {"mode": n, "exponent": pl.exponent, "error": pl.exponent_error, "expected": expected,
                      "r_squared": pl.r_squared, "r_range": [pl.x_min, pl.x_max]}
    if kind == "bulk":
        # what a point force / source dipole shows in the same periodic box, binned and fitted the
        # same way (analysis.periodic_stokes): the size of the periodic-image effect on the fit
        from analysis.periodic_stokes import PeriodicDipoleFlow
        for name in ("source_dipole", "force_dipole"):
            ref = PeriodicDipoleFlow(name, W).compute()
            p, pe = ref.exponent(r_min, 0.45 * W, bins_r=48, field_r_max=0.5 * W)
            exps[name]["periodic_point_dipole"] = {"exponent": p, "error": pe}
    lead = "force_dipole" if kind == "bulk" else "source_dipole"
    out = {"case": "multipoles", "kind": kind, "rule": rule, **f, "cells": [W, W, Lz], "steps": steps,
           "equilibration": eq, "aspect_ratio": aspect_ratio, "chi": chi, "B1": B1, "seed": seed,
           "device": device, "dtype": dtype, "quantity": f"{lead} exponent",
           "measured": exps[lead]["exponent"], "stat_error": exps[lead]["error"],
           "theory": exps[lead]["expected"], "exponents": exps}
    return _finish(out, sim, t0, eq + steps)


DIPOLE_CHIS = (-1.0, -0.5, 0.0, 0.5, 1.0)


def _dipole_scene(f, kind, W, Lz, radius, aspect_ratio, chi, B1, steps, eq, seed, device, dtype, compile,
                  ghosts):
    rods = {"enabled": True, "count": 1, "aspect_ratio": aspect_ratio, "chi": float(chi), "B1": B1,
            "axis": [1.0, 0.0, 0.0], "trajectory_every": 1}
    if radius is not None:
        rods["radius"] = float(radius)
    boundaries = {}
    if kind == "slit":
        rods["confinement"] = "constraint"
        boundaries["walls"] = {"enabled": True, **({"ghosts": ghosts} if ghosts else {})}
    return _scene(f, (W, W, Lz), steps, eq, seed, device, dtype, compile=compile, rods=rods,
                  boundaries=boundaries,
                  observables={"every": 2, "flow_field": {"kind": kind, "r_max": 0.5 * W, "bins_r": 40}})


def _dipole_modes(kind, ff, u, r_min, r_max):
    """Force-dipole coefficient (and, in the slit, the source dipole's) of one flow-field average.
    Bulk: u_r,2(r) = A2 r^-2 + B2 r^-4 (paper IV eq. 9 and below, thesis L9540-L9548).
    Slit: u_r,n(r) = (A_n + B_n) r^-(n+1), so mode 2 (force dipole plus source quadrupole) ~ r^-3
    and mode 1 (source dipole) ~ r^-2 (paper IV sec. 3.2, thesis L9589-L9596)."""
    from analysis.multipoles import BulkMultipoles, SlitMultipoles
    if kind == "bulk":
        proj = BulkMultipoles(n_max=2).compute(ff["radius"], ff["angle"], np.nan_to_num(u))
        return proj.fit(2, r_min=r_min, r_max=r_max).coefficients[0], float("nan")
    proj = SlitMultipoles(n_max=2).compute(ff["radius"], ff["angle"], np.nan_to_num(u))
    return (proj.fit(2, r_min=r_min, r_max=r_max).coefficients[0],
            proj.fit(1, r_min=r_min, r_max=r_max).coefficients[0])


def validate_dipole(rule="at", n0=None, dt=None, c=None, probability=None, cells=None, steps=None,
                    aspect_ratio=2.5, chis=DIPOLE_CHIS, B1=0.1, seed=1, device="cpu", dtype="float32",
                    compile=False, blocks=8, kind="bulk", dz=None, radius=None, ghosts=None, **_):
    """Force-dipole coefficient A2 of one rod against the pusher/puller parameter chi (paper 4
    fig. 1b and fig. 2, thesis L9545-L9569 and L9570-L9645): per chi one run of `steps` in a
    W x W x W box (`kind` = "bulk") or a W x W x dz Hele-Shaw slit (`kind` = "slit", walls normal
    to z, the rod held in the midplane), W = `cells` (default 40), with the rod's co-moving flow
    field. Bulk: u_r,2(r) = 5/2 int u_r P2 sin(theta) dtheta is fitted by A2 r^-2 + B2 r^-4 for r
    between l_S/2 + R and 0.45 W, as in the paper. Slit: the height-averaged cos(2 phi) mode is
    fitted by A2 r^-3 and the cos(phi) mode (source dipole) by A1 r^-2 over the same range; their
    ratio |A2 / A1| is the distance beyond which the source dipole dominates (paper IV: ~8 l_S at
    chi = -1, dz = 6R, alpha = 3.25). The error of each coefficient is the spread over `blocks`
    time blocks of each run (flow fields of consecutive blocks are independent once a block is
    longer than the flow's relaxation time).
    A2 must be linear in chi (the slip, and so the Stokes flow, is linear in the envelope): the
    fit A2 = a + b chi must leave a reduced chi^2 of order 1 and a quadratic term consistent with
    0; A2 changes sign with chi. `measured` is the reduced chi^2 of the linear fit, theory 1.
    The swim speed <v.e>/v0 per chi is reported too (nearly independent of chi, paper 4)."""
    from engine.rods.geometry import RodShape
    if kind not in ("bulk", "slit"):
        raise ValueError(f"kind: must be bulk or slit, got {kind!r}")
    f = fluid_params(rule, n0=n0, dt=dt, c=c, probability=probability)
    shape = RodShape(aspect_ratio=aspect_ratio, n_spheres=10, B1=B1,
                     **({"radius": float(radius)} if radius is not None else {}))
    W = int(cells or 40)
    Lz = W if kind == "bulk" else int(dz or round(6 * shape.radius))
    steps = steps or _steps_for_time(400.0, f["dt"])
    eq = _steps_for_time(20.0, f["dt"])
    block = max(1, steps // int(blocks))
    r_min, r_max = 0.5 * shape.length + shape.radius, 0.45 * W
    t0 = time.perf_counter()
    rows, wall, psteps = [], 0.0, 0.0
    for chi in chis:
        sc = _dipole_scene(f, kind, W, Lz, radius, aspect_ratio, chi, B1, steps, eq, seed, device, dtype,
                           compile, ghosts)
        sim = Simulation(sc)
        sim.run(eq, progress=PROGRESS)                                          # observers sample after equilibration
        ff = next(o for o in sim.observers if o.name == "flow_field")
        a2, a1 = [], []
        for _b in range(int(blocks)):
            ff.arrays()                                      # moves the device sums into ff.sums
            s0, c0 = ff.sums.copy(), ff.counts.copy()
            sim.run(block, progress=PROGRESS)
            a = ff.arrays()
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.where(ff.counts > c0, (ff.sums - s0) / np.maximum(ff.counts - c0, 1), np.nan)
            c2, c1 = _dipole_modes(kind, a, u, r_min, r_max)
            a2.append(c2)
            a1.append(c1)
        traj = np.asarray(sim.observers[0].values)             # (T, 4, 1, 3)
        v_along = (traj[:, 2, 0, :] * traj[:, 1, 0, :]).sum(-1)
        vm, ve = block_error(v_along / (2.0 / 3.0 * B1))
        a2, a1 = np.asarray(a2), np.asarray(a1)
        row = {"chi": float(chi), "A2": float(a2.mean()), "A2_error": float(a2.std(ddof=1) / math.sqrt(len(a2))),
               "A2_blocks": a2.tolist(), "v_over_v0": vm, "v_error": ve}
        if kind == "slit":
            row.update({"A1": float(a1.mean()), "A1_error": float(a1.std(ddof=1) / math.sqrt(len(a1))),
                        "A1_blocks": a1.tolist()})
            row["crossover_over_lS"] = float(abs(row["A2"] / row["A1"]) / shape.length)
        rows.append(row)
        wall += sim.wall_s
        psteps += float(sim.n_fluid) * (eq + block * int(blocks))
    x = np.array([r["chi"] for r in rows])
    y = np.array([r["A2"] for r in rows])
    sy = np.array([r["A2_error"] for r in rows])
    w = 1.0 / sy ** 2
    lin = np.polyfit(x, y, 1, w=np.sqrt(w), cov="unscaled")
    chi2 = float((w * (y - np.polyval(lin[0], x)) ** 2).sum() / max(len(x) - 2, 1))
    quad = np.polyfit(x, y, 2, w=np.sqrt(w), cov="unscaled") if len(x) > 3 else None
    out = {"case": "dipole", "kind": kind, "rule": rule, **f, "cells": [W, W, Lz], "steps": block * int(blocks),
           "equilibration": eq, "blocks": int(blocks), "aspect_ratio": aspect_ratio, "radius": shape.radius,
           "rod_length": shape.length, "B1": B1, "seed": seed, "device": device,
           "dtype": dtype, "fit_r_range": [r_min, r_max], "quantity": "reduced chi^2 of A2 = a + b chi",
           "measured": chi2, "stat_error": math.sqrt(2.0 / max(len(x) - 2, 1)), "theory": 1.0,
           "slope": float(lin[0][0]), "slope_error": float(math.sqrt(lin[1][0, 0])),
           "intercept": float(lin[0][1]), "intercept_error": float(math.sqrt(lin[1][1, 1])),
           "rows": rows}
    if quad is not None:
        out["quadratic"] = float(quad[0][0])
        out["quadratic_error"] = float(math.sqrt(quad[1][0, 0]))
    out["wall_s"] = time.perf_counter() - t0
    out["particle_steps"] = psteps
    out["particle_steps_per_s"] = psteps / wall if wall else float("nan")
    out["rel_error"] = chi2 - 1.0
    out["rel_stat_error"] = out["stat_error"]
    return out


CASES = {"eos": validate_eos, "shear": validate_shear, "poiseuille": validate_poiseuille,
         "kolmogorov": validate_kolmogorov,
         "swim": validate_swim, "multipoles": validate_multipoles, "dipole": validate_dipole}


def validate_seeds(case: str, seeds: int, seed: int = 1, **kw) -> dict:
    """Run `case` with `seeds` independent seeds (seed, seed + 1, ...) and report the mean, the
    seed-to-seed scatter and chi^2 of the seeds against their mean with the stated errors
    (stats.seed_consistency): the check that a stated error covers the scatter. `measured` is the
    mean, `stat_error` the larger of the stated and the scattered error of the mean."""
    from engine.stats import seed_consistency
    runs = [CASES[case](seed=seed + i, **kw) for i in range(int(seeds))]
    sc = seed_consistency([r["measured"] for r in runs], [r["stat_error"] for r in runs])
    out = {k: v for k, v in runs[0].items() if not isinstance(v, list) or k in ("cells", "references")}
    out.update(seeds=int(seeds), seed=seed, seed_values=sc["values"], seed_errors=sc["errors"],
               measured=sc["mean"], stat_error=sc["error_of_mean"], scatter=sc["scatter"],
               stated_error_of_mean=sc["stated_error_of_mean"], scatter_error_of_mean=sc["scatter_error_of_mean"],
               chi2=sc["chi2"], dof=sc["dof"], chi2_range_95=sc["chi2_range_95"], chi2_p=sc["chi2_p"],
               errors_cover_scatter=sc["consistent"],
               wall_s=sum(r["wall_s"] for r in runs), particle_steps=sum(r["particle_steps"] for r in runs))
    th = out.get("theory")
    if th:
        out["rel_error"] = (out["measured"] - th) / th
        out["rel_stat_error"] = out["stat_error"] / abs(th)
    return out
