"""Error against run time for every validation case and collision rule (issue 6, first part).

    python studies/error_vs_runtime.py                     # every group, then the report
    python studies/error_vs_runtime.py run shear --out results/studies/error_vs_runtime/shear.jsonl
    python studies/error_vs_runtime.py report results/studies/error_vs_runtime/*.jsonl \
        --out-dir results/studies/error_vs_runtime --copy-to benchmarks/results
    (`snakemake --cores 1 error_vs_runtime` runs one job per group and then the report)

Every point is one run (or one run-length prefix of a run, see below) on ONE thread, in
this process; a row records rule, case, parameters, steps, equilibration, wall seconds
(construction + equilibration + production), particle-steps, the measured value, the
reference (theory, expected exponent or a long reference run), |error| and the
statistical (block-averaging) error. Groups:

* shear      Lees-Edwards viscosity, 4 rules, 3-4 run lengths (independent runs, own seeds).
* eos        pressure P/P_id, 4 rules (eq. 21 for the extended rule, n kT otherwise).
* poiseuille double-Poiseuille viscosity, 4 rules: one run each, the fit evaluated on the
             first 1/8, 1/4, 1/2 and all of the production samples (running averages; the
             wall time of a point is the time spent up to that point, equilibration included).
* swim       one squirmer rod (MPCD-AT, alpha = 2.5, box 47 x 16 x 16): independent short runs
             against an independent long reference run of the same scene (eq. 15 reported too).
* multipoles force-dipole exponent of a pusher rod (alpha = 1.75) in a 32^3 bulk box against the
             expected -2, running averages of one run.
* collective polar order and largest-cluster fraction of 27 small rods (R = 1.5, alpha = 2.5,
             phi = 0.35) in a 40 x 40 x 5 slit: independent runs against a long reference run.
* dt_scan    shear viscosity error against dt at a fixed number of production steps (AT, extended).
* n0_scan    shear viscosity error against n0 at fixed particle-steps (AT, extended).
* cost       the papers' cost argument (paper I, note 55, thesis L7755-L7769): extended MPCD
             (n0 = 20, dt = 0.005) against MPCD-AT+a at the density n* with the same
             compressibility, at equal Peclet number. Work per unit physical time and volume
             W = (wall s per step per cell) / dt x eta (the swim speed must scale as 1/eta to keep
             Pe = 6 pi eta R^2 v / kT, so the physical time needed scales as eta).
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import platform
import shutil
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

GROUPS = ("shear", "eos", "poiseuille", "swim", "multipoles", "collective", "dt_scan", "n0_scan", "cost")
RULES = ("srd", "at", "at_a", "extended")


def machine():
    cpu = ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{platform.node()} ({cpu or platform.machine()}, {os.cpu_count()} cores, 1 thread used)"


def _threads():
    import torch
    torch.set_num_threads(1)


def _row(group, case, rule, params, steps, eq, wall, psteps, measured, reference, ref_kind, stat, *,
         relative=True, seed=None, **extra):
    if relative:
        err = abs(measured - reference) / abs(reference)
        rel_stat = stat / abs(reference)
    else:
        err = abs(measured - reference)
        rel_stat = stat
    r = {"group": group, "case": case, "rule": rule, "params": params, "steps": int(steps),
         "equilibration": int(eq), "wall_s": float(wall), "particle_steps": float(psteps),
         "measured": float(measured), "reference": float(reference), "reference_kind": ref_kind,
         "error": float(err), "stat_error": float(rel_stat), "error_kind": "relative" if relative else "absolute",
         "seed": seed}
    r.update(extra)
    return r


def _from_validate(group, out, params, ref=None, ref_kind="theory", **extra):
    return _row(group, out["case"], out["rule"], params, out["steps"], out["equilibration"], out["wall_s"],
                out["particle_steps"], out["measured"], out["theory"] if ref is None else ref, ref_kind,
                out["stat_error"], seed=out.get("seed"), n0=out.get("n0"), dt=out.get("dt"),
                cells=out.get("cells"), **extra)


# ------------------------------------------------------------------------------ groups
SHEAR_STEPS = {"srd": (1000, 2000, 4000, 8000), "at": (1000, 2000, 4000, 8000),
               "at_a": (1250, 2500, 5000), "extended": (2500, 5000, 10000, 20000)}


def group_shear(scale=1.0):
    from engine.validate import validate_shear
    rows = []
    for rule, lengths in SHEAR_STEPS.items():
        for k, steps in enumerate(lengths):
            out = validate_shear(rule=rule, steps=max(50, int(steps * scale)), seed=11 + k)
            rows.append(_from_validate("shear", out, f"L={out['cells'][0]}, n0={out['n0']:g}, dt={out['dt']:g}"))
            _log(rows[-1])
    return rows


EOS_STEPS = {"srd": (250, 1000, 4000), "at": (250, 1000, 4000), "at_a": (250, 1000, 4000),
             "extended": (250, 500, 1000, 2000, 4000)}


def group_eos(scale=1.0):
    from engine.validate import validate_eos
    rows = []
    for rule, lengths in EOS_STEPS.items():
        for k, steps in enumerate(lengths):
            out = validate_eos(rule=rule, steps=max(50, int(steps * scale)), cells=8, seed=21 + k)
            rows.append(_from_validate("eos", out, f"L=8, n0={out['n0']:g}, dt={out['dt']:g}"))
            _log(rows[-1])
    return rows


POISEUILLE_STEPS = {"srd": 3000, "at": 3000, "at_a": 2500, "extended": 12000}
PREFIXES = (1 / 8, 1 / 4, 1 / 2, 1.0)


def group_poiseuille(scale=1.0):
    """One run per rule; eta from the first fraction of the production samples."""
    from engine import theory
    from engine.fluid import rules
    from engine.validate import fluid_params, poiseuille_profile, validate_poiseuille
    from engine.stats import block_error
    rows = []
    for rule, steps in POISEUILLE_STEPS.items():
        steps = max(40, int(steps * scale))
        f = fluid_params(rule)
        L = rules.get(rule).validation["poiseuille"][0]
        eta_th = rules.viscosity(f)["total"]
        g = 0.05 * 8 * eta_th / (f["n0"] * L * L)
        shape = poiseuille_profile(np.arange(2 * L) + 0.5, L, f["n0"], g, 1.0)
        marks = sorted({max(5, int(round(fr * steps / 5)) * 5) for fr in PREFIXES})
        # validate_poiseuille starts from rest and records from step 0; the prefixes here count
        # from the end of its 8 expected relaxation times of start-up
        eq = int(math.ceil(8 * f["n0"] * L * L / (math.pi ** 2 * eta_th) / f["dt"]))
        seen = {}
        t0 = time.perf_counter()

        def cb(sim):
            done = sim.step_count - eq
            if done in marks and done not in seen:
                prof = sim.observers[0].series()[eq // 5:]       # the profile is sampled every 5 steps
                inv = (prof @ shape) / (shape @ shape)
                m, e = block_error(inv)
                seen[done] = (time.perf_counter() - t0, sim.step_count * float(sim.n_fluid), 1.0 / m, e / m ** 2)

        out = validate_poiseuille(rule=rule, steps=steps, g=g, seed=31, callback=cb, callback_every=1)
        for done in marks:
            wall, ps, eta, err = seen[done]
            rows.append(_row("poiseuille", "poiseuille", rule, f"L={L} (box {L}x{2 * L}x{L}), n0={f['n0']:g}, "
                             f"dt={f['dt']:g}, prefix of one run", done, eq, wall, ps, eta, eta_th, "theory", err,
                             seed=31, n0=f["n0"], dt=f["dt"], cells=[L, 2 * L, L]))
            _log(rows[-1])
    return rows


SWIM = dict(rule="at", cells=16, aspect_ratio=2.5, chi=0.0)
SWIM_STEPS = (250, 500, 1000, 2000)
SWIM_REFERENCE_STEPS = 4000


def group_swim(scale=1.0):
    from engine.validate import validate_swim
    ref = validate_swim(**SWIM, steps=max(100, int(SWIM_REFERENCE_STEPS * scale)), seed=40)
    rows = [_from_validate("swim", ref, "reference run", ref=ref["measured"], ref_kind="itself",
                           reference_stat_error=ref["stat_error"], eq15=ref["theory"], role="reference")]
    rows[-1]["error"] = float("nan")
    _log(rows[-1])
    for k, steps in enumerate(SWIM_STEPS):
        out = validate_swim(**SWIM, steps=max(50, int(steps * scale)), seed=41 + k)
        rows.append(_from_validate("swim", out, f"AT n0=10 dt=0.1, alpha=2.5, box {out['cells']}",
                                   ref=ref["measured"], ref_kind=f"reference run ({ref['steps']} steps)",
                                   reference_stat_error=ref["stat_error"] / ref["measured"], eq15=out["theory"],
                                   error_vs_eq15=abs(out["measured"] - out["theory"]) / out["theory"]))
        _log(rows[-1])
    return rows


MULTIPOLE = dict(rule="at", cells=32, aspect_ratio=1.75, chi=-1.0, kind="bulk")
MULTIPOLE_STEPS = 2400


def group_multipoles(scale=1.0):
    from analysis.multipoles import BulkMultipoles
    from engine.rods.geometry import RodShape
    from engine.validate import MULTIPOLES, validate_multipoles
    steps = max(40, int(MULTIPOLE_STEPS * scale))
    eq = int(math.ceil(20.0 / 0.1))
    marks = sorted({max(10, int(round(fr * steps / 10)) * 10) for fr in PREFIXES})
    shape = RodShape(aspect_ratio=MULTIPOLE["aspect_ratio"], n_spheres=10, chi=MULTIPOLE["chi"])
    W = MULTIPOLE["cells"]
    n, expected = MULTIPOLES["bulk"]["force_dipole"]
    seen = {}
    t0 = time.perf_counter()

    def cb(sim):
        done = sim.step_count - eq
        if done in marks and done not in seen:
            ff = next(o for o in sim.observers if o.name == "flow_field").arrays()
            proj = BulkMultipoles(n_max=3).compute(ff["radius"], ff["angle"], np.nan_to_num(ff["u"]))
            pl = proj.power_law(n, r_min=0.5 * shape.length + shape.radius, r_max=0.45 * W)
            seen[done] = (time.perf_counter() - t0, sim.step_count * float(sim.n_fluid), pl.exponent,
                          pl.exponent_error)

    out = validate_multipoles(**MULTIPOLE, steps=steps, seed=51, callback=cb, callback_every=1)
    assert out["equilibration"] == eq
    rows = []
    for done in marks:
        wall, ps, p, e = seen[done]
        rows.append(_row("multipoles", "multipoles", "at", f"bulk {W}^3, n0=10, dt=0.1, pusher chi=-1, "
                         f"alpha=1.75, force-dipole exponent, prefix of one run", done, eq, wall, ps, p, expected,
                         "expected exponent", e, relative=False, seed=51, n0=10.0, dt=0.1, cells=[W, W, W]))
        _log(rows[-1])
    return rows


COLLECTIVE = {"box": {"cells": [40, 40, 5]}, "boundaries": {"walls": True},
              "fluid": {"rule": "at", "n0": 10, "dt": 0.1},
              "rods": {"enabled": True, "phi": 0.35, "aspect_ratio": 2.5, "radius": 1.5, "chi": 0.0,
                       "confinement": "constraint", "epsilon": 1.0e4, "substeps": 0, "trajectory_every": 10},
              "observables": {"every": 10}, "run": {"equilibration": 500, "check_every": 100}}
COLLECTIVE_STEPS = (750, 1500, 3000)
COLLECTIVE_REFERENCE_STEPS = 6000


def collective_run(steps, seed, scale=1.0):
    """Time averages of the polar order P and the largest-cluster fraction of one run."""
    import copy

    from analysis import OrderParameters, RodClusters
    from analysis.geometry import RodGeometry
    from engine import theory
    from engine.core.scene import Scene
    from engine.core.simulation import Simulation
    from engine.stats import block_error
    d = copy.deepcopy(COLLECTIVE)
    d["run"]["equilibration"] = max(20, int(d["run"]["equilibration"] * scale))
    d["run"]["steps"] = steps
    d["run"]["seed"] = seed
    if not d["rods"]["substeps"]:   # the fewest MD substeps the engine accepts for this rod mass
        from engine.rods.geometry import RodShape
        r = d["rods"]
        sh = RodShape(aspect_ratio=r["aspect_ratio"], radius=r["radius"], chi=r["chi"])
        mass = sh.mass(d["fluid"]["n0"] * 1.0)
        d["rods"]["substeps"] = theory.md_substeps_needed(r["epsilon"], sh.radius, mass, d["fluid"]["dt"])
    sc = Scene.from_dict(d)
    t0 = time.perf_counter()
    sim = Simulation(sc)
    eq = sc.run.equilibration
    sim.run(eq + steps)
    wall = time.perf_counter() - t0
    traj = np.asarray(sim.observers[0].values)       # (T, 4, N, 3), after equilibration
    sh = sc.rods.shape()
    geom = RodGeometry(n_spheres=sh.n_spheres, radius=sh.radius, spacing=sh.spacing)
    box = list(sc.box.cells)
    polar = np.array([OrderParameters().compute(t[1]).polar for t in traj])
    lcf = np.array([RodClusters(geom).compute(box, t[0], t[1]).largest_cluster_fraction for t in traj])
    P, Pe = block_error(polar)
    C, Ce = block_error(lcf)
    return {"P": P, "P_err": Pe, "C": C, "C_err": Ce, "wall_s": wall, "steps": steps, "equilibration": eq,
            "particle_steps": float(sim.n_fluid) * (eq + steps), "n_rods": int(sim.rods.position.shape[0]),
            "substeps": sc.rods.substeps, "seed": seed, "n_samples": len(traj)}


def group_collective(scale=1.0):
    ref = collective_run(max(100, int(COLLECTIVE_REFERENCE_STEPS * scale)), 60, scale)
    params = (f"slit 40x40x5, AT n0=10 dt=0.1, {ref['n_rods']} rods R=1.5 alpha=2.5 phi=0.35, "
              f"K={ref['substeps']}")
    rows = []
    for obs, key in (("polar order", "P"), ("largest-cluster fraction", "C")):
        rows.append(_row("collective", f"collective: {obs}", "at", "reference run: " + params, ref["steps"],
                         ref["equilibration"], ref["wall_s"], ref["particle_steps"], ref[key], ref[key], "itself",
                         ref[key + "_err"], seed=60, role="reference", n_rods=ref["n_rods"]))
        rows[-1]["error"] = float("nan")
        _log(rows[-1])
    for k, steps in enumerate(COLLECTIVE_STEPS):
        out = collective_run(max(50, int(steps * scale)), 61 + k, scale)
        for obs, key in (("polar order", "P"), ("largest-cluster fraction", "C")):
            rows.append(_row("collective", f"collective: {obs}", "at", params, out["steps"], out["equilibration"],
                             out["wall_s"], out["particle_steps"], out[key], ref[key],
                             f"reference run ({ref['steps']} steps)", out[key + "_err"], seed=out["seed"],
                             reference_stat_error=ref[key + "_err"] / ref[key], n_rods=out["n_rods"]))
            _log(rows[-1])
    return rows


DT_SCAN = {"at": ((0.02, 0.05, 0.1, 0.2, 0.5), 4000), "extended": ((0.0025, 0.005, 0.01, 0.02), 4000)}


def group_dt_scan(scale=1.0):
    from engine.validate import validate_shear
    rows = []
    for rule, (dts, steps) in DT_SCAN.items():
        for k, dt in enumerate(dts):
            out = validate_shear(rule=rule, dt=dt, steps=max(50, int(steps * scale)), seed=71 + k)
            rows.append(_from_validate("dt_scan", out, f"L={out['cells'][0]}, n0={out['n0']:g}, dt={dt:g}, "
                                       f"{out['steps']} production steps"))
            _log(rows[-1])
    return rows


N0_SCAN = {"at": ((3, 5, 10, 20), 10, 4000), "extended": ((10, 15, 20, 30), 20, 4000)}


def group_n0_scan(scale=1.0):
    """steps = steps_ref * n0_ref / n0: the same particle-steps (about the same wall time) each."""
    from engine.validate import validate_shear
    rows = []
    for rule, (n0s, n_ref, steps_ref) in N0_SCAN.items():
        for k, n0 in enumerate(n0s):
            steps = max(50, int(steps_ref * n_ref / n0 * scale))
            out = validate_shear(rule=rule, n0=n0, steps=steps, seed=81 + k)
            rows.append(_from_validate("n0_scan", out, f"L={out['cells'][0]}, n0={n0:g}, dt={out['dt']:g}, "
                                       f"{steps} production steps"))
            _log(rows[-1])
    return rows


def _time_per_step(rule, n0, dt, cells=16, steps=60, warmup=5, **fluid):
    from engine.core.scene import Scene
    from engine.core.simulation import Simulation
    sc = Scene.from_dict({"box": {"cells": [cells] * 3}, "fluid": {"rule": rule, "n0": n0, "dt": dt, **fluid},
                          "run": {"seed": 1, "check_every": 0}})
    sim = Simulation(sc)
    sim.run(warmup)
    best = float("inf")
    for _ in range(3):                      # best of three: the machine is shared
        t0 = time.perf_counter()
        sim.run(steps)
        best = min(best, time.perf_counter() - t0)
    return best / steps / cells ** 3, sim.n_fluid


def group_cost(scale=1.0):
    """Paper I note 55: the same compressibility and Peclet number costs ~4.5x less with the extended rule."""
    from engine import theory
    from engine.validate import validate_eos, validate_shear
    rows = []
    t_all = time.perf_counter()
    eos = validate_eos(rule="extended", n0=20, cells=8, steps=max(200, int(2000 * scale)), compressibility=True,
                       seed=91)
    beta_ratio, beta_err = eos["beta_ratio"], eos["beta_ratio_err"]
    n_star = 20.0 / beta_ratio                # AT+a (ideal gas, beta = 1/(n kT)) with the same beta
    confs = [("at_a", 10.0, 0.02, "classical reference (paper: eta = 16.05)"),
             ("at_a", round(n_star, 1), 0.02, "same compressibility as extended n0 = 20"),
             ("extended", 20.0, 0.005, "extended rule, paper parameters")]
    res = []
    for rule, n0, dt, what in confs:
        tau, n_part = _time_per_step(rule, n0, dt, steps=max(10, int(60 * scale)))
        sh = validate_shear(rule=rule, n0=n0, dt=dt, cells=8,
                            steps=max(100, int((10000 if rule == "extended" else 4000) * scale)), seed=92)
        beta = (beta_ratio / n0) if rule == "extended" else 1.0 / n0
        work = tau / dt * sh["measured"]       # wall s per unit time per cell, times eta (equal Pe)
        res.append(dict(rule=rule, n0=n0, dt=dt, what=what, tau=tau, eta=sh["measured"], eta_err=sh["stat_error"],
                        eta_theory=sh["theory"], beta=beta, work=work,
                        work_err=work * sh["stat_error"] / sh["measured"]))
    ref, hi, ext = res
    ratio = hi["work"] / ext["work"]
    ratio_err = ratio * math.hypot(hi["eta_err"] / hi["eta"], ext["eta_err"] / ext["eta"])
    wall = time.perf_counter() - t_all
    for r in res:
        rows.append({"group": "cost", "case": "cost", "rule": r["rule"], "params": r["what"], "n0": r["n0"],
                     "dt": r["dt"], "wall_per_step_per_cell_s": r["tau"], "eta": r["eta"], "eta_err": r["eta_err"],
                     "eta_theory": r["eta_theory"], "compressibility": r["beta"],
                     "work_per_time_per_cell": r["work"], "work_err": r["work_err"],
                     "work_relative_to_reference": r["work"] / ref["work"]})
        _log(rows[-1])
    rows.append({"group": "cost", "case": "cost ratio", "rule": "at_a / extended",
                 "params": "W(AT+a, n*) / W(extended, n0=20) at equal compressibility and Pe",
                 "beta_ratio_extended": beta_ratio, "beta_ratio_extended_err": beta_err,
                 "beta_ratio_theory": theory.extended_compressibility_ratio(20, 0.005, 0.01),
                 "n_star": n_star, "ratio": ratio, "ratio_err": ratio_err, "paper_ratio": 4.5,
                 "paper_factors": {"classical": 36, "extended": 8, "overhead": 1.05},
                 "factor_classical": hi["work"] / ref["work"], "factor_extended": ext["work"] / ref["work"],
                 "per_particle_step_overhead_extended": (ext["tau"] / 20.0) / (ref["tau"] / 10.0),
                 # the papers' counting: equal wall time per particle-step for both rules
                 "ratio_equal_particle_step_cost": (hi["n0"] * hi["eta"] / hi["dt"]) / (ext["n0"] * ext["eta"] / ext["dt"]),
                 "wall_s": wall})
    _log(rows[-1])
    return rows


# ------------------------------------------------------------------------------ output
def _log(r):
    keys = ("group", "case", "rule", "steps", "wall_s", "measured", "reference", "error", "stat_error", "ratio")
    print(json.dumps({k: r[k] for k in keys if k in r}), flush=True)


def run_group(name, out, scale=1.0):
    _threads()
    rows = globals()["group_" + name](scale)
    m = machine()
    load = os.getloadavg()[0]
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as fh:
        for r in rows:
            r["machine"] = m
            r["load_average_at_end"] = load
            fh.write(json.dumps(r) + "\n")
    return rows


def _fmt(x, nd=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return f"{x:.{nd}g}"


def _pct(x, rel):
    if x is None or not math.isfinite(x):
        return ""
    return f"{100 * x:.2f} %" if rel else f"{x:.3f}"


def markdown(rows):
    main = [r for r in rows if r["group"] != "cost"]
    m = rows[0].get("machine", "") if rows else ""
    lines = [f"Machine: {m}. Errors relative to the reference, except multipole exponents (absolute).", "",
             "| group | rule | case | parameters | steps | eq. steps | wall s | particle-steps | measured | reference "
             "| error | stat. error |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in main:
        rel = r["error_kind"] == "relative"
        lines.append(f"| {r['group']} | {r['rule']} | {r['case']} | {r['params']} | {r['steps']} | {r['equilibration']} "
                     f"| {r['wall_s']:.1f} | {r['particle_steps']:.3g} | {_fmt(r['measured'])} | {_fmt(r['reference'])} "
                     f"({r['reference_kind']}) | {_pct(r['error'], rel)} | {_pct(r['stat_error'], rel)} |")
    cost = [r for r in rows if r["group"] == "cost"]
    if cost:
        lines += ["", "Cost argument (paper I note 55): work per unit physical time and volume at equal Peclet number,"
                  " W = (wall s per step per cell) / dt x eta.", "",
                  "| rule | n0 | dt | what | wall s / step / cell | eta measured (8^3 shear) | eta theory "
                  "| compressibility beta kT | W | W / W(AT+a, n0=10) |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in cost:
            if r["case"] != "cost":
                continue
            lines.append(f"| {r['rule']} | {r['n0']:g} | {r['dt']:g} | {r['params']} | {r['wall_per_step_per_cell_s']:.3e} "
                         f"| {r['eta']:.2f} ± {r['eta_err']:.2f} | {r['eta_theory']:.2f} | {r['compressibility']:.4f} "
                         f"| {r['work_per_time_per_cell']:.3e} | {r['work_relative_to_reference']:.2f} |")
        for r in cost:
            if r["case"] == "cost ratio":
                lines += ["", f"beta/beta_id of the extended rule (n0 = 20, measured from n0 ± 2): "
                          f"{r['beta_ratio_extended']:.3f} ± {r['beta_ratio_extended_err']:.3f} (theory "
                          f"{r['beta_ratio_theory']:.3f}) -> AT+a needs n* = 20 / (beta/beta_id) = {r['n_star']:.1f}. "
                          f"Measured cost ratio W(AT+a, n*) / W(extended) = **{r['ratio']:.2f} ± {r['ratio_err']:.2f}** "
                          f"(papers: 4.5 = 36 / 8). Factors against AT+a at n0 = 10: classical "
                          f"{r['factor_classical']:.1f} (papers 36), extended {r['factor_extended']:.1f} (papers 8 x 1.05); "
                          f"extended / AT+a wall time per particle-step: {r['per_particle_step_overhead_extended']:.2f} "
                          f"(papers 1.05). Counting particle-steps only (the papers' argument, equal cost per "
                          f"particle-step): {r['ratio_equal_particle_step_cost']:.2f}."]
    return "\n".join(lines) + "\n"


def _csv(rows, path):
    import csv
    keys = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in r.items()})


PANELS = [("shear", "viscosity, Lees–Edwards"), ("poiseuille", "viscosity, double Poiseuille"),
          ("eos", "pressure P/P_id"), ("swim", "swim speed (AT, vs long run)"),
          ("multipoles", "force-dipole exponent (|Δp|)"), ("collective", "collective (AT slit, vs long run)")]


def figures(rows, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter
    paths = []
    colours = {"srd": "C0", "at": "C1", "at_a": "C2", "extended": "C3"}

    def panel(ax, group, title):
        pts = [r for r in rows if r["group"] == group and r.get("role") != "reference"]
        keys = sorted({(r["rule"], r["case"]) for r in pts})
        for k, (rule, case) in enumerate(keys):
            sel = sorted((r for r in pts if (r["rule"], r["case"]) == (rule, case)), key=lambda r: r["wall_s"])
            w = [r["wall_s"] for r in sel]
            c = colours.get(rule, f"C{k}") if group != "collective" else f"C{4 + k}"
            lab = rule if group != "collective" else case.split(": ")[1]
            ax.loglog(w, [r["stat_error"] for r in sel], "-", color=c, label=f"{lab}: stat. error")
            ax.loglog(w, [max(r["error"], 1e-5) for r in sel], "o", color=c, label=f"{lab}: |error|")
        if pts:
            w = np.array(sorted(r["wall_s"] for r in pts))
            s0 = np.median([r["stat_error"] * math.sqrt(r["wall_s"]) for r in pts])
            ax.loglog(w, s0 / np.sqrt(w), ":", color="grey", label="∝ t^-1/2")
        refs = sorted({(r["case"], r["reference_stat_error"]) for r in pts if r.get("reference_stat_error")})
        for k, (case, e) in enumerate(refs):
            ax.axhline(e, ls="--", lw=0.8, color=f"C{4 + k}" if group == "collective" else "C1",
                       label=("reference run: stat. error" if group != "collective" else
                              f"{case.split(': ')[1]}: reference stat. error"))
        ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("wall time (s, one core)")
        ax.set_ylabel("error (absolute exponent)" if group == "multipoles" else "relative error")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=6)

    fig, axes = plt.subplots(2, 3, figsize=(14, 8))
    for ax, (g, t) in zip(axes.flat, PANELS):
        panel(ax, g, t)
    fig.tight_layout()
    p = os.path.join(out_dir, "error_vs_runtime.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    os.makedirs(os.path.join(out_dir, "figures"), exist_ok=True)
    for g, t in PANELS:
        fig, ax = plt.subplots(figsize=(5.5, 4))
        panel(ax, g, t)
        fig.tight_layout()
        p = os.path.join(out_dir, "figures", f"{g}.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    # dt and n0 scans
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (g, key, lab) in zip(axes, (("dt_scan", "dt", "dt"), ("n0_scan", "n0", "n0"))):
        for rule in ("at", "extended"):
            sel = sorted((r for r in rows if r["group"] == g and r["rule"] == rule), key=lambda r: r[key])
            if not sel:
                continue
            x = [r[key] for r in sel]
            ax.loglog(x, [max(r["error"], 1e-5) for r in sel], "o", color=colours[rule], label=f"{rule}: |error|")
            ax.loglog(x, [r["stat_error"] for r in sel], "-", color=colours[rule], label=f"{rule}: stat. error")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(lab)
        ax.set_ylabel("relative error of eta (Lees–Edwards)")
        ax.set_title(f"viscosity error against {lab}" + (" (same steps)" if key == "dt" else " (same particle-steps)"),
                     fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    p = os.path.join(out_dir, "figures", "scans.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def report(inputs, out_dir, copy_to=None):
    rows = []
    for path in inputs:
        with open(path) as fh:
            rows += [json.loads(line) for line in fh if line.strip()]
    order = {g: i for i, g in enumerate(GROUPS)}
    rows.sort(key=lambda r: (order.get(r["group"], 99), str(r["rule"]), r["case"], r.get("dt") or 0,
                             r.get("n0") or 0, r.get("wall_s", 0)))
    os.makedirs(out_dir, exist_ok=True)
    base = os.path.join(out_dir, "error_vs_runtime")
    _csv([r for r in rows if r["group"] != "cost"], base + ".csv")
    _csv([r for r in rows if r["group"] == "cost"], base + "_cost.csv")
    with open(base + ".jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
    md = markdown(rows)
    with open(base + ".md", "w") as fh:
        fh.write(md)
    paths = figures(rows, out_dir)
    if copy_to:
        os.makedirs(copy_to, exist_ok=True)
        for p in [base + ".md", base + ".jsonl", base + ".csv", base + "_cost.csv"] + paths[:1]:
            shutil.copy(p, os.path.join(copy_to, os.path.basename(p)))
        shutil.copy(os.path.join(out_dir, "figures", "scans.png"), os.path.join(copy_to, "error_vs_runtime_scans.png"))
    print(md)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd")
    r = sub.add_parser("run", help="run one group of points")
    r.add_argument("group", choices=GROUPS)
    r.add_argument("--out", required=True)
    r.add_argument("--scale", type=float, default=1.0, help="multiply every run length (quick checks: 0.05)")
    p = sub.add_parser("report", help="table, CSV and figures from group files")
    p.add_argument("inputs", nargs="+")
    p.add_argument("--out-dir", required=True)
    p.add_argument("--copy-to")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run_group(a.group, a.out, a.scale)
    elif a.cmd == "report":
        report(a.inputs, a.out_dir, a.copy_to)
    else:   # everything, sequentially, into results/studies and benchmarks/results
        out_dir = os.path.join(ROOT, "results", "studies", "error_vs_runtime")
        files = []
        for g in GROUPS:
            files.append(os.path.join(out_dir, f"{g}.jsonl"))
            run_group(g, files[-1])
        report(files, out_dir, os.path.join(os.path.dirname(HERE), "benchmarks", "results"))


if __name__ == "__main__":
    main()
