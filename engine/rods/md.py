"""All MD substeps of one MPCD step as one fixed-shape function (fused with torch.compile).

The reference integrator (`engine.rods.rigid_body.RigidRodIntegrator` with `engine.rods.steric.RodWCA`)
runs each substep as ~60 small torch operations with data-dependent shapes (the pairs within
the cut-off are selected by `nonzero`), so a step of 10 substeps costs ~6 ms on a CPU core for
530 spheres, almost all of it per-operation overhead, and would be launch-bound on a GPU.

`FusedRodMD` integrates the same equations with the same formulas:
- kick-drift(exact free rotation)-kick, eqs. (3.20)-(3.23), thesis L3410-L3452
  (`rigid_body.rotate_about`);
- WCA between spheres of different rods, eq. (3.17), thesis L3290 (`steric.wca_energy_force`),
  and the wall term of `steric`; forces and torques eq. (3.18);
- the midplane constraint (`rigid_body.MidplaneConstraint`) and the one-body forces
  (`engine.rods.forces`: the harmonic confinement `rigid_body.MidplaneHarmonic`, fields a scene adds).
What differs is the shape of the work: the candidate pairs (all pairs of a small system, or
the Verlet list of `steric.RodWCA` padded to a fixed capacity) are evaluated with masks
instead of `nonzero`, per-rod sums are reshapes of the sphere sums, and one substep
(`md_substep`) is one function that `torch.compile` turns into a few loops (`run.compile`); the
K substeps are a Python loop eagerly and a `while_loop` compiled, so the compilation does not grow
with K.

The Verlet list (candidates within 2R + skin) stays valid while no sphere moved more than
skin/2 since it was built. The fused step tracks the largest displacement over its substeps;
a step that would exceed skin/2 is undone and redone with a list rebuilt at its start, so the
forces equal the reference ones (tests/rods/test_rod_md.py).
"""
from __future__ import annotations

import math

import torch

from engine.rods.rigid_body import MidplaneConstraint, rotate_about
from engine.rods.steric import (BRUTE_FORCE_SPHERES, _ACC, _all_pairs, _cell_list_pairs, _check_box, _periodic_flags, _spheres, wca_energy_force)
from engine.rods.geometry import min_image_row
from engine.core.operation import Operation

PAIR_BLOCK = 512         # the padded pair list grows in blocks (few distinct compiled shapes)


