"""Runs that stop at a target error (run.target_error): the observable's mean and its error
(block averaging with the integrated-autocorrelation floor, engine.stats.block_error) after
each segment, the steps still needed from the measured error (the error of a mean falls as
1/sqrt(run length) once the run is longer than the correlation time), and the decision:
go on, met, or out of budget.

Observables: the fluid's pressure P and temperature kT, the shear viscosity eta =
sigma_xy / shear rate under Lees-Edwards shear, and for rods the swim speed <v . e> (over rods
and snapshots) and the polar order |<e>| per snapshot."""
from __future__ import annotations

import math

import numpy as np

from engine.stats import autocorrelation_error, block_error

#: observable -> (observer that measures it, what it is)
TARGET_OBSERVABLES = {
    "P": ("pressure", "total pressure P (paper I eq. 11)"),
    "kT": ("temperature", "kinetic temperature (kT_global)"),
    "eta": ("shear_stress", "shear viscosity sigma_xy / rate under Lees-Edwards shear"),
    "swim_speed": ("rod_trajectory", "rod swim speed <v . e> over rods and snapshots"),
    "polar_order": ("rod_trajectory", "polar order |sum e| / N per snapshot"),
}


def observable_series(sim, name: str) -> np.ndarray:
    """The time series (one value per sample) of a target observable of a Simulation."""
    want = TARGET_OBSERVABLES[name][0]
    obs = next((o for o in sim.observers if o.name == want), None)
    if obs is None:
        raise KeyError(f"observer {want!r} is not on")
    if name in ("swim_speed", "polar_order"):
        a = np.asarray(obs.values, dtype=np.float64)         # (T, 4, N, 3): position, axis, velocity, omega
        if a.size == 0:
            return np.zeros(0)
        if name == "swim_speed":
            return (a[:, 2] * a[:, 1]).sum(-1).mean(-1)
        return np.linalg.norm(a[:, 1].mean(1), axis=-1)
    a = obs.series()
    if a.size == 0:
        return np.zeros(0)
    if name == "P":
        return a[:, 0]
    if name == "kT":
        return a[:, 1]
    rate = sim.scene.boundaries.lees_edwards.shear_rate
    return a[:, 2] / rate


def assess(sim, spec) -> dict:
    """Where a run stands against its target (spec: run.target_error as a TargetError):
    value, error, relative error, samples, integrated autocorrelation time (samples),
    predicted production steps to reach the target, and met (bool)."""
    x = observable_series(sim, spec.observable)
    eq = sim.scene.run.equilibration
    done = max(sim.step_count - eq, 0)
    out = {"observable": spec.observable, "steps": int(done), "samples": int(x.size)}
    if x.size < 32:
        out.update(value=float("nan"), error=float("nan"), relative_error=float("nan"), met=False,
                   predicted_steps=None, tau_int_samples=float("nan"))
        return out
    m, e = block_error(x)
    var = float(x.var(ddof=1))
    ac = float(autocorrelation_error(x))
    tau = 0.5 * x.size * ac * ac / var if var > 0 else float("nan")
    goal = spec.goal(m)
    # the error of a mean falls as 1/sqrt(steps) once the run is many correlation times long
    predicted = int(math.ceil(done * (e / goal) ** 2)) if goal > 0 and e > 0 else done
    out.update(value=float(m), error=float(e), relative_error=float(e / abs(m)) if m else float("inf"),
               target=goal, met=bool(e <= goal), predicted_steps=predicted, tau_int_samples=tau)
    return out


def next_segment(sim, spec, status: dict, segment: int) -> int:
    """Production steps to add after a segment that missed the target: the predicted shortfall
    plus 10 % (at least a tenth of the run so far, at least one segment of `segment` steps when
    the run has one), never past the budget max_steps. 0 = the budget is spent."""
    run = sim.scene.run
    done = max(sim.step_count - run.equilibration, 0)
    left = spec.max_steps - done
    if left <= 0:
        return 0
    want = status.get("predicted_steps") or 2 * done
    add = max(int(1.1 * (want - done)), done // 10, 1)
    if segment:
        add = max(add, min(segment, left))
    every = max(sim.scene.observables.every, 1)
    add = int(math.ceil(add / every)) * every
    return min(add, left)
