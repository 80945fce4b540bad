"""From physical targets to a scene: `mpcd choose` and `choose_scene`.

Researchers think in dimensionless groups. This module turns them into cells, n0, dt, c and B1
with the formulas of `engine.theory`, and reports what it achieved, what it could not reach
(with the nearest reachable value) and what the run will cost.

Targets (all optional, with the papers' neutral study as defaults where a choice is needed):
- `compressibility`: β/β_id. 1 picks MPCD-AT (an ideal gas). Below 1 picks the extended rule at
  `n0` (default 20) and `c` (default 0.01), with dt solved from eq. (43) of paper I.
- `schmidt`: Sc = η/(ρD). MPCD-AT only: it sets dt through the molecular-chaos D.
- `peclet`: Pe = R v0/D_T with D_T = kBT/(6πηR). It sets B1 (v0 = 2 B1/3) at the fluid's η.
- `mach_max`, `reynolds_max`: Ma = v/√(kBT/m0) and Re = ρ v R/η at the expected rod speed
  1.11 v0. B1 is lowered to meet them, and the reached Pe is reported.
- Rods: `radius`, `aspect_ratio`, `chi`, `phi`.
- Box: `box_rod_lengths` (L/l_S) and `slit_radii` (Δz/R).
- Run: `swim_times`, the sampled run length T v/l_S, and `equilibration_swim_times`.

`choose_scene(targets)` returns a `Choice`: the scene dict, the achieved groups, the warnings,
and the predicted particle count, memory and wall time per device kind. The throughput table
(`THROUGHPUT`) holds measured fluid particle-steps/s on the project's CPU; a device kind
without measurements is reported as "not measured".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from engine import theory
from engine.fluid import rules
from engine.core.errors import InputError

#: expected rod speed in units of v0 (measured 1.11 in the reduced study; papers 1.1-1.2)
ROD_SPEED = 1.11
#: measured fluid particle-steps/s (docs/performance.md): device kind -> rule -> value, and the
#: extra cost of rods per unit area fraction (step with rods / without, minus 1, per phi)
THROUGHPUT = {
    "cpu-2core (1 thread, compiled)": {"srd": 4.0e7, "at": 2.1e7, "at_a": 2.2e7, "extended": 3.0e7},
}
ROD_COST_PER_PHI = 8.0          # small slit: 4.2x at phi = 0.4 (docs/performance.md)

TARGET_KEYS = ("compressibility", "schmidt", "peclet", "mach_max", "reynolds_max", "radius", "aspect_ratio", "chi",
               "phi", "box_rod_lengths", "slit_radii", "swim_times", "equilibration_swim_times", "n0", "c", "dt",
               "rule", "n_spheres")


@dataclass
class Choice:
    scene: dict
    achieved: dict
    targets: dict
    warnings: list = field(default_factory=list)
    cost: dict = field(default_factory=dict)

    def table(self) -> str:
        lines = ["| group | target | achieved |", "|---|---|---|"]
        for k, v in self.achieved.items():
            t = self.targets.get(k, "")
            lines.append(f"| {k} | {t if t != '' else '–'} | {_fmt(v)} |")
        return "\n".join(lines)


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _round_sig(x, digits):
    """x rounded to `digits` significant digits (scenes read better; the achieved table uses it)."""
    return float(f"{x:.{digits}g}")


def _floor_sig(x, digits):
    scale = 10 ** (digits - 1 - math.floor(math.log10(abs(x))))
    return math.floor(x * scale) / scale


def _bisect(f, lo, hi, target, increasing, tol=1e-10, it=200):
    """x in [lo, hi] with f(x) = target for a monotone f (geometric bisection)."""
    for _ in range(it):
        mid = math.sqrt(lo * hi)
        if (f(mid) < target) == increasing:
            lo = mid
        else:
            hi = mid
        if hi / lo - 1 < tol:
            break
    return math.sqrt(lo * hi)


def _solve_dt(f, lo, hi, target, increasing, what, where, warn):
    """dt in [lo, hi] with f(dt) = target (f monotone), rounded to 2 significant digits; a target
    outside f's range is replaced by the nearest reachable value, with a warning."""
    a, b = sorted((f(lo), f(hi)))
    if not a <= target <= b:
        near = min(max(target, a), b)
        warn.append(f"{what} is out of reach for {where} (dt in [{lo:g}, {hi:g}] gives {a:.3g} ... {b:.3g}); "
                    f"nearest {near:.3g}")
        target = near
    return _round_sig(_bisect(f, lo, hi, target, increasing=increasing), 2)