def wca_forces_masked(pos, axis, spheres, i, j, valid, epsilon: float, radius: float, box, periodic,
                      walls: bool, x_ref):
    """WCA forces and torques on the rods (R, 3) in the accumulation dtype, energy, the smallest
    squared distance of an interacting pair, and the largest squared sphere displacement from
    `x_ref`. Pairs (i, j) with `valid` false are padding; spheres = (rod, offset) of every
    sphere (S,) (`sphere_table`). The pair terms work on one 1-D row per vector component (sphere
    centres, separations, forces), gathered through the sphere table: compiled, (P, 3) tensors
    became 3-wide masked vector loops, and centres computed as an (R, n) reshape an integer
    modulo per gathered value (measured, see FusedRodMD)."""
    nrod = pos.shape[0]
    nsph = spheres[1].shape[0] // max(nrod, 1)
    rc = 2.0 * radius
    sigma = rc / 2.0 ** (1.0 / 6.0)                         # σ = 2R/2^{1/6}, thesis L3305
    x = _sphere_rows(pos, axis, spheres)
    d = [x[k].index_select(0, i) - x[k].index_select(0, j) for k in range(3)]
    d = [min_image_row(d[k], float(box[k]), periodic[k]) for k in range(3)]
    r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    m = valid & (r2 < rc * rc)
    r2s = torch.where(m, r2, torch.full_like(r2, rc * rc))
    v, f = wca_energy_force(r2s, epsilon, sigma)
    v = torch.where(m, v, torch.zeros_like(v))
    f = torch.where(m, f, torch.zeros_like(f))
    # force on sphere i from j: f (x_i - x_j), eq. (3.17); -that on j
    # the i and j sums in separate buffers: no scatter waits for another, so the compiled step
    # evaluates every pair once (one loop) instead of once per dependent scatter (four loops)
    fs = [torch.zeros_like(x[k]).index_add(0, i, f * d[k]) - torch.zeros_like(x[k]).index_add(0, j, f * d[k])
          for k in range(3)]
    energy = v.sum()
    r2min = torch.where(m, r2, torch.full_like(r2, float("inf"))).min() if r2.numel() else \
        torch.tensor(float("inf"), dtype=_ACC, device=pos.device)
    if walls:
        Lz = float(box[2])
        sw = radius / 2.0 ** (1.0 / 6.0)                 # wall contact (cut-off) at h = R
        fz = torch.zeros_like(x[2])
        for h, sign in ((x[2], 1.0), (Lz - x[2], -1.0)):
            mw = h < radius
            hs = torch.where(mw, h, torch.full_like(h, radius))
            vw, fw = wca_energy_force(hs * hs, epsilon, sw)
            energy = energy + torch.where(mw, vw, torch.zeros_like(vw)).sum()
            fz = fz + torch.where(mw, sign * fw * hs, torch.zeros_like(fw))
        fs[2] = fs[2] + fz
    force = torch.stack([fk.view(nrod, nsph).sum(1) for fk in fs], 1)
    # eq. (3.18): torque = sum_c (s_c e) x f_c = e x sum_c s_c f_c
    moment = torch.stack([(fk * spheres[1]).view(nrod, nsph).sum(1) for fk in fs], 1)
    torque = torch.linalg.cross(axis.to(_ACC), moment, dim=-1)
    return force, torque, energy, r2min, _max_displacement2(x, x_ref, box, periodic)


def _max_displacement2(x, x_ref, box, periodic):
    """Largest squared displacement (minimum image) of the sphere centres x (3 rows of S) from
    x_ref (S, 3)."""
    if x[0].shape[0] == 0:
        return torch.zeros((), dtype=_ACC, device=x[0].device)
    d2 = None
    for k in range(3):
        dk = min_image_row(x[k] - x_ref[:, k], float(box[k]), periodic[k])
        d2 = dk * dk if d2 is None else d2 + dk * dk
    return d2.max()


def sphere_table(nrod: int, offsets):
    """The rod (S,) and axial offset s_c (S,) of every sphere, S = nrod n: sphere c of rod r at
    r n + c, as steric._spheres."""
    n = offsets.shape[0]
    return (torch.arange(nrod, device=offsets.device).repeat_interleave(n), offsets.repeat(nrod))


def _sphere_rows(pos, axis, spheres):
    """Sphere centres x = r + s_c e (eq. (3.18)) of all rods as 3 rows of S in the accumulation
    dtype (spheres: `sphere_table`)."""
    rod, off = spheres
    return [pos[:, k].to(_ACC).index_select(0, rod) + off * axis[:, k].to(_ACC).index_select(0, rod)
            for k in range(3)]


def sphere_displacement2(pos, axis, spheres, x_ref, box, periodic):
    """Largest squared displacement of the rods' sphere centres from x_ref (the Verlet list's
    reference), one fixed-shape function (compiled with the run: 15 small eager operations cost
    0.4 ms per step, measured)."""
    return _max_displacement2(_sphere_rows(pos, axis, spheres), x_ref, box, periodic)


