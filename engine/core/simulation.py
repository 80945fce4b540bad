"""A simulation executes the compiled step plan on tensors of one device.

    from engine import Scene, Simulation
    sim = Simulation(Scene.from_dict({"box": {"cells": [16, 16, 16]}, "fluid": {"rule": "at"}}))
    sim.run(100)

State: fluid particles x, v as (3, N) tensors (a (3, N + G) buffer whose tail holds the ghost
particles of the current step), a seeded torch.Generator, the step counter, the Lees-Edwards
offset and the observers' time series. Checkpoints hold all of it, so a resumed CPU run equals
an uninterrupted one.
"""
from __future__ import annotations

import math
import sys
import time

import torch

from engine.core import checkpoint
from engine.core.errors import InputError, SimulationError
from engine.fluid import rules
from engine.fluid.grid import bin_particles
from engine.core.workspace import Workspace
from engine.core.plan import compile_plan

DTYPES = {"float32": torch.float32, "float64": torch.float64}


def resolve_device(name: str, field: str = "run.device") -> torch.device:
    """The torch device of a scene's ``run.device``, refused with one line (naming ``field``)
    before anything is allocated when this torch build or this machine does not have it."""
    name = str(name)
    if name == "cpu":
        return torch.device("cpu")
    if not (name == "cuda" or (name.startswith("cuda:") and name[5:].isdigit())):
        raise InputError(field, "cpu, cuda or cuda:N (N a device index)", name)
    if not torch.backends.cuda.is_built():
        raise InputError(field, "cpu with this torch build, which has no CUDA (install a CUDA build of torch "
                                "for a GPU)", name)
    n = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if n == 0:
        raise InputError(field, "cpu here (this machine has no usable CUDA device)", name)
    index = int(name[5:]) if ":" in name else 0
    if index >= n:
        raise InputError(field, f"cpu or cuda:0 … cuda:{n - 1} (this machine has {n} CUDA device(s))", name)
    return torch.device(name)


