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

import dataclasses
import math
import sys
import time
import warnings

import torch

from engine.core import checkpoint
from engine.core.errors import InputError, SimulationError
from engine.fluid import rules
from engine.fluid.grid import Grid, bin_particles
from engine.core.workspace import Workspace
from engine.observables import make_observers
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
        self._pre = None
        self.observers = make_observers(scene) if (scene.observables.any() or scene.rods.enabled) else []
        self._ops = list(self.plan.ops)     # engine.core.operation: each applies itself to this state
        self._sort_interval = scene.sort_interval()
        self.stop_requested = False   # set (e.g. by a signal handler) to end run() after the current step
        self._ran = False             # run() has stepped (its progress rate leaves the first step out)
        self._walls = scene.boundaries.walls.enabled
        self.wall_flow = None      # time-averaged near-wall flow of mirror ghosts (engine.boundaries.walls)
        self._le_rate = scene.boundaries.lees_edwards.shear_rate
        self._shift = torch.zeros(3, dtype=self.dtype, device=self.device)
        self.grid = Grid(self.cells, self._walls)
        from engine.core.kernels import make_kernels
        self.compiled = scene.run.compiled() if compiled is None else bool(compiled)
        self.md_compiled = self.compiled or (scene.run.md_compiled() if md_compiled is None else bool(md_compiled))
        self.ws = Workspace(self.device, self.dtype, make_kernels(self.compiled))
        if scene.run.rng_kind(self.compiled) == "counter":
            from engine.core.random_numbers import CounterRNG
            self.ws.counter_rng = CounterRNG(scene.run.seed, self.device)
        self._L = torch.tensor(self.cells, dtype=self.dtype, device=self.device).view(3, 1)
        self._inv_L = 1.0 / self._L
        self.wall_s = 0.0
        self.segments = []          # cost per process that ran this run (engine.core.run_directory)
        self.rods = None
        if scene.rods.enabled:
            self._setup_rods()
        if init:
            self._initialise()
        self._rule_kw = dict(kT=f.kT, mass=f.mass)
        # the collision draws the ghosts' thermal velocities (Rule.ghost_noise_in_collision)
        self.ghost_noise_in_collision = rules.get(f.rule).ghost_noise_in_collision

    # ---------------------------------------------------------------- rods
    def _setup_rods(self):
        """Rod shape, placement, rigid-body state and integrator (engine.rod_* modules)."""
        from engine.rods.rigid_body import MidplaneConstraint, MidplaneHarmonic, RigidRodIntegrator, RodState
        from engine.rods.placement import place_rods
        rs, f = self.scene.rods, self.scene.fluid
        self.rod_shape = shape = rs.shape()
        box = [float(c) for c in self.cells]
        self.rod_box = box
        self.rod_periodic = (True, True, not self._walls)
        dev, dt_ = self.device, self.dtype
        if rs.count == 1:
            pos = torch.tensor([list(rs.position) if rs.position else [0.5 * b for b in box]], dtype=dt_, device=dev)
            ax = torch.tensor([list(rs.axis)], dtype=dt_, device=dev)
        else:
            pl = place_rods(shape, box, phi=rs.phi if not rs.count else None, n_rods=rs.count or None,
                            generator=self.gen, dtype=dt_, device=dev, method=rs.placement)
            pos, ax = pl.position, pl.axis
        rho0 = f.n0 * f.mass
        self.rods = RodState.from_shape(shape, rho0, pos, ax)
        self.md_substeps = substeps = rs.md_substeps(f)
        from engine import theory as _th
        if pos.shape[0] > 1 or self._walls:
            k_min = _th.md_substeps_needed(rs.epsilon, shape.radius, self.rods.mass, f.dt)
            if substeps < k_min:
                raise InputError("rods.substeps", f"at least {k_min} for rods.epsilon = {rs.epsilon:g} kBT, "
                                 f"rod mass {self.rods.mass:.4g} and dt = {f.dt:g} (WCA contacts need "
                                 f"omega dt/K <= 0.5), or a softer epsilon", substeps)
            k_acc = _th.md_substeps_needed(rs.epsilon, shape.radius, self.rods.mass, f.dt, _th.MD_PHASE_ACCURATE)
            if substeps < k_acc:
                warnings.warn(f"rods.substeps = {substeps} resolves WCA contacts only coarsely at rods.epsilon = "
                              f"{rs.epsilon:g} kBT: {k_acc} keep the energy error of a contact below 1 % "
                              f"(stability suite)", stacklevel=2)
        constraint = MidplaneConstraint() if rs.confinement == "constraint" else None
        harmonic = MidplaneHarmonic(0.5 * box[2]) if rs.confinement == "harmonic" else None
        if pos.shape[0] > 1 or self._walls:
            # all K substeps as one fixed-shape function (engine.rods.md), compiled with the run,
            # or alone in shorter runs (run.compile auto: scene.COMPILE_MD_AUTO_STEPS)
            from engine.rods.md import FusedRodMD
            self.rod_integrator = FusedRodMD(shape, rs.epsilon, box, f.dt, substeps, walls=self._walls,
                                             constraint=constraint, harmonic=harmonic,
                                             compiled=self.md_compiled)
        else:                       # one free rod: no steric forces
            self.rod_integrator = RigidRodIntegrator(f.dt, substeps, forces=[harmonic] if harmonic else [],
                                                     constraint=constraint)
        self._rod_dP = torch.zeros_like(pos)
        self._rod_dL = torch.zeros_like(pos)
        self._rod_ghost = None
        self.rod_stats = {"bounced": 0, "repaired": 0}
        # clearance bounds of the fluid from the rods (see _op_bounce_back_rods); None: test all
        self._rod_cl, self._rod_pending, self._rod_md_motion, self._rod_skin = None, 0.0, 0.0, 0.0
        from engine.rods.coupling import RodOccupancy
        self._rod_skin_on = math.sqrt(3.0 * f.kT / f.mass) * f.dt < 0.1 * RodOccupancy.MARGIN
        bf = self.scene.boundaries.body_force
        self._accel_bound = 0.0 if bf.kind == "none" else float(max(abs(float(g)) for g in bf.g)) * math.sqrt(3.0)
        # Mach and Reynolds numbers of the swimmers (at the estimate eq. 15); warn beyond limits
        from engine import theory
        eta = rules.viscosity(dataclasses.asdict(f))["total"]
        v = theory.rod_swim_speed_estimate(shape) if shape.B1 else 0.0
        self.swimmer_numbers = theory.swimmer_numbers(shape.radius, shape.length, v, f.n0, eta, f.kT, f.mass)
        self.swimmer_numbers["eta"] = eta
        if self.swimmer_numbers["mach"] > theory.MACH_LIMIT or self.swimmer_numbers["reynolds"] > theory.REYNOLDS_LIMIT:
            warnings.warn(f"fast swimmers: Ma = {self.swimmer_numbers['mach']:.3g} (limit {theory.MACH_LIMIT}), "
                          f"Re = {self.swimmer_numbers['reynolds']:.3g} (limit {theory.REYNOLDS_LIMIT}); "
                          f"compressibility or inertia affect the flow (lower rods.B1)", stacklevel=2)

    def _rod_occupancy(self):
        from engine.rods.coupling import RodOccupancy
        return RodOccupancy(self.rods.position, self.rods.axis, self.rod_shape, self.rod_box, self.rod_periodic,
                            kernels=self.ws.k)

    def _rod_motion(self, pos_ref, axis_ref) -> float:
        """Farthest any rod sphere centre moved from the reference positions and axes:
        |dr| + s_max |de| (membership of the union of spheres depends on the centres only)."""
        if self.rods.position.shape[0] == 0:
            return 0.0
        from engine.rods.geometry import min_image
        moved = min_image(self.rods.position - pos_ref, self.rod_box, self.rod_periodic)
        s_max = self.rod_shape.half_span
        return float((moved.norm(dim=1) + s_max * (self.rods.axis - axis_ref).norm(dim=1)).max())

    def _rod_reach(self) -> float:
        """Farthest any rod sphere centre moved since the occupancy was built."""
        return self._rod_motion(self._rod_occ_pos, self._rod_occ_axis)

    def _ensure_capacity(self, n):
        cap = self._x.shape[1]
        if n <= cap:
            return
        new = int(n * 1.2) + 16
        for name in ("_x", "_v"):
            old = getattr(self, name)
            t = torch.zeros(3, new, dtype=old.dtype, device=old.device)
            t[:, :cap] = old
            setattr(self, name, t)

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
        if self._walls:
            x[2].clamp_(1e-6, self.cells[2] - 1e-6)
        v = torch.randn(3, N, generator=self.gen, dtype=self.dtype, device=self.device) * math.sqrt(f.kT / f.mass)
        v -= v.mean(1, keepdim=True)
        if self._le_rate:
            v[0] += self._le_rate * (x[1] - 0.5 * self.cells[1])
        if self.rods is not None:
            # fluid fills the box outside the rods at density n0: redraw positions inside rods
            from engine.rods.coupling import inside_rods
            occ = self._rod_occupancy()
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

    def _bin(self):
        self.bins = bin_particles(self.x_all, self._shift, self.grid, self.ws,
                                  le_offset=self.le_offset if self._le_rate else 0.0,
                                  le_dvx=self._le_rate * self.cells[1], v=self.v_all,
                                  position_sums=rules.get(self.scene.fluid.rule).position_sums)

    def _sampling(self, every=None) -> bool:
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
            self._check_rods()           # first: a rod blow-up spreads NaN to the fluid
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

    def _check_rods(self):
        """Rods overlapping deeper than 20 % of the contact distance 2R, NaN rod states, or
        fluid particles left inside a rod stop the run."""
        from engine.rods.coupling import inside_rods
        from engine.rods.steric import rod_wca
        st, sh = self.rods, self.rod_shape
        if not bool(torch.isfinite(st.position).all() and torch.isfinite(st.momentum).all()):
            raise SimulationError(f"step {self.step_count}: rod positions or momenta are NaN/Inf "
                                  f"(likely cause: WCA epsilon too stiff for the MD substeps, or dt too large)")
        if st.position.shape[0] > 1:
            res = rod_wca(st.position, st.axis, sh, self.scene.rods.epsilon, self.rod_box, walls=self._walls)
            dmin = float(res.min_pair_distance)
            if dmin < 0.8 * 2 * sh.radius:
                raise SimulationError(
                    f"step {self.step_count}: rods overlap, minimum sphere distance {dmin:.3g} < 0.8 x 2R "
                    f"(likely cause: too few MD substeps (rods.substeps = {self.md_substeps}) for "
                    f"rods.epsilon = {self.scene.rods.epsilon:g}, or a start configuration that overlaps)")
        occ = self._rod_occupancy()
        near = occ.near(self.x_fluid)
        ins = inside_rods(self.x_fluid[:, near].T, st.position, st.axis, sh, self.rod_box, self.rod_periodic, occ)
        n_in = int((ins >= 0).sum())
        if n_in:
            raise SimulationError(f"step {self.step_count}: {n_in} fluid particles inside rods "
                                  f"(likely cause: rods moved more than 0.4 a0 in one step -- rod speed or "
                                  f"dt too large)")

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
            p = p + self.rods.momentum.double().sum(0) + self._rod_dP.double().sum(0)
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
            self._rod_occ = None         # the rods' cell list is rebuilt at the next step
            self._rod_cl = None          # and every particle near a rod is tested

    def save_checkpoint(self, path):
        """Atomic, checksummed, fsync'ed (engine.core.checkpoint)."""
        checkpoint.save(self.state_dict(), path)

    def load_checkpoint(self, path):
        """Plain tensors only (weights_only=True) and a verified checksum (engine.core.checkpoint)."""
        self.load_state_dict(checkpoint.load(path))
