"""Declarative, validated scene description (box, boundaries, fluid, observables, run).

A scene is plain data; `engine.core.plan.compile_plan` turns it into the ordered step plan.
Scenes load from YAML/dicts with `Scene.from_dict`; every field is checked with a message
naming the field and the allowed values (`engine.core.errors.InputError`).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import os
from dataclasses import dataclass, field
from typing import Any

from engine.core.errors import InputError, finite_number
from engine.fluid import rules

DTYPES = ("float32", "float64")
AXES = ("x", "y", "z")


@dataclass
class Box:
    """Simulation box in units of the cell size a0 (whole numbers of cells)."""
    cells: tuple = (16, 16, 16)

    def validate(self):
        if not isinstance(self.cells, (list, tuple)) or len(self.cells) != 3:
            raise InputError("box.cells", "a list of three whole numbers of cells [Lx, Ly, Lz]", self.cells)
        out = []
        for i, c in enumerate(self.cells):
            if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) or not float(c).is_integer():
                raise InputError(f"box.cells[{i}]", "a whole number of cells (the box must be a whole number of cells a0)", c)
            if int(c) < 1:
                raise InputError(f"box.cells[{i}]", "an integer >= 1", c)
            out.append(int(c))
        self.cells = tuple(out)


WALL_GHOSTS = ("mirror", "thermal")


@dataclass
class Walls:
    """No-slip slit walls normal to z at z = 0 and z = Lz (bounce-back + ghost particles).
    ghosts: 'mirror' gives the ghosts of a cut cell the odd reflection of the fluid's mean
    velocity next to the wall (no slip, docs/validation.md); 'thermal' gives them zero mean
    (thesis eq. 3.16, the papers' treatment, which leaves a slip length of ~0.16 a0)."""
    enabled: bool = False
    ghosts: str = "mirror"

    def validate(self):
        if self.ghosts not in WALL_GHOSTS:
            raise InputError("boundaries.walls.ghosts", "one of " + ", ".join(WALL_GHOSTS), self.ghosts)


@dataclass
class LeesEdwards:
    """Lees-Edwards shear: gradient along y, flow along x; v_x(y) = shear_rate (y - Ly/2)."""
    shear_rate: float = 0.0


BODY_FORCE_KINDS = ("none", "uniform", "double_poiseuille", "kolmogorov")


@dataclass
class BodyForce:
    """Constant acceleration g per particle. kind 'uniform': g everywhere;
    'double_poiseuille': +g_x for y < Ly/2 and -g_x above (physics.md sec. 1, thesis L6935);
    'kolmogorov': g_x sin(2 pi y / Ly), a periodic shear flow without force jumps."""
    kind: str = "none"   # none | uniform | double_poiseuille | kolmogorov
    g: tuple = (0.0, 0.0, 0.0)


@dataclass
class Boundaries:
    walls: Walls = field(default_factory=Walls)
    lees_edwards: LeesEdwards = field(default_factory=LeesEdwards)
    body_force: BodyForce = field(default_factory=BodyForce)

    def validate(self, box: Box):
        self.walls.validate()
        if self.walls.enabled and box.cells[2] < 2:
            raise InputError("box.cells[2]", "at least 2 cells between the slit walls (wall gap below one cell is not a fluid)", box.cells[2])
        le = self.lees_edwards.shear_rate
        if not _finite(le):
            raise InputError("boundaries.lees_edwards.shear_rate", "a finite number", le)
        if le != 0.0 and self.walls.enabled:
            raise InputError("boundaries.lees_edwards", "off when slit walls are on (shear is along y, walls normal to z; combine them in a later version)", le)
        bf = self.body_force
        if bf.kind not in BODY_FORCE_KINDS:
            raise InputError("boundaries.body_force.kind", "one of " + ", ".join(BODY_FORCE_KINDS), bf.kind)
        if not isinstance(bf.g, (list, tuple)) or len(bf.g) != 3 or not all(_finite(x) for x in bf.g):
            raise InputError("boundaries.body_force.g", "three finite numbers [gx, gy, gz]", bf.g)
        bf.g = tuple(float(x) for x in bf.g)
        if bf.kind in ("double_poiseuille", "kolmogorov") and (bf.g[1] != 0 or bf.g[2] != 0):
            raise InputError("boundaries.body_force.g", f"[g, 0, 0] for {bf.kind} (flow along x, gradient along y)", bf.g)
        if bf.kind == "double_poiseuille" and box.cells[1] % 2:
            raise InputError("box.cells[1]", "an even number of cells for double_poiseuille", box.cells[1])


@dataclass
class Fluid:
    """The MPCD fluid: density n0 (particles per cell), kBT, particle mass m0, time step dt,
    collision rule and its parameters."""
    n0: float = 10.0
    kT: float = 1.0
    mass: float = 1.0
    dt: float = 0.1
    rule: str = "at"
    # The rules' own keys, kept flat as the scene files write them; each rule reads and checks
    # them as its parameter dataclass (Rule.params: srd.SRDParameters, at_a.ATaParameters,
    # extended.ExtendedParameters), whose defaults these equal (tests/fluid/test_rule_parameters.py)
    srd_angle: float = 130.0
    srd_thermostat: bool = False
    c: float = 0.01
    probability: str = "bounded"
    angular_momentum: bool = True
    restore_kT: bool = True
    thermostat: bool = True
    # the keys of rules registered from outside the engine (their Rule.params fields that are not
    # fields here), as a scene file writes them flat beside the others
    rule_keys: dict = field(default_factory=dict)

    def validate(self):
        rules.get(self.rule)                    # an unknown rule: fluid.rule, the registered ones
        if not _finite(self.n0) or self.n0 <= 0:
            raise InputError("fluid.n0", "a positive number of particles per cell (> 0)", self.n0)
        if not _finite(self.kT) or self.kT <= 0:
            raise InputError("fluid.kT", "a positive temperature (> 0)", self.kT)
        if not _finite(self.mass) or self.mass <= 0:
            raise InputError("fluid.mass", "a positive particle mass (> 0)", self.mass)
        if not _finite(self.dt) or self.dt <= 0:
            raise InputError("fluid.dt", "a positive time step (> 0)", self.dt)
        for rule in rules.REGISTRY.values():     # every rule's own fields, used or not (as before)
            rule.validate(self)


CONFINEMENTS = ("none", "constraint", "harmonic")


@dataclass
class Rods:
    """Rigid squirmer rods (physics.md sec. 2-3): `count` rods or area fraction `phi` in the slit
    midplane; geometry (n_spheres, radius, spacing d or aspect_ratio alpha; 0 = not given),
    squirmer slip B1, beta and pusher/puller chi; WCA epsilon (kBT), MD substeps per MPCD step,
    midplane confinement, further one-body `forces` by name. A single rod (count 1) sits at `position` (default: box centre)
    along `axis`. `trajectory_every`: steps between rod snapshots (0 = observables.every)."""
    enabled: bool = False
    count: int = 0
    phi: float = 0.0
    n_spheres: int = 10
    radius: float = 3.0
    spacing: float = 0.0
    aspect_ratio: float = 0.0
    chi: float = 0.0
    B1: float = 0.1
    beta: float = 0.0
    epsilon: float = 1.0e4
    # MD substeps per MPCD step; auto: the fewest that keep the energy error of a WCA contact below
    # 1 % (theory.md_substeps_needed at MD_PHASE_ACCURATE, from the rod mass, epsilon and dt)
    substeps: int | str = field(default="auto", metadata={"auto_or_int": True})
    confinement: str = "none"
    # one-body forces on each rod by registered name (engine.rods.forces), beside WCA and walls
    forces: tuple = ()
    position: tuple = ()
    axis: tuple = (1.0, 0.0, 0.0)
    trajectory_every: int = 0
    # initial placement (engine.rods.placement): auto = the papers' (random below φ = 0.6, lattice
    # from 0.6 on), lattice, or random (random at any φ, compressed where needed)
    placement: str = "auto"

    def shape(self):
        from engine.rods.geometry import RodShape
        return RodShape(n_spheres=self.n_spheres, radius=self.radius,
                        spacing=self.spacing if self.spacing > 0 else (0.0 if self.n_spheres == 1 and not self.aspect_ratio else None),
                        aspect_ratio=self.aspect_ratio if self.aspect_ratio > 0 else None,
                        chi=self.chi, B1=self.B1, beta=self.beta)

    def md_substeps(self, fluid) -> int:
        """The MD substeps per MPCD step: `substeps`, or for auto the engine's rule
        (theory.md_substeps_needed at MD_PHASE_ACCURATE: energy error of a contact < 1 %)."""
        if self.substeps != "auto":
            return int(self.substeps)
        from engine import theory
        sh = self.shape()
        return theory.md_substeps_needed(self.epsilon, sh.radius, sh.mass(fluid.n0 * fluid.mass), fluid.dt,
                                         theory.MD_PHASE_ACCURATE)

    def validate(self, box):
        if not self.enabled:
            return
        self.shape()          # geometry errors name rods.<field>
        if self.count < 0:
            raise InputError("rods.count", "an integer >= 0", self.count)
        if self.count == 0 and not (0.0 < self.phi < 1.0):
            raise InputError("rods.phi", "a number in (0, 1) when rods.count is 0", self.phi)
        if not _finite(self.epsilon) or self.epsilon <= 0:
            raise InputError("rods.epsilon", "a positive WCA energy in kBT (> 0)", self.epsilon)
        if self.substeps != "auto" and (isinstance(self.substeps, bool) or not isinstance(self.substeps, int)
                                        or self.substeps < 1):
            raise InputError("rods.substeps", "auto or an integer >= 1 (MD steps per MPCD step)", self.substeps)
        if self.confinement not in CONFINEMENTS:
            raise InputError("rods.confinement", "one of " + ", ".join(CONFINEMENTS), self.confinement)
        from engine.rods import forces as rod_forces
        if isinstance(self.forces, str) or not all(isinstance(n, str) for n in self.forces):
            raise InputError("rods.forces", "a list of names of registered rod forces: "
                             + ", ".join(rod_forces.names()), self.forces)
        for name in self.forces:
            rod_forces.check(name)
        from engine.rods.placement import PLACEMENTS
        if self.placement not in PLACEMENTS:
            raise InputError("rods.placement", "one of " + ", ".join(PLACEMENTS), self.placement)
        if self.position and (len(self.position) != 3 or not all(_finite(p) for p in self.position)):
            raise InputError("rods.position", "three numbers [x, y, z]", self.position)
        if len(self.axis) != 3 or not all(_finite(a) for a in self.axis) or sum(a * a for a in self.axis) == 0:
            raise InputError("rods.axis", "three numbers, not all zero", self.axis)
        if self.trajectory_every < 0:
            raise InputError("rods.trajectory_every", "an integer >= 0", self.trajectory_every)
        L = self.shape().length
        if max(box.cells[0], box.cells[1]) <= L or min(box.cells[0], box.cells[1]) < 4 * self.radius:
            raise InputError("box.cells", f"longer than the rod (l_S = {L:g}) and at least 4R = "
                             f"{4 * self.radius:g} in x and y", list(box.cells))


@dataclass
class Profile:
    """A binned profile of a per-particle quantity along an axis, time-averaged."""
    quantity: str = "vx"   # density | vx | vy | vz
    axis: str = "y"
    bins: int = 0          # 0: one bin per cell

    def validate(self, i):
        if self.quantity not in ("density", "vx", "vy", "vz"):
            raise InputError(f"observables.profiles[{i}].quantity", "one of density, vx, vy, vz", self.quantity)
        if self.axis not in AXES:
            raise InputError(f"observables.profiles[{i}].axis", "one of x, y, z", self.axis)
        if not isinstance(self.bins, int) or self.bins < 0:
            raise InputError(f"observables.profiles[{i}].bins", "an integer >= 0 (0 = one bin per cell)", self.bins)


@dataclass
class Observables:
    """What to measure, every `every` steps after `equilibration` steps. Nothing listed → nothing measured."""
    every: int = 10
    temperature: bool = False
    momentum: bool = False
    pressure: bool = False        # kinetic n kBT + collisional momentum flux, eq. (11) paper I
    shear_stress: bool = False    # kinetic eq. (34) + collisional eq. (24) of paper I
    collision_rate: bool = False  # extended rule: fraction of cells that collide, <chi>
    fields: bool = False          # time-averaged density and velocity per cell (3D)
    flow_field: dict = None       # rods: {kind: bulk|slit, r_max, bins_r, bins_angle} around rod 0
    profiles: list = field(default_factory=list)

    def validate(self):
        if not isinstance(self.every, int) or self.every < 1:
            raise InputError("observables.every", "an integer >= 1", self.every)
        if self.flow_field is not None:
            ff = self.flow_field
            if not isinstance(ff, dict) or ff.get("kind") not in ("bulk", "slit"):
                raise InputError("observables.flow_field.kind", "bulk or slit", ff)
            for k in ff:
                if k not in ("kind", "r_max", "bins_r", "bins_angle"):
                    raise InputError(f"observables.flow_field.{k}", "a known key: kind, r_max, bins_r, bins_angle", "unknown key")
        self.profiles = [p if isinstance(p, Profile) else _build(Profile, p, f"observables.profiles[{i}]")
                         for i, p in enumerate(self.profiles)]
        for i, p in enumerate(self.profiles):
            p.validate(i)

    def any(self) -> bool:
        """Anything to measure besides the rod trajectory (which rods always record)?"""
        return bool(self.temperature or self.momentum or self.pressure or self.shear_stress
                    or self.collision_rate or self.fields or self.profiles)


RNG_KINDS = ("auto", "torch", "counter")
#: run.compile auto compiles runs of at least this many steps: 1.9 times the break-even of the whole
#: compiled step against the MD compiled alone, the tier below (small slit with rods, empty inductor
#: cache, Xeon: ~97 s more compilation for 6.1 ms saved per step, ~15 900 steps;
#: benchmarks/results/compile_md_only_xeon_s20.md; 3.2 times on the AVX2 VM), and 3.8 times the
#: break-even against fully eager steps (7 865 steps, compile_break_even_xeon_s20.md)
COMPILE_AUTO_STEPS = 30000
#: run.compile auto compiles the rods' MD substeps alone (engine.rods.md.FusedRodMD) in shorter runs
#: of at least this many steps: 1.4 times their break-even in the small slit with rods on the AVX2
#: VM (32 s of compilation with an empty inductor cache for 22 ms saved per eager step, 1450 steps;
#: benchmarks/results/compile_md_only_epyc.md), 0.9 times on the Xeon (21 s for 9.6 ms, 2 230
#: steps; 790 with a warm cache). The MD is a few hundred small operations per step in eager mode,
#: the largest part of an eager step with rods.
COMPILE_MD_AUTO_STEPS = 2000
MAX_THERMAL_PATH = 2.0  # cells a thermal particle may cross per step (dt sqrt(kT/m)); stable runs measured to 1
MAX_SHEAR_RATE = 1.0    # Lees-Edwards: shear velocity across one cell, in units of the thermal speed
MAX_BODY_KICK = 0.1     # body force: velocity kick per step g dt, in units of the thermal speed
SORT_TRAVEL = 2.0       # cells a thermal particle crosses between two reorderings (run.sort_every = auto)


TARGET_ERROR_OBSERVABLES = ("P", "kT", "eta", "swim_speed", "polar_order")


@dataclass
class TargetError:
    """Stop the run at a target error (engine.core.target_error): the run's `steps` are a first
    segment; while the block error of `observable` exceeds `relative` x |mean| (or `absolute`),
    the run extends itself in checkpointed segments up to `max_steps` production steps in all,
    then ends `failed` with the error it reached."""
    observable: str = "P"
    relative: float = 0.0
    absolute: float = 0.0
    max_steps: int = 0

    def goal(self, mean: float) -> float:
        return self.absolute if self.absolute > 0 else self.relative * abs(mean)

    def validate(self, run, scene):
        if self.observable not in TARGET_ERROR_OBSERVABLES:
            raise InputError("run.target_error.observable", "one of " + ", ".join(TARGET_ERROR_OBSERVABLES),
                             self.observable)
        for k in ("relative", "absolute"):
            v = getattr(self, k)
            if not _finite(v) or v < 0:
                raise InputError(f"run.target_error.{k}", "a number >= 0", v)
        if (self.relative > 0) == (self.absolute > 0):
            raise InputError("run.target_error", "exactly one of relative (e.g. 0.02) or absolute > 0",
                             {"relative": self.relative, "absolute": self.absolute})
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) or self.max_steps < run.steps:
            raise InputError("run.target_error.max_steps", f"an integer >= run.steps ({run.steps}): the step budget",
                             self.max_steps)
        need = {"P": scene.observables.pressure, "kT": scene.observables.temperature,
                "eta": scene.observables.shear_stress and scene.boundaries.lees_edwards.shear_rate != 0,
                "swim_speed": scene.rods.enabled, "polar_order": scene.rods.enabled}[self.observable]
        if not need:
            what = {"P": "observables.pressure: true", "kT": "observables.temperature: true",
                    "eta": "observables.shear_stress: true and a Lees-Edwards shear rate",
                    "swim_speed": "rods", "polar_order": "rods"}[self.observable]
            raise InputError("run.target_error.observable", f"an observable the scene measures ({self.observable} "
                             f"needs {what})", self.observable)


