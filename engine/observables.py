"""Observables of the fluid, sampled every `every` steps after equilibration.

Each observer is created only when the scene asks for it (so unrequested observables cost
nothing) and keeps a time series; `summary()` gives mean and block-averaging error.
Units a0 = m0 = kBT = 1 unless the scene says otherwise; V = number of cells.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from engine.stats import block_error
from engine.core.operation import Operation
from engine.rods.geometry import min_image_rows
from engine.core.kernel_registry import kernel


class Observer:
    name = "observer"
    every = None                  # sampling interval; None: observables.every
    needs_pre_collision = False   # wants the velocities just before the collision
    columns: tuple = ()

    def __init__(self):
        self.steps: list[int] = []
        self.values: list = []

    def record(self, step, value):
        self.steps.append(step)
        self.values.append(value)

    def series(self) -> np.ndarray:
        return np.asarray(self.values, dtype=np.float64)

    def summary(self) -> dict:
        a = self.series()
        out = {}
        if a.size == 0:
            return out
        if a.ndim == 1:
            a = a[:, None]
        cols = self.columns or tuple(f"{self.name}_{i}" for i in range(a.shape[1]))
        for i, c in enumerate(cols):
            m, e = block_error(a[:, i])
            out[c] = m
            out[c + "_err"] = e
        return out

    def state(self):
        return {"steps": list(self.steps), "values": [np.asarray(v).tolist() for v in self.values]}

    def load_state(self, st):
        self.steps = list(st["steps"])
        self.values = [np.asarray(v) for v in st["values"]]

    def buffer_bytes(self, M, C, itemsize) -> dict:
        return {}

    def sample_bytes(self, samples: int, scene) -> dict:
        """The samples the run keeps in memory until it ends (a list of Python floats per
        sample: 32 bytes a value)."""
        if not self.columns or samples <= 0:
            return {}
        return {f"{self.name} samples in memory ({samples} x {len(self.columns)})": 32 * samples * len(self.columns)}


class Temperature(Observer):
    """kBT from velocities relative to the cell mean: m sum|v - u_xi|^2 / (3 sum(n_xi - 1)),
    valid under flow (shear, Poiseuille) too; plus the global value relative to the total mean."""
    name = "temperature"
    columns = ("kT_cell", "kT_global")

    def measure(self, sim, pre=None):
        v = sim.v_fluid
        b = sim.bins
        N = v.shape[1]
        cell = b.cell[:N]
        phys = b.grid.physical_mask(v.device)
        cnt = b.grid.fold(torch.bincount(cell, minlength=b.n_cells)).to(torch.float64)
        sv = b.grid.fold(torch.zeros(3, b.n_cells, dtype=torch.float64, device=v.device)
                         .index_add_(1, cell, v.double()))
        s2 = (v.double() ** 2).sum()
        e_rel = s2 - ((sv * sv).sum(0) / cnt.clamp(min=1))[phys].sum()
        dof = (cnt - 1).clamp(min=0)[phys].sum()
        m = sim.scene.fluid.mass
        vm = v.mean(1, keepdim=True)
        kT_glob = m * ((v - vm) ** 2).sum() / (3 * (N - 1))
        return [float(m * e_rel / (3 * dof)), float(kT_glob)]

    def buffer_bytes(self, M, C, itemsize):
        return {"temperature cell sums (4, C)": 4 * C * itemsize}


class Momentum(Observer):
    """Total momentum m sum v of the fluid (3 components)."""
    name = "momentum"
    columns = ("px", "py", "pz")

    def measure(self, sim, pre=None):
        return (sim.v_fluid.double().sum(1) * sim.scene.fluid.mass).tolist()


class Pressure(Observer):
    """P = P_kin + P_coll. Kinetic: m sum v^2 / (3V). Collisional: momentum transferred across a
    plane during the collision, eq. (11) of paper I (thesis L6232), averaged over plane positions
    y0 in each cell and over the three orientations: P_coll = m sum_i dv_i . r_i / (3 V dt),
    r_i the position inside the cell (sum_i dv_i = 0 per cell makes the origin irrelevant)."""
    name = "pressure"
    needs_pre_collision = True
    columns = ("P", "P_kin", "P_coll")

    def measure(self, sim, pre):
        N = sim.n_fluid
        v = sim.v_all[:, :N]
        dv = v - pre[:, :N]
        r = sim.bins.r[:, :N]
        f = sim.scene.fluid
        V = sim.volume
        p_coll = f.mass * float((dv * r).sum()) / (3 * V * f.dt)
        vm = v.mean(1, keepdim=True)
        p_kin = f.mass * float(((v - vm) ** 2).sum()) / (3 * V)
        return [p_kin + p_coll, p_kin, p_coll]

    def buffer_bytes(self, M, C, itemsize):
        return {"pre-collision velocities (3, M)": 3 * M * itemsize}


class ShearStress(Observer):
    """Shear stress sigma_xy under Lees-Edwards shear (flow x, gradient y).
    Kinetic (streaming) part, eq. (34) paper I (thesis L6751): (m/V) sum (rate dt/2 v_y^2 - dv_x v_y)
    with dv_x = v_x - rate (y - Ly/2), taken after the collision (= before streaming).
    Collisional part, eq. (24) (thesis L6445): momentum x carried down across planes y = y0 in the
    collision, -(m/(V dt)) sum_i dv_x,i r_y,i. eta = sigma / rate."""
    name = "shear_stress"
    needs_pre_collision = True
    columns = ("sigma_kin", "sigma_coll", "sigma")

    def measure(self, sim, pre):
        N = sim.n_fluid
        f = sim.scene.fluid
        V = sim.volume
        rate = sim.scene.boundaries.lees_edwards.shear_rate
        v = sim.v_all[:, :N]
        dvx = v[0] - pre[0, :N]
        s_coll = -f.mass * float((dvx * sim.bins.r[1, :N]).sum()) / (V * f.dt)
        vx = v[0]
        Ly = sim.scene.box.cells[1]
        pec = vx - rate * (sim.x_fluid[1] - 0.5 * Ly)
        vy = v[1]
        s_kin = f.mass * float((0.5 * rate * f.dt * vy * vy - pec * vy).sum()) / V
        return [s_kin, s_coll, s_kin + s_coll]

    def buffer_bytes(self, M, C, itemsize):
        return {"pre-collision velocities (3, M)": 3 * M * itemsize}


class CollisionRate(Observer):
    """Extended rule: fraction of occupied cells that collided, <chi> (compare Gamma, eq. C6)."""
    name = "collision_rate"
    columns = ("chi",)

    def measure(self, sim, pre=None):
        chi = sim.last_chi
        occ = (sim.bins.counts > 1) & sim.bins.grid.physical_mask(chi.device)
        return [float(chi[occ].double().mean())]


class Profile(Observer):
    """Density or velocity component binned along an axis (fluid particles only)."""
    name = "profile"

    def __init__(self, spec, cells):
        super().__init__()
        self.spec = spec
        self.axis = "xyz".index(spec.axis)
        self.L = cells[self.axis]
        self.bins = spec.bins or self.L
        self.name = f"profile_{spec.quantity}_{spec.axis}"
        self.bin_volume = cells[0] * cells[1] * cells[2] / self.bins

    def measure(self, sim, pre=None):
        x = sim.x_fluid[self.axis]
        k = torch.floor(x * (self.bins / self.L)).to(torch.int64).clamp_(0, self.bins - 1)
        cnt = torch.bincount(k, minlength=self.bins).to(torch.float64)
        if self.spec.quantity == "density":
            return (cnt / self.bin_volume).cpu().numpy().copy()   # a compact copy: kept until the run ends
        comp = "xyz".index(self.spec.quantity[1])
        s = torch.zeros(self.bins, dtype=torch.float64, device=x.device).index_add_(0, k, sim.v_fluid[comp].double())
        return (s / cnt.clamp(min=1)).cpu().numpy().copy()

    def centres(self):
        return (np.arange(self.bins) + 0.5) * self.L / self.bins

    def summary(self):
        a = self.series()
        if a.size == 0:
            return {}
        m, e = block_error(a)
        return {self.name: np.asarray(m).tolist(), self.name + "_err": np.asarray(e).tolist()}

    def buffer_bytes(self, M, C, itemsize):
        return {f"{self.name} bin index (M)": 8 * M, f"{self.name} bin sums (2, bins) float64": 16 * self.bins}

    def sample_bytes(self, samples, scene):
        return {f"{self.name} samples in memory ({samples} x {self.bins}) float64": 8 * samples * self.bins}


class Field(Observer):
    """Time-averaged density and velocity per cell of the unshifted grid (Lx, Ly, Lz), fluid
    particles only. Kept as running sums (a time series of 3D fields would be large); the error
    is the standard error of the per-sample fields, assuming samples `every` steps apart are
    independent (state `every` accordingly)."""
    name = "field"

    def __init__(self, cells):
        super().__init__()
        self.cells = tuple(cells)
        self.n = 0
        self.sums = None

    def measure(self, sim, pre=None):
        x, v = sim.x_fluid, sim.v_fluid
        Lx, Ly, Lz = self.cells
        c = torch.floor(x).to(torch.int64)
        c[0].clamp_(0, Lx - 1)
        c[1].clamp_(0, Ly - 1)
        c[2].clamp_(0, Lz - 1)
        cell = c[0] + Lx * (c[1] + Ly * c[2])
        C = Lx * Ly * Lz
        acc = torch.zeros(4, C, dtype=torch.float64, device=x.device)
        acc[0].index_add_(0, cell, torch.ones_like(x[0], dtype=torch.float64))
        acc[1:].index_add_(1, cell, v.double())
        vel = acc[1:] / acc[0].clamp(min=1)
        sample = torch.cat((acc[0:1], vel), 0)
        if self.sums is None:
            self.sums = torch.zeros(2, 4, C, dtype=torch.float64, device=x.device)
        self.sums[0] += sample
        self.sums[1] += sample * sample
        self.n += 1
        return None

    def record(self, step, value):
        self.steps.append(step)

    def arrays(self):
        """density (Lz, Ly, Lx), velocity (3, Lz, Ly, Lx), and their standard errors."""
        Lx, Ly, Lz = self.cells
        m = (self.sums[0] / self.n).cpu().numpy()
        var = (self.sums[1] / self.n).cpu().numpy() - m * m
        err = np.sqrt(np.clip(var, 0, None) / max(self.n - 1, 1))
        shape = (Lz, Ly, Lx)
        return {"density": m[0].reshape(shape), "velocity": m[1:].reshape((3,) + shape),
                "density_err": err[0].reshape(shape), "velocity_err": err[1:].reshape((3,) + shape)}

    def summary(self):
        return {}

    def state(self):
        return {"steps": list(self.steps), "n": self.n,
                "sums": None if self.sums is None else self.sums.cpu()}

    def load_state(self, st):
        self.steps = list(st["steps"])
        self.n = st["n"]
        self.sums = st["sums"]

    def buffer_bytes(self, M, C, itemsize):
        Lx, Ly, Lz = self.cells
        return {"field sums (2, 4, Lx Ly Lz) float64": 2 * 4 * Lx * Ly * Lz * 8,
                "field cell index (N) int64": 8 * M}


class RodTrajectory(Observer):
    """Rod snapshots for the analysis: centre of mass, unit axis, COM velocity and angular
    velocity of every rod, written to /particles/rods/<name>/{step,time,value} (H5MD)."""
    name = "rod_trajectory"
    h5_group = "particles/rods"
    fields = ("position", "orientation", "velocity", "angular_velocity")

    def __init__(self, every):
        super().__init__()
        self.every = every

    def sample_bytes(self, samples, scene):
        n = scene.n_rods
        return {f"rod snapshots in memory ({samples} x 4 x {n} x 3) float64": samples * 4 * n * 3 * 8}

    def measure(self, sim, pre=None):
        st = sim.rods
        return torch.stack((st.position, st.axis, st.velocity, st.angular_velocity)).double().cpu().numpy().copy()

    def summary(self):
        return {}


class FlowField(Observer):
    """Flow field around rod 0 in its co-moving frame, accumulated over time (paper 1
    L4074-L4300, paper II L8125): bulk (`kind: bulk`) -- axisymmetric average of the radial
    velocity u_r(r, theta), theta from the rod axis e; slit (`kind: slit`) -- height average of
    the in-plane radial velocity u_rho(rho, phi), phi from e in the midplane. Lab-frame fluid
    velocities; grids of bin centres for analysis.BulkMultipoles / SlitMultipoles."""
    name = "flow_field"

    def __init__(self, spec, cells):
        super().__init__()
        self.kind = spec["kind"]
        Lx, Ly, Lz = cells
        self.r_max = float(spec.get("r_max") or (0.5 * min(Lx, Ly, Lz) if self.kind == "bulk" else 0.5 * min(Lx, Ly)))
        self.n_r = int(spec.get("bins_r", 40))
        self.n_a = int(spec.get("bins_angle", 36 if self.kind == "bulk" else 48))
        self.box = (float(Lx), float(Ly), float(Lz))
        self.sums = np.zeros((self.n_r, self.n_a))
        self.counts = np.zeros((self.n_r, self.n_a))
        self.n = 0
        self._dev_sums = self._dev_counts = None

    def buffer_bytes(self, M, C, itemsize):
        return {"flow-field sums and counts (4, bins) float64": 4 * 8 * (self.n_r * self.n_a + 1)}

    def measure(self, sim, pre=None):
        # one fused pass over the fluid (kernels.flow_field_bins), sums on the run's device
        st = sim.rods
        x, v = sim.x_fluid, sim.v_fluid
        if self._dev_sums is None or self._dev_sums.device != x.device:
            nb = self.n_r * self.n_a + 1
            self._dev_sums = torch.zeros(nb, dtype=torch.float64, device=x.device)
            self._dev_counts = torch.zeros(nb, dtype=torch.float64, device=x.device)
        pos = st.position[0].to(x.dtype).contiguous()
        e = st.axis[0].to(x.dtype).clone()
        if self.kind == "slit":
            e[2] = 0.0
            e = e / e.norm().clamp(min=1e-12)
        m = [1.0 if p else 0.0 for p in sim.rod_periodic]
        sim.ws.k.flow_field_bins(self._dev_sums, self._dev_counts, x[0], x[1], x[2], v[0], v[1], v[2], pos, e,
                                 *self.box, *m, self.r_max, self.n_r, self.n_a, self.kind == "slit")
        self.n += 1
        return None

    def _flush(self):
        """Move the device sums into the float64 host tables (before reading or saving)."""
        if self._dev_sums is not None:
            k = self.n_r * self.n_a
            self.sums += self._dev_sums[:k].view(self.n_r, self.n_a).cpu().numpy()
            self.counts += self._dev_counts[:k].view(self.n_r, self.n_a).cpu().numpy()
            self._dev_sums.zero_()
            self._dev_counts.zero_()

    def record(self, step, value):
        self.steps.append(step)

    def arrays(self):
        """radius (n_r,), angle (n_a,) bin centres, u (n_r, n_a) mean radial velocity (NaN where
        no fluid was seen, e.g. inside the rod), counts."""
        self._flush()
        r = (np.arange(self.n_r) + 0.5) * self.r_max / self.n_r
        a_max = math.pi if self.kind == "bulk" else 2 * math.pi
        a = (np.arange(self.n_a) + 0.5) * a_max / self.n_a
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(self.counts > 0, self.sums / np.maximum(self.counts, 1), np.nan)
        return {"radius": r, "angle": a, "u": u, "counts": self.counts.copy()}

    def summary(self):
        return {}

    def state(self):
        self._flush()
        return {"steps": list(self.steps), "n": self.n, "sums": self.sums.tolist(), "counts": self.counts.tolist()}

    def load_state(self, st):
        self.steps = list(st["steps"])
        self.n = st["n"]
        self.sums = np.asarray(st["sums"])
        self.counts = np.asarray(st["counts"])
        self._dev_sums = self._dev_counts = None


def make_observers(scene):
    o = scene.observables
    obs = []
    if o.temperature:
        obs.append(Temperature())
    if o.momentum:
        obs.append(Momentum())
    if o.pressure:
        obs.append(Pressure())
    if o.shear_stress:
        obs.append(ShearStress())
    if o.collision_rate:
        obs.append(CollisionRate())
    for p in o.profiles:
        obs.append(Profile(p, scene.box.cells))
    if o.fields:
        obs.append(Field(scene.box.cells))
    if scene.rods.enabled:
        obs.append(RodTrajectory(scene.rods.trajectory_every or o.every))
        if o.flow_field:
            obs.append(FlowField(o.flow_field, scene.box.cells))
    return obs


# ---------------------------------------------------------------- plan operations
class RecordPreCollision(Operation):
    """Keep the velocities before the collision, which the collisional momentum flux of the
    shear-stress observable needs (Lees-Edwards; paper I eq. (24)). Buffer: (3, N+G)."""
    name = "record_pre_collision"

    def what(self):
        return "velocities before the collision for the collisional momentum flux"

    def held(self):
        return {"pre-collision velocities (3, N+G)": 3 * self.s.M * self.s.isz}

    def when(self):
        return f"every {self.scene.observables.every} steps"

    def __call__(self, sim):
        if sim.sampling():
            sim.pre_collision_v = sim.v_all.clone()


class Measure(Operation):
    """Sample one observer (engine.observables) after the collision, every `observables.every`
    steps after the equilibration; the last measurement of a step drops the pre-collision copy."""

    def __init__(self, scene, sizes, index: int, observer, last: bool):
        super().__init__(scene, sizes)
        self.index, self.last = index, last
        self.name = f"measure_{observer.name}"
        self._what = (observer.__doc__ or "").strip().split("\n")[0]
        self._buffers = dict(observer.buffer_bytes(sizes.M, sizes.C, sizes.isz))
        every = observer.every or scene.observables.every
        self._buffers.update(observer.sample_bytes(scene.run.steps // max(int(every), 1) + 1, scene))

    def what(self):
        return self._what

    def held(self):
        return self._buffers

    def when(self):
        return f"every {self.scene.observables.every} steps after {self.scene.run.equilibration} equilibration steps"

    def __call__(self, sim):
        o = sim.observers[self.index]
        if sim.sampling(o.every):
            o.record(sim.step_count + 1, o.measure(sim, sim.pre_collision_v))
        if self.last:
            sim.pre_collision_v = None


@kernel(serial=True)
def flow_field_bins(sums, counts, x0, x1, x2, v0, v1, v2, pos, e, L0: float, L1: float, L2: float,
                    m0: float, m1: float, m2: float, r_max: float, n_r: int, n_a: int, slit: bool):
    """Co-moving flow-field accumulator (engine.observables.FlowField): per fluid particle the
    minimum-image separation d from the rod centre pos (3,), the radial velocity u_r = v.d/|d|
    and the bin (r, angle) -- bulk: r = |d|, theta = angle(d, e) in [0, pi]; slit: in-plane
    rho = |d_xy|, phi = signed angle from e_xy in [0, 2 pi) (e_xy normalised by the caller).
    Sums u_r and counts into the flat (n_r n_a + 1) float64 tables; particles beyond r_max (or
    at r = 0) go to the last, discarded bin. m_i = 1.0 where direction i is periodic."""
    d0, d1, d2 = min_image_rows(x0 - pos[0], x1 - pos[1], x2 - pos[2], L0, L1, L2, m0, m1, m2)
    if slit:
        r = torch.sqrt(d0 * d0 + d1 * d1)
        inv = 1.0 / r.clamp(min=1e-12)
        ur = (v0 * d0 + v1 * d1) * inv
        ang = torch.atan2(e[0] * d1 - e[1] * d0, e[0] * d0 + e[1] * d1)
        ang = torch.where(ang < 0.0, ang + 2.0 * 3.141592653589793, ang)
        a_scale = n_a / (2.0 * 3.141592653589793)
    else:
        r = torch.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / r.clamp(min=1e-12)
        ur = (v0 * d0 + v1 * d1 + v2 * d2) * inv
        ang = torch.arccos(((d0 * e[0] + d1 * e[1] + d2 * e[2]) * inv).clamp(-1.0, 1.0))
        a_scale = n_a / 3.141592653589793
    ir = torch.floor(r * (n_r / r_max)).clamp(0.0, n_r - 1.0)
    ia = torch.floor(ang * a_scale).clamp(0.0, n_a - 1.0)
    ok = (r < r_max) & (r > 0.0)
    k = torch.where(ok, ir * n_a + ia, float(n_r * n_a)).to(torch.int64)
    sums.index_add_(0, k, ur.to(sums.dtype))
    counts.index_add_(0, k, torch.ones_like(ur, dtype=counts.dtype))