def md_substep(pos, axis, P, L, F, T, spheres, i, j, valid, x_ref, h: float, mass: float, I_perp: float,
               epsilon: float, radius: float, box, periodic, walls: bool, constraint: bool, forces):
    """One kick-drift-kick substep of length h (eqs. (3.20)-(3.23)); F, T: forces at its start.
    Returns the new (pos, axis, P, L, F, T), the energy, the smallest pair distance² and the
    largest sphere displacement² from x_ref."""
    dtype = pos.dtype
    keep_xy = torch.tensor([1.0, 1.0, 0.0], dtype=dtype, device=pos.device)    # constraint masks
    keep_z = torch.tensor([0.0, 0.0, 1.0], dtype=dtype, device=pos.device)
    P = P + 0.5 * h * F                                                  # eq. (3.20)
    L = L + 0.5 * h * T
    pos = pos + (h / mass) * P                                           # eq. (3.21)
    ang = L.norm(dim=-1) * (h / I_perp)                                  # eq. (3.22)
    e = rotate_about(axis, L, ang)
    axis = e / e.norm(dim=-1, keepdim=True)
    f, t, energy, r2min, d2 = wca_forces_masked(pos, axis, spheres, i, j, valid, epsilon, radius, box,
                                                periodic, walls, x_ref)
    F, T = f.to(dtype), t.to(dtype)
    for force in forces:                    # one-body forces (engine.rods.forces)
        fh, th, eh = force(pos, axis)
        F, T, energy = F + fh, T + th, energy + eh.to(_ACC)
    if constraint:                          # MidplaneConstraint.project_forces
        F, T = F * keep_xy, T * keep_z
    P = P + 0.5 * h * F                                                  # eq. (3.23)
    L = L + 0.5 * h * T
    if constraint:                          # MidplaneConstraint.apply
        P, L = P * keep_xy, L * keep_z
        axis = axis * keep_xy
        axis = axis / axis.norm(dim=-1, keepdim=True)
    return pos, axis, P, L, F, T, energy, r2min, d2


def md_substeps(pos, axis, P, L, F, T, spheres, i, j, valid, x_ref, K: int, h: float, mass: float,
                I_perp: float, epsilon: float, radius: float, box, periodic, walls: bool, constraint: bool,
                forces):
    """K substeps (`md_substep`) as a Python loop: the eager form. Returns the new (pos, axis,
    P, L, F, T), the last energy and smallest pair distance², and the largest sphere
    displacement² from x_ref over the substeps."""
    disp2 = energy = r2min = torch.zeros((), dtype=_ACC, device=pos.device)
    for _ in range(K):
        pos, axis, P, L, F, T, energy, r2min, d2 = md_substep(
            pos, axis, P, L, F, T, spheres, i, j, valid, x_ref, h, mass, I_perp, epsilon, radius, box,
            periodic, walls, constraint, forces)
        disp2 = torch.maximum(disp2, d2)
    return pos, axis, P, L, F, T, energy, r2min, disp2


def md_substeps_loop(pos, axis, P, L, F, T, spheres, i, j, valid, x_ref, K: int, h: float, mass: float,
                     I_perp: float, epsilon: float, radius: float, box, periodic, walls: bool, constraint: bool,
                     forces):
    """`md_substeps` as a while_loop, the compiled form: torch.compile builds the substep once
    instead of unrolling K copies of it (60 rods, K = 10, one AVX2 core: 32 s of compilation
    against 240 s, 3.1 against 3.0 ms per step; benchmarks/results/md_loop_epyc.md)."""
    from torch._higher_order_ops.while_loop import while_loop
    z = torch.zeros((), dtype=_ACC, device=pos.device)
    k_end = torch.full((), K, dtype=torch.int64, device=pos.device)

    def cond(k, *_):
        return k < k_end

    def body(k, pos, axis, P, L, F, T, energy, r2min, disp2):
        pos, axis, P, L, F, T, energy, r2min, d2 = md_substep(
            pos, axis, P, L, F, T, spheres, i, j, valid, x_ref, h, mass, I_perp, epsilon, radius, box,
            periodic, walls, constraint, forces)
        return k + 1, pos, axis, P, L, F, T, energy, r2min, torch.maximum(disp2, d2)

    out = while_loop(cond, body, (torch.zeros((), dtype=torch.int64, device=pos.device),
                                  pos, axis, P, L, F, T, z.clone(), z.clone(), z.clone()))
    return tuple(out[1:])