@dataclass
class Run:
    steps: int = 1000
    equilibration: int = 0
    seed: int = 1
    device: str = "cpu"
    dtype: str = "float32"
    checkpoint_every: int = 0     # steps; 0 = only at the end
    write_every: int = 0          # flush observables to HDF5 every N steps (0 = at checkpoints/end)
    # reorder particles by cell every N steps (0 = never; auto: Scene.sort_interval): the per-cell
    # gathers and sums of a sorted fluid are ~10x faster (cache locality)
    sort_every: int | str = field(default="auto", metadata={"auto_or_int": True})
    # fuse the per-particle kernels with torch.compile (engine.core.kernels): true, false, or auto =
    # compile when the run is long enough to pay back the compilation (COMPILE_AUTO_STEPS)
    compile: bool | str = field(default="auto", metadata={"auto_or_bool": True})
    rng: str = "auto"             # thermal draws: torch (torch.Generator), counter (engine.core.random_numbers,
                                  # fused), auto = counter when compiled, else torch
    check_every: int = 100        # health check (NaN/Inf, temperature run-away) every N steps (0 = off)
    max_temperature_ratio: float = 3.0   # stop when the measured kT exceeds this multiple of fluid.kT
    target_error: TargetError | None = None   # extend the run until an observable's error is met

    def compiled(self) -> bool:
        """Whether the kernels are compiled: run.compile, with auto resolved from the run length
        (equilibration + steps >= COMPILE_AUTO_STEPS)."""
        return self._compiles(COMPILE_AUTO_STEPS)

    def _compiles(self, auto_steps: int) -> bool:
        """run.compile, with auto: at least `auto_steps` steps (equilibration + steps)."""
        if self.compile == "auto":
            return self.equilibration + self.steps >= auto_steps
        return bool(self.compile)

    def md_compiled(self) -> bool:
        """Whether the rods' MD substeps are compiled: with the kernels (`compiled`), and with
        run.compile auto also in runs of at least COMPILE_MD_AUTO_STEPS steps (the MD compiles in
        ~30 s, the whole step in ~250 s: docs/performance.md)."""
        return self._compiles(COMPILE_MD_AUTO_STEPS)

    def rng_kind(self, compiled: bool | None = None) -> str:
        """The generator of the thermal draws: "counter" or "torch"; auto = counter when the kernels
        are compiled (`compiled`, default: this run's decision), else torch."""
        if self.rng == "auto":
            return "counter" if (self.compiled() if compiled is None else compiled) else "torch"
        return self.rng

    def validate(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not (0 <= self.seed < 2 ** 63):
            raise InputError("run.seed", "an integer in [0, 2^63)", self.seed)
        if not _finite(self.max_temperature_ratio) or self.max_temperature_ratio <= 1:
            raise InputError("run.max_temperature_ratio", "a number > 1", self.max_temperature_ratio)
        if self.sort_every != "auto" and (isinstance(self.sort_every, bool) or not isinstance(self.sort_every, int)
                                          or self.sort_every < 0):
            raise InputError("run.sort_every", "auto or an integer >= 0", self.sort_every)
        for name in ("steps", "equilibration", "checkpoint_every", "write_every", "check_every"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 0:
                raise InputError(f"run.{name}", "an integer >= 0", val)
        if self.compile not in (True, False, "auto"):
            raise InputError("run.compile", "true, false or auto", self.compile)
        if self.rng not in RNG_KINDS:
            raise InputError("run.rng", "one of " + ", ".join(RNG_KINDS), self.rng)
        if self.dtype not in DTYPES:
            raise InputError("run.dtype", "one of float32, float64", self.dtype)
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise InputError("run.device", "cpu or cuda[:N]", self.device)


@dataclass
class Scene:
    box: Box = field(default_factory=Box)
    boundaries: Boundaries = field(default_factory=Boundaries)
    fluid: Fluid = field(default_factory=Fluid)
    rods: Rods = field(default_factory=Rods)
    observables: Observables = field(default_factory=Observables)
    run: Run = field(default_factory=Run)

    def validate(self) -> "Scene":
        self.box.validate()
        self.fluid.validate()
        self.boundaries.validate(self.box)
        self.rods.validate(self.box)
        if self.rods.enabled and self.boundaries.lees_edwards.shear_rate != 0.0:
            raise InputError("boundaries.lees_edwards", "off when rods are present (not supported yet)",
                             self.boundaries.lees_edwards.shear_rate)
        self.observables.validate()
        self.run.validate()
        if self.run.target_error is not None:
            self.run.target_error.validate(self.run, self)
        if self.observables.flow_field is not None and not self.rods.enabled:
            raise InputError("observables.flow_field", "used only with rods.enabled = true", self.observables.flow_field)
        if self.observables.collision_rate and self.fluid.rule != "extended":
            raise InputError("observables.collision_rate", "used only with fluid.rule = extended", self.fluid.rule)
        f = self.fluid
        thermal = math.sqrt(f.kT / f.mass)
        if f.dt * thermal > MAX_THERMAL_PATH:
            raise InputError("fluid.dt", f"at most {MAX_THERMAL_PATH / thermal:g} (a thermal particle would cross more "
                             f"than {MAX_THERMAL_PATH:g} cells per step; measured stable up to dt sqrt(kT/m) = 1, "
                             f"docs/stability.md)", f.dt)
        rate = abs(self.boundaries.lees_edwards.shear_rate)
        if rate > MAX_SHEAR_RATE * thermal:
            raise InputError("boundaries.lees_edwards.shear_rate", f"at most {MAX_SHEAR_RATE * thermal:g} in magnitude "
                             f"(the shear velocity across one cell would exceed {MAX_SHEAR_RATE:g} x the thermal "
                             f"speed; validation runs use 0.00625)", self.boundaries.lees_edwards.shear_rate)
        kick = math.sqrt(sum(float(g) ** 2 for g in self.boundaries.body_force.g)) * f.dt
        if self.boundaries.body_force.kind != "none" and kick > MAX_BODY_KICK * thermal:
            raise InputError("boundaries.body_force.g", f"at most {MAX_BODY_KICK * thermal / f.dt:g} in magnitude at "
                             f"dt = {f.dt:g} (the kick per step g dt would exceed {MAX_BODY_KICK:g} x the thermal "
                             f"speed and heat the fluid faster than a collision thermalises it; the validation "
                             f"flows use g dt < 10^-3)", self.boundaries.body_force.g)
        if self.rods.enabled:
            Lx, Ly, Lz = self.box.cells
            filled = self.n_rods * self.rods.shape().volume / float(Lx * Ly * Lz)
            if filled >= 1.0 or (self.n_particles < 1 and filled > 0.5):
                field, value = ("rods.count", self.rods.count) if self.rods.count else ("rods.phi", self.rods.phi)
                raise InputError(field, f"small enough to leave room for the fluid ({self.n_rods} rods fill "
                                        f"{filled:.0%} of the box volume)", value)
        if self.n_particles < 1:
            raise InputError("fluid.n0", f"large enough for at least one fluid particle in the box "
                             f"(n0 = {f.n0:g} in {self.box.cells} cells gives none)", f.n0)
        return self

    def sort_interval(self) -> int:
        """Steps between two reorderings of the particles by cell (0 = never). run.sort_every = auto:
        every SORT_TRAVEL / (dt sqrt(kT/m)) steps, the time in which a particle at the thermal speed
        crosses SORT_TRAVEL cells: the cache locality of a sorted fluid decays with the distance
        the particles travel, not with the number of steps (20 steps at dt = 0.1, 400 at the
        extended rule's dt = 0.005). One reordering costs about two steps at L = 64 (the sort of
        the cell indices and six row gathers; torch profiler)."""
        if self.run.sort_every != "auto":
            return self.run.sort_every
        f = self.fluid
        return max(1, round(SORT_TRAVEL / (f.dt * math.sqrt(f.kT / f.mass))))

    # ---- construction ----
    @classmethod
    def from_dict(cls, d: dict) -> "Scene":
        if not isinstance(d, dict):
            raise InputError("scene", "a mapping with keys box, boundaries, fluid, observables, run", type(d).__name__)
        return _build(cls, d, "").validate()

    @classmethod
    def from_yaml(cls, path) -> "Scene":
        """A scene file: UTF-8 YAML with a mapping at the top. Empty or comment-only files,
        duplicate keys, syntax errors and unreadable files are refused with one line."""
        return cls.from_dict(read_scene_file(path))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def n_particles(self) -> int:
        """Fluid particles: density n0 in the box volume outside the rods."""
        Lx, Ly, Lz = self.box.cells
        V = float(Lx * Ly * Lz)
        if self.rods.enabled:
            V -= self.n_rods * self.rods.shape().volume
        return int(round(self.fluid.n0 * V))

    @property
    def n_rods(self) -> int:
        """Rods in the box: rods.count, or the count that gives the area fraction rods.phi."""
        r = self.rods
        if not r.enabled:
            return 0
        if r.count:
            return r.count
        Lx, Ly, _ = self.box.cells
        return int(round(r.phi * Lx * Ly / r.shape().midplane_area))


def read_scene_file(path) -> dict:
    """The mapping of a scene YAML file; InputError (one line, naming the file) for anything else."""
    import yaml
    path = str(path)
    if os.path.isdir(path):
        raise InputError(path, "a scene file, not a directory")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise InputError(path, f"a readable scene file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"a UTF-8 text file (byte {exc.start} is not UTF-8: binary or UTF-16?)") from None
    if "\x00" in text:
        raise InputError(path, "a text file (it holds NUL bytes)")
    try:
        data = yaml.load(text, Loader=_unique_key_loader())
    except _DuplicateKey as exc:
        raise InputError(path, f"free of duplicate keys ({exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(path, f"valid YAML ({problem}{where})") from None
    if data is None:
        raise InputError(path, "a scene (the file is empty or holds only comments; "
                               "write at least one section, e.g. `box: {cells: [16, 16, 16]}`)")
    if not isinstance(data, dict):
        raise InputError(path, "a mapping with keys box, boundaries, fluid, rods, observables, run", type(data).__name__)
    return data


class _DuplicateKey(Exception):
    pass


@functools.lru_cache(maxsize=None)
def _unique_key_loader():
    """A safe YAML loader that refuses a key given twice in one mapping."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def construct_mapping(loader, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node, deep=deep)
            if key in seen:
                raise _DuplicateKey(f"key {key!r} twice, line {key_node.start_mark.line + 1}")
            seen.add(key)
        return yaml.SafeLoader.construct_mapping(loader, node, deep)
    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    return Loader


_finite = finite_number


def _build(cls, d: Any, prefix: str):
    """Build dataclass `cls` from dict `d`, rejecting unknown keys by name."""
    if isinstance(d, cls):
        return d
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise InputError(prefix or cls.__name__.lower(), "a mapping", d)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, val in d.items():
        name = f"{prefix}.{key}" if prefix else key
        if cls is Fluid and key == "rule_keys":
            if not isinstance(val, dict):
                raise InputError(name, "a mapping of the keys of rules registered from outside", val)
            kwargs.setdefault("rule_keys", {}).update(val)
            continue
        if cls is Fluid and key not in fields and key in rules.own_keys():
            kwargs.setdefault("rule_keys", {})[key] = val       # a key of a rule from outside
            continue
        if key not in fields:
            known = list(fields) + (sorted(k for k in rules.own_keys() if k not in fields) if cls is Fluid else [])
            raise InputError(name, "a known key: one of " + ", ".join(k for k in known if k != "rule_keys"),
                             "unknown key")
        ftype = fields[key].default_factory if fields[key].default_factory is not dataclasses.MISSING else None
        if ftype is not None and dataclasses.is_dataclass(ftype):
            if isinstance(val, bool) and "enabled" in {g.name for g in dataclasses.fields(ftype)}:
                kwargs[key] = ftype(enabled=val)       # shorthand `walls: true`
            else:
                kwargs[key] = _build(ftype, val, name)
        elif key == "profiles":
            if not isinstance(val, list):
                raise InputError(name, "a list of {quantity, axis, bins} mappings", val)
            kwargs[key] = val
        elif key in ("cells", "g", "position", "axis", "flow_field"):
            kwargs[key] = val
        elif key == "target_error":
            kwargs[key] = None if val is None else _build(TargetError, val, name)
        else:
            kwargs[key] = _coerce(fields[key], val, name)
    return cls(**kwargs)


def _coerce(f, val, name):
    default = f.default
    if isinstance(default, bool):
        if not isinstance(val, bool):
            raise InputError(name, "true or false", val)
        return val
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not float(val).is_integer():
            raise InputError(name, "an integer", val)
        return int(val)
    if isinstance(default, float):
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise InputError(name, "a number", val)
        return float(val)
    if f.metadata.get("auto_or_bool"):
        if val == "auto" or isinstance(val, bool):
            return val
        raise InputError(name, "true, false or auto", val)
    if f.metadata.get("auto_or_int"):
        if val == "auto":
            return val
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not float(val).is_integer():
            raise InputError(name, "auto or an integer >= 0", val)
        return int(val)                       # the range: Run.validate
    if isinstance(default, str):
        if not isinstance(val, str):
            raise InputError(name, "a string", val)
        return val
    return val