def choose_scene(targets: dict) -> Choice:
    """The scene that meets `targets` (see the module docstring)."""
    unknown = sorted(set(targets) - set(TARGET_KEYS))
    if unknown:
        raise InputError(f"targets.{unknown[0]}", "one of " + ", ".join(TARGET_KEYS), "unknown key")
    t = dict(targets)
    warn = []
    beta = float(t.get("compressibility", 1.0))
    if not 0 < beta <= 1:
        raise InputError("targets.compressibility", "a number in (0, 1] (beta / beta_id)", beta)
    rule = t.get("rule") or ("at" if beta > 0.999 else "extended")
    kT = m = 1.0
    fluid = {"rule": rule}
    if rule == "extended":
        n0, c = float(t.get("n0", 20.0)), float(t.get("c", 0.01))
        if "dt" in t:
            dt = float(t["dt"])
        else:
            f = lambda x: theory.extended_compressibility_ratio(n0, x, c)   # increases with dt
            dt = _solve_dt(f, 1e-4, 1.0, beta, True, f"compressibility {beta:g}", f"n0 = {n0:g}, c = {c:g}", warn)
        eta = theory.extended_viscosity(n0, dt, c)["total"]
        beta_got = theory.extended_compressibility_ratio(n0, dt, c)
        fluid.update(n0=n0, dt=dt, c=c, probability="bounded")
        sc = None
        if "schmidt" in t:
            warn.append("schmidt: no closed form for the extended rule's self-diffusion; not used")
    else:
        n0 = float(t.get("n0", 10.0 if rule != "at" else 5.0))
        if "dt" in t:
            dt = float(t["dt"])
        elif "schmidt" in t and rule == "at":
            sc_of = lambda x: theory.at_viscosity(n0, x)["total"] / (n0 * m * theory.at_self_diffusion(n0, x))
            target = float(t["schmidt"])                      # Sc falls as dt grows
            dt = _solve_dt(sc_of, 1e-3, 2.0, target, False, f"schmidt {target:g}", f"MPCD-AT at n0 = {n0:g}", warn)
        else:
            dt = 0.1
        eta = rules.viscosity({"rule": rule, "n0": n0, "dt": dt})["total"]
        beta_got = 1.0
        fluid.update(n0=n0, dt=dt)
        sc = (eta / (n0 * m * theory.at_self_diffusion(n0, dt))) if rule == "at" else None
    # rods and their swim speed
    R = float(t.get("radius", 3.0))
    alpha = float(t.get("aspect_ratio", 3.25))
    n_sq = int(t.get("n_spheres", 10))
    from engine.core.scene import Rods
    shape = Rods(enabled=True, radius=R, aspect_ratio=alpha, n_spheres=n_sq).shape()
    l_s = shape.length
    D_T = theory.translational_diffusion(R, eta, kT)
    pe_target = t.get("peclet")
    B1 = 1.5 * float(pe_target) * D_T / R if pe_target is not None else 0.1
    limits = []
    if "mach_max" in t:
        limits.append(("mach_max", float(t["mach_max"]) * math.sqrt(kT / m) / (ROD_SPEED * 2 / 3)))
    if "reynolds_max" in t:
        limits.append(("reynolds_max", float(t["reynolds_max"]) * eta / (n0 * m * R) / (ROD_SPEED * 2 / 3)))
    for name, b_max in limits:
        if B1 > b_max:
            warn.append(f"{name} {t[name]:g} caps B1 at {b_max:.4g}: Pe {pe_target} is out of reach, nearest "
                        f"{R * (2 / 3 * b_max) / D_T:.4g}")
            B1 = b_max
    capped = any(B1 >= b_max * (1 - 1e-12) for _, b_max in limits)
    B1 = _floor_sig(B1, 3) if capped else _round_sig(B1, 3)      # a capped B1 must stay below its cap
    v0 = 2.0 / 3.0 * B1
    v = ROD_SPEED * v0
    # box and run length
    L = int(round(float(t.get("box_rod_lengths", 15.4)) * l_s))
    dz = int(round(float(t.get("slit_radii", 6.0)) * R))
    swim_time = l_s / v
    steps = int(math.ceil(float(t.get("swim_times", 170.0)) * swim_time / dt))
    eq = int(math.ceil(float(t.get("equilibration_swim_times", t.get("swim_times", 170.0))) * swim_time / dt))
    chi, phi = float(t.get("chi", 0.0)), float(t.get("phi", 0.4))
    scene = {"box": {"cells": [L, L, dz]}, "boundaries": {"walls": True}, "fluid": fluid,
             "rods": {"enabled": True, "phi": phi, "radius": R, "aspect_ratio": alpha, "n_spheres": n_sq, "chi": chi,
                      "B1": B1, "confinement": "constraint",
                      "trajectory_every": max(1, int(round(swim_time / dt / 10)))},
             "run": {"steps": steps, "equilibration": eq, "checkpoint_every": max(1000, steps // 100),
                     "compile": True}}
    achieved = {"compressibility": beta_got, "schmidt": sc if sc is not None else "not predicted",
                "peclet": theory.peclet_number(R, v0, eta), "mach_max": v / math.sqrt(kT / m),
                "reynolds_max": n0 * m * v * R / eta, "viscosity": eta, "box_rod_lengths": L / l_s,
                "slit_radii": dz / R, "swim_times": steps * dt * v / l_s, "B1": B1, "dt": dt, "n0": n0}
    choice = Choice(scene, achieved, t, warn)
    choice.cost = predict_cost(scene)
    return choice


def predict_cost(scene: dict) -> dict:
    """Particles, memory (the plan's estimate) and wall time per device kind with measurements."""
    from engine.core.plan import compile_plan
    from engine.core.scene import Scene
    sc = Scene.from_dict(scene)
    plan = compile_plan(sc)
    steps = sc.run.steps + sc.run.equilibration
    out = {"particles": plan.n_particles, "memory_GiB": plan.memory_bytes() / 2 ** 30, "steps": steps, "wall_h": {}}
    phi = sc.rods.phi if sc.rods.enabled else 0.0
    for kind, table in THROUGHPUT.items():
        rate = table.get(sc.fluid.rule)
        if rate:
            out["wall_h"][kind] = plan.n_particles * steps / rate * (1 + ROD_COST_PER_PHI * phi) / 3600
    out["wall_h"]["nvidia-h100 / h200"] = "not measured"
    return out