def native_for(scene) -> bool:
    """Whether a scene's MD substeps run in C (engine/native/rod_md.c): a CPU run with the native
    library (engine.native.runs_for), rods that interact (FusedRodMD: more than one rod, or slit
    walls) and no one-body force (engine.rods.forces: torch callables of every substep, the
    harmonic confinement among them)."""
    from engine import native
    from engine.rods import forces as rod_forces
    interacting = scene.rods.count != 1 or scene.boundaries.walls.enabled
    return native.runs_for(scene) and interacting and not rod_forces.for_scene(scene)


class FusedRodMD:
    """One MPCD step of rigid-rod MD (K substeps) with WCA steric forces, slit walls and the
    midplane constraint and the one-body `forces` (engine.rods.forces: the harmonic confinement,
    fields a scene adds), as one fixed-shape function; `compiled`: through torch.compile.
    Drop-in for `RigidRodIntegrator(dt, K, forces=[RodWCA, *forces], constraint)`."""

    SKIN = 0.5          # Verlet skin in units of R (as steric.RodWCA)

    def __init__(self, shape, epsilon, box, dt, substeps, walls=False, constraint=None, forces=(),
                 compiled=False, native_ok=None):
        _check_box(box, shape, walls)
        self.shape, self.epsilon, self.box = shape, float(epsilon), tuple(float(b) for b in box)
        self.walls, self.dt, self.substeps = bool(walls), float(dt), int(substeps)
        self.constraint = constraint if constraint is not None else None
        if self.constraint is not None and not isinstance(self.constraint, MidplaneConstraint):
            raise TypeError("constraint must be a MidplaneConstraint or None")
        self.forces = tuple(forces)
        if not all(callable(f) for f in self.forces):
            raise TypeError("forces must be callables f(positions, axes) -> (force, torque, energy)")
        self.periodic = _periodic_flags(box, walls)
        self.skin = self.SKIN * shape.radius
        self._pairs = None       # (i, j, valid), padded
        self._offsets = None
        self._x_ref = None
        self._last = (None, 0.0)     # positions after the last step, its largest sphere displacement²
        self.builds = 0          # Verlet-list builds
        self.redone = 0          # steps redone after the list went stale inside them
        self.last_min_pair_distance = float("inf")
        # compiled: static shapes except the padded pair list (marked dynamic in _build); with
        # dynamic=True inductor 2.13 fails on the while_loop (DataDependentOutputException). The
        # C++ wrapper runs the loop without Python: 3.1 against 3.7 ms per step (benchmarks/bench_md_loop.py)
        self._compiled = bool(compiled)
        self._fn = None          # the torch substeps, made at their first use (a C run never compiles them)
        # the substeps in C on CPUs (engine/native/rod_md.c) where no one-body force is given (a
        # force is a torch callable of every substep); None: wherever the state allows
        # (engine.native.md_takes), False: the torch substeps always
        self.native_ok = (not self.forces) if native_ok is None else bool(native_ok) and not self.forces
        self._work = None
        self._n_pairs = 0
        from engine.core.compiled_kernel import CompiledKernel
        self._disp = CompiledKernel(sphere_displacement2) if compiled else sphere_displacement2

    @property
    def md_dt(self):
        return self.dt / self.substeps

    def _build(self, pos, axis):
        x, _, rod_id = _spheres(pos, axis, self.shape)
        S = x.shape[0]
        if S <= BRUTE_FORCE_SPHERES:
            i, j = _all_pairs(x, rod_id, pos.shape[0])
        else:
            i, j = _cell_list_pairs(x, rod_id, self.box, self.periodic, 2.0 * self.shape.radius + self.skin)
            order = torch.argsort(i * S + j)          # canonical order (bit-identical resumes)
            i, j = i.index_select(0, order), j.index_select(0, order)
        n = i.numel()
        cap = max(PAIR_BLOCK, PAIR_BLOCK * math.ceil(n / PAIR_BLOCK))
        pad = cap - n
        valid = torch.zeros(cap, dtype=torch.bool, device=pos.device)
        valid[:n] = True
        z = torch.zeros(pad, dtype=i.dtype, device=i.device)
        # padding pairs point at two spheres of the same rod (masked out; never interacting)
        self._pairs = (torch.cat((i, z)), torch.cat((j, z + min(1, S - 1))), valid)
        self._n_pairs = n
        if self._compiled:
            for t in self._pairs:
                torch._dynamo.mark_dynamic(t, 0)
        self._x_ref = x.clone()
        self._brute = S <= BRUTE_FORCE_SPHERES
        self.builds += 1

    def _stale(self, pos, axis) -> bool:
        if self._pairs is None or self._x_ref.shape[0] != pos.shape[0] * self._nsph():
            return True
        if self._brute:
            return False
        if pos is self._last[0]:
            # the rods are where the last step left them (the fluid's impulses change momenta
            # only, the periodic wrap moves by whole periods, the constraint renormalises the
            # axes): its largest displacement over the substeps stands for the present one,
            # without another pass over the spheres. A step that the estimate lets run on a list
            # gone stale is still caught by its own displacement check and redone (`step`).
            d2 = self._last[1]
        else:
            d2 = float(self._disp(pos, axis, self._spheres_on(pos), self._x_ref, self.box, self.periodic))
        return d2 > (0.25 * self.skin) ** 2

    def _nsph(self):
        return self.shape.interaction_offsets().shape[0] if self._offsets is None else self._offsets.shape[0]

    def _spheres_on(self, pos):
        """The sphere table (`sphere_table`) in the accumulation dtype, built once per device and
        rod count (not per step)."""
        if self._offsets is None or self._offsets.device != pos.device or \
                self._spheres[0].shape[0] != pos.shape[0] * self._offsets.shape[0]:
            self._offsets = self.shape.interaction_offsets(_ACC, pos.device)
            self._spheres = sphere_table(pos.shape[0], self._offsets)
        return self._spheres

    def step(self, state):
        """Advance `state` (engine.rods.rigid_body.RodState) by one MPCD step dt."""
        if state.position.shape[0] == 0:
            return state
        if self.constraint is not None:
            self.constraint.apply(state)        # momenta handed over by the fluid, paper II L8100
        if self._stale(state.position, state.axis):
            self._build(state.position, state.axis)
        initial = state.force is None          # forces at the start are computed from the list
        out = self._run(state)
        if not self._brute and float(out[8]) > (0.5 * self.skin) ** 2:
            # a sphere left the list's range inside this step: redo it with a fresh list
            self.redone += 1
            self._build(state.position, state.axis)
            if initial:
                state.force = None             # they came from the stale list
            out = self._run(state)
            if float(out[8]) > (0.5 * self.skin) ** 2:
                from engine.core.errors import SimulationError
                raise SimulationError(f"a rod sphere moved more than {0.5 * self.skin:.3g} a0 in one step "
                                      f"(rods far too fast for dt = {self.dt:g})")
        state.position, state.axis, state.momentum, state.angular_momentum = out[0], out[1], out[2], out[3]
        self._last = (out[0], float(out[8]))
        state.force, state.torque, state.potential = out[4], out[5], out[6].to(state.position.dtype)
        self.last_min_pair_distance = float(out[7].sqrt())
        return state

    def _initial_forces(self, state):
        f, t, e, _, _ = wca_forces_masked(state.position, state.axis, self._spheres_on(state.position), *self._pairs, self.epsilon,
                                          self.shape.radius, self.box, self.periodic, self.walls, self._x_ref)
        F, T = f.to(state.position.dtype), t.to(state.position.dtype)
        for force in self.forces:
            fh, th, eh = force(state.position, state.axis)
            F, T, e = F + fh, T + th, e + eh.to(_ACC)
        if self.constraint is not None:
            F, T = self.constraint.project_forces(F, T)
        state.force, state.torque, state.potential = F, T, e.to(state.position.dtype)

    def runs_native(self, state) -> bool:
        from engine import native
        return self.native_ok and native.md_takes(state)

    def _run(self, state):
        if state.force is None:
            self._initial_forces(state)
        if self.runs_native(state):
            return self._run_native(state)
        if self._fn is None:
            self._fn = torch.compile(md_substeps_loop, dynamic=False, options={"cpp_wrapper": True}) \
                if self._compiled else md_substeps
        return self._fn(state.position, state.axis, state.momentum, state.angular_momentum, state.force,
                        state.torque, self._spheres_on(state.position), *self._pairs, self._x_ref, self.substeps, self.md_dt,
                        float(state.mass), float(state.I_perp), self.epsilon, self.shape.radius, self.box,
                        self.periodic, self.walls, self.constraint is not None, self.forces)

    def _run_native(self, state):
        """The K substeps in C (engine.native.rod_md) on a copy of the state (a step may be redone
        from its start), returned as the torch substeps return them."""
        from engine import native
        from engine.rods.rigid_body import RodState
        work = RodState(*(getattr(state, k).clone() for k in ("position", "axis", "momentum", "angular_momentum")),
                        state.mass, state.I_perp, state.I_par, state.force.clone(), state.torque.clone())
        n = self._n_pairs
        S = self._spheres_on(state.position)[1].shape[0]            # R n spheres (sets self._offsets)
        if self._work is None or self._work.numel() < 6 * S:
            self._work = torch.empty(6 * S, dtype=_ACC)
        e, r2, d2 = native.rod_md(work, self._offsets, self._pairs[0][:n], self._pairs[1][:n], self._x_ref,
                                  self.substeps, self.md_dt, self.epsilon, self.shape.radius, self.box,
                                  self.periodic, self.walls, self.constraint is not None, self._work)
        acc = {"dtype": _ACC, "device": state.position.device}
        return (work.position, work.axis, work.momentum, work.angular_momentum, work.force, work.torque,
                torch.tensor(e, **acc), torch.tensor(r2, **acc), torch.tensor(d2, **acc))