class Simulation:
    def __init__(self, scene, init: bool = True, compiled: bool | None = None, md_compiled: bool | None = None):
        """`compiled` and `md_compiled` override run.compile: auto for the kernels and for the rods'
        MD (a resumed run keeps the decisions of its start, so that its random stream and kernels
        do not change when its length does). Compiled kernels imply a compiled MD."""
        self.scene = scene.validate()
        self.plan = compile_plan(scene)
        self.device = resolve_device(scene.run.device)
        self.dtype = DTYPES[scene.run.dtype]
        self.gen = torch.Generator(device=self.device)
        self.gen.manual_seed(int(scene.run.seed))
        f = scene.fluid
        self.cells = scene.box.cells
        self.volume = float(self.cells[0] * self.cells[1] * self.cells[2])
        self.n_fluid = self.plan.n_particles
        self.n_ghost = 0
        cap = self.n_fluid + self.plan.n_ghost_max
        self._x = torch.zeros(3, cap, dtype=self.dtype, device=self.device)
        self._v = torch.zeros(3, cap, dtype=self.dtype, device=self.device)
        self.step_count = 0
        self.time = 0.0
        self.le_offset = 0.0
        self.le_momentum = 0.0        # x momentum per mass added by the Lees-Edwards boundary
        self.bins = None
        self.last_chi = None
        self.pre_collision_v = None   # velocities before this step's collision, while an observer samples it
        self.observers = self.plan.observers     # the ones the plan's Measure operations record
        self._ops = list(self.plan.ops)     # engine.core.operation: each applies itself to this state
        self.stop_requested = False   # set (e.g. by a signal handler) to end run() after the current step
        self._ran = False             # run() has stepped (its progress rate leaves the first step out)
        self.walls = scene.boundaries.walls.enabled
        self.wall_flow = None      # time-averaged near-wall flow of mirror ghosts (engine.boundaries.walls)
        self.body_accel_x = None   # this step's body-force acceleration along x, for the walls' bounce-back
        self.shear_rate = scene.boundaries.lees_edwards.shear_rate
        self.shift = torch.zeros(3, dtype=self.dtype, device=self.device)   # this step's grid shift
        self.grid = self.plan.grid
        from engine.core.kernels import make_kernels
        self.compiled = self.plan.compiled if compiled is None else bool(compiled)
        self.md_compiled = self.compiled or (self.plan.md_compiled if md_compiled is None else bool(md_compiled))
        self.ws = Workspace(self.device, self.dtype, make_kernels(self.compiled))
        if scene.run.rng_kind(self.compiled) == "counter":
            from engine.core.random_numbers import CounterRNG
            self.ws.counter_rng = CounterRNG(scene.run.seed, self.device)
        for op in self._ops:
            op.attach(self)           # each reserves its scratch buffers (engine.core.operation)
        self.box_lengths = torch.tensor(self.cells, dtype=self.dtype, device=self.device).view(3, 1)
        self.inv_box_lengths = 1.0 / self.box_lengths
        self.wall_s = 0.0
        self.segments = []          # cost per process that ran this run (engine.core.run_directory)
        self.rods = None
        if scene.rods.enabled:
            self._setup_rods()
        if init:
            self._initialise()
        # the collision draws the ghosts' thermal velocities (Rule.ghost_noise_in_collision)
        self.ghost_noise_in_collision = rules.get(f.rule).ghost_noise_in_collision

    # ---------------------------------------------------------------- rods
    def _setup_rods(self):
        """Rod shape, placement, rigid-body state, MD and coupling state (engine.rods.setup)."""
        from engine.rods.setup import attach_rods
        attach_rods(self)

    @property
    def rod_stats(self) -> dict:
        """Counts of the rod coupling: bounced, tested, repaired and relocated fluid particles."""
        return self.rod_coupling.stats

    def rod_occupancy(self):
        """A fresh cell list of the rods where they are now (engine.rods.coupling.RodOccupancy)."""
        return self.rod_coupling.build_occupancy()

    def append_ghosts(self, x, v) -> int:
        """Append ghost particles x, v (3, G) after the fluid and the ghosts of this step (the
        buffer grows when needed); returns the index of the first. The step drops them at its end."""
        start = self.n_fluid + self.n_ghost
        n = start + x.shape[1]
        cap = self._x.shape[1]
        if n > cap:
            new = int(n * 1.2) + 16
            for name in ("_x", "_v"):
                old = getattr(self, name)
                t = torch.zeros(3, new, dtype=old.dtype, device=old.device)
                t[:, :cap] = old
                setattr(self, name, t)
        self._x[:, start:n] = x
        self._v[:, start:n] = v
        self.n_ghost += x.shape[1]
        return start

    # ---------------------------------------------------------------- views
    @property
    def x_fluid(self):
        return self._x[:, :self.n_fluid]

    @property
    def v_fluid(self):
        return self._v[:, :self.n_fluid]

    @property
    def x_all(self):
        return self._x[:, :self.n_fluid + self.n_ghost]

    @property
    def v_all(self):
        return self._v[:, :self.n_fluid + self.n_ghost]

    # ---------------------------------------------------------------- set-up
    def _initialise(self):
        """Uniform random positions, Maxwell-Boltzmann velocities with zero total momentum;
        under Lees-Edwards shear the linear profile v_x = rate (y - Ly/2) is added (thesis L6953)."""
        f = self.scene.fluid
        N = self.n_fluid
        L = torch.tensor(self.cells, dtype=self.dtype, device=self.device).view(3, 1)
        x = torch.rand(3, N, generator=self.gen, dtype=self.dtype, device=self.device) * L
        if self.walls:
            x[2].clamp_(1e-6, self.cells[2] - 1e-6)
        v = torch.randn(3, N, generator=self.gen, dtype=self.dtype, device=self.device) * math.sqrt(f.kT / f.mass)
        v -= v.mean(1, keepdim=True)
        if self.shear_rate:
            v[0] += self.shear_rate * (x[1] - 0.5 * self.cells[1])
        if self.rods is not None:
            # fluid fills the box outside the rods at density n0: redraw positions inside rods
            from engine.rods.coupling import inside_rods
            occ = self.rod_occupancy()
            for _ in range(100):
                inside = inside_rods(x.T, self.rods.position, self.rods.axis, self.rod_shape, self.rod_box,
                                     self.rod_periodic, occ) >= 0
                k = int(inside.sum())
                if k == 0:
                    break
                x[:, inside] = torch.rand(3, k, generator=self.gen, dtype=self.dtype, device=self.device) * L
        self.x_fluid.copy_(x)
        self.v_fluid.copy_(v)

    # ---------------------------------------------------------------- operations

    def bin(self):
        """Cell indices (and the cell sums the rule needs) of fluid and ghosts in the shifted grid."""
        self.bins = bin_particles(self.x_all, self.shift, self.grid, self.ws,
                                  le_offset=self.le_offset if self.shear_rate else 0.0,
                                  le_dvx=self.shear_rate * self.cells[1], v=self.v_all,
                                  position_sums=rules.get(self.scene.fluid.rule).position_sums)

    def sampling(self, every=None) -> bool:
        """Whether the coming step is one an observer samples (every `every` steps after equilibration)."""
        s = self.step_count + 1
        eq = self.scene.run.equilibration
        return s > eq and (s - eq) % (every or self.scene.observables.every) == 0

    # ---------------------------------------------------------------- driving
    def step(self):
        for op in self._ops:
            op(self)
        self.n_ghost = 0
        self.step_count += 1
        self.time += self.scene.fluid.dt

    def step_timed(self, timings: dict):
        """One step, accumulating wall seconds per plan operation into `timings` (benchmarks)."""
        sync = torch.cuda.synchronize if self.device.type == "cuda" else (lambda: None)
        for op in self._ops:
            t0 = time.perf_counter()
            op(self)
            sync()
            name = op.name
            timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0
        self.n_ghost = 0
        self.step_count += 1
        self.time += self.scene.fluid.dt

    def check_health(self):
        """Stop with a clear message when the fluid became unphysical: NaN/Inf velocities or
        positions, or a temperature run-away (kinetic temperature above
        run.max_temperature_ratio * kT). Costs two reductions; runs every run.check_every steps."""
        f = self.scene.fluid
        if self.rods is not None and self.rods.position.shape[0]:
            from engine.rods.setup import check_rods
            check_rods(self)             # first: a rod blow-up spreads NaN to the fluid
        v = self.v_fluid
        e = float((v.double() ** 2).sum())
        if not math.isfinite(e) or not bool(torch.isfinite(self.x_fluid).all()):
            raise SimulationError(
                f"step {self.step_count}: fluid velocities or positions are NaN/Inf "
                f"(likely cause: dt = {f.dt} too large for the forces, or a body force/shear rate far "
                f"beyond the linear regime)")
        kT = f.mass * e / (3 * self.n_fluid)
        if kT > self.scene.run.max_temperature_ratio * f.kT:
            raise SimulationError(
                f"step {self.step_count}: temperature run-away, kinetic kT = {kT:.4g} > "
                f"{self.scene.run.max_temperature_ratio} x fluid.kT (likely cause: SRD without thermostat "
                f"under a body force or shear, or dt too large)")

    def run(self, steps: int, progress: bool = False, callback=None, callback_every: int = 0):
        """Advance `steps` steps; with `progress`, report steps, rate and time left on stderr.
        Raises SimulationError (engine.core.errors) when `check_health` finds the run unphysical."""
        t0 = time.perf_counter()
        last = first = t0
        fresh = not self._ran            # this object's first steps compile what run.compile asks for
        check = self.scene.run.check_every
        for i in range(steps):
            if self.stop_requested:
                break
            self.step()
            if check and self.step_count % check == 0:
                self.check_health()
            if callback is not None and callback_every and (i + 1) % callback_every == 0:
                callback(self)
            if progress:
                now = time.perf_counter()
                if fresh and i == 0:
                    first = now      # the first step compiles: the rate leaves it out
                if now - last > 5.0 or i + 1 == steps:
                    eq, prod = self.scene.run.equilibration, self.scene.run.steps
                    phase = (f"equilibration {self.step_count}/{eq}" if self.step_count <= eq
                             else f"production {self.step_count - eq}/{prod}")
                    head = f"step {self.step_count} ({phase}; this call {i + 1}/{steps})"
                    if fresh and i == 0:
                        what = ("compiling the kernels" if self.compiled else "compiling the rods' MD"
                                if getattr(getattr(self, "rod_integrator", None), "_compiled", False) else "")
                        print(f"{head} took {now - t0:.1f} s" + (f" ({what})" if what else ""),
                              file=sys.stderr, flush=True)
                    else:
                        rate = (i if fresh else i + 1) / max(now - first, 1e-12)
                        left = (steps - i - 1) / rate
                        print(f"{head} {rate:.1f} steps/s, {rate * self.n_fluid:.3g} particle-steps/s, "
                              f"{left:.0f} s left", file=sys.stderr, flush=True)
                    last = now
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        self._ran = self._ran or steps > 0
        self.wall_s += time.perf_counter() - t0

    # ---------------------------------------------------------------- checks
    def total_momentum(self):
        return self.v_fluid.double().sum(1) * self.scene.fluid.mass

    def total_momentum_with_rods(self):
        p = self.total_momentum()
        if self.rods is not None:
            p = p + self.rods.momentum.double().sum(0) + self.rod_coupling.dP.double().sum(0)
        return p

    def kinetic_energy(self):
        return 0.5 * self.scene.fluid.mass * float((self.v_fluid.double() ** 2).sum())

    def summary(self) -> dict:
        out = {}
        for o in self.observers:
            out.update(o.summary())
        return out

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self) -> dict:
        return {"x": self.x_fluid.cpu().clone(), "v": self.v_fluid.cpu().clone(),
                "step": self.step_count, "time": self.time, "le_offset": self.le_offset,
                "le_momentum": self.le_momentum, "generator": self.gen.get_state(),
                "counter_rng": None if self.ws.counter_rng is None else self.ws.counter_rng.state(),
                "observers": [o.state() for o in self.observers], "scene": self.scene.to_dict(),
                "wall_s": self.wall_s, "segments": [dict(s) for s in self.segments], "compiled": self.compiled, "md_compiled": self.md_compiled,
                "wall_flow": None if self.wall_flow is None else self.wall_flow.cpu().clone(),
                "rods": None if self.rods is None else {
                    k: getattr(self.rods, k).cpu().clone() for k in ("position", "axis", "momentum", "angular_momentum")}}

    def load_state_dict(self, st: dict):
        if st["x"].shape[1] != self.n_fluid:
            raise InputError("checkpoint", f"a checkpoint of a scene with {self.n_fluid} particles", st["x"].shape[1])
        self.x_fluid.copy_(st["x"].to(self.device, self.dtype))
        self.v_fluid.copy_(st["v"].to(self.device, self.dtype))
        self.step_count = int(st["step"])
        self.time = float(st["time"])
        self.le_offset = float(st["le_offset"])
        self.le_momentum = float(st["le_momentum"])
        self.gen.set_state(st["generator"])
        if self.ws.counter_rng is not None and st.get("counter_rng") is not None:
            self.ws.counter_rng.load_state(st["counter_rng"])
        self.wall_s = float(st.get("wall_s", 0.0))
        self.segments = [dict(s) for s in st.get("segments", [])]
        wf = st.get("wall_flow")
        self.wall_flow = None if wf is None else wf.to(self.device, self.dtype)
        for o, s in zip(self.observers, st["observers"]):
            o.load_state(s)
        if self.rods is not None and st.get("rods") is not None:
            for k, t in st["rods"].items():
                setattr(self.rods, k, t.to(self.device, self.dtype))
            self.rods.force = None       # recomputed at the next MD substep
            self.rod_coupling.forget()   # cell list rebuilt, every particle near a rod tested

    def save_checkpoint(self, path):
        """Atomic, checksummed, fsync'ed (engine.core.checkpoint)."""
        checkpoint.save(self.state_dict(), path)

    def load_checkpoint(self, path):
        """Plain tensors only (weights_only=True) and a verified checksum (engine.core.checkpoint)."""
        self.load_state_dict(checkpoint.load(path))