# ---------------------------------------------------------------- plan operations
class RodMD(Operation):
    """Fluid impulses of this step to the rods, then the MD substeps (thesis L3340-L3460)."""
    name = "rod_md"

    def what(self):
        sc = self.scene
        conf = {"none": "", "constraint": ", midplane constraint (paper II L8100)",
                "harmonic": ", harmonic midplane potential (paper 4 L9425)"}[sc.rods.confinement]
        extra = "".join(f" + {name}" for name in sc.rods.forces)
        return (f"{sc.rods.md_substeps(sc.fluid)} MD substeps: WCA eps = {sc.rods.epsilon:g} kBT"
                f"{' + walls' if sc.boundaries.walls.enabled else ''}{extra}, symplectic rigid-body integrator "
                f"eqs. (3.20)-(3.23){conf}")

    def how(self):
        return ("the substeps in C on the CPU (engine/native/rod_md.c), the torch substeps on a GPU"
                if native_for(self.scene) else "")

    def held(self):
        return {"rod state (12, R) float64": 12 * 8 * self.s.R}

    def __call__(self, sim):
        st = sim.rods
        sim.rod_coupling.hand_over()
        # The MD works on a few hundred spheres: on CPU its small ops are faster on one thread
        # (4.7 against 7.0 ms per step for 18 rods, 3 substeps, measured); no effect on CUDA.
        threads = torch.get_num_threads()
        if sim.device.type == "cpu" and threads > 1:
            torch.set_num_threads(1)
        try:
            sim.rod_integrator.step(st)
        finally:
            if torch.get_num_threads() != threads:
                torch.set_num_threads(threads)
        for i in range(3):
            if sim.rod_periodic[i]:
                st.position[:, i] = torch.remainder(st.position[:, i], sim.rod_box[i])
