"""Run directories: run.json metadata and trajectory.h5 (H5MD layout), written incrementally.

A run directory holds
- run.json: scene, seed, versions, device, timings, particle-steps/s and status
  (running | complete | failed); rewritten atomically (temporary file + rename), so a crash
  never leaves a run that claims to be complete;
- trajectory.h5: /h5md (attrs version, creator, complete), /parameters (scene as attributes),
  /observables/<name>/{step, time, value} appended at every flush;
- checkpoint.pt: the simulation state (atomic, checksummed: engine.core.checkpoint), for
  `mpcd run --resume`; checkpoint.prev.pt: the one before it (the fallback of `--resume auto`
  when the newest is unreadable);
- failed_state.pt: the state of a run stopped as unphysical (for inspection; never resumed);
- .lock: held (fcntl.flock) by the one `mpcd run` that writes into the directory;
- previous/N/: an earlier run of another scene, moved aside by `--resume auto`.
"""
from __future__ import annotations

import datetime as _dt
import fcntl
import json
import os
import platform
import shutil
import time

import h5py
import numpy as np
import torch

from engine.core import h5md
from engine.core.checkpoint import atomic_write

from engine.core.provenance import VERSION, provenance  # noqa: E402


def atomic_write_json(path, data):
    """run.json and friends: engine.core.checkpoint.atomic_write of the JSON text."""
    atomic_write(path, lambda fh: json.dump(data, fh, indent=2, default=_json_default))


class RunDirectoryBusy(OSError):
    """Another `mpcd run` holds the run directory's lock."""


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    return str(o)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (list, tuple)) and v and isinstance(v[0], (dict, str)):
            out[key] = json.dumps(list(v))       # lists of sections or names: one JSON string
        else:
            out[key] = v
    return out


class RunDirectory:
    def __init__(self, path):
        self.path = str(path)
        self.meta_path = os.path.join(self.path, "run.json")
        self.h5_path = os.path.join(self.path, "trajectory.h5")
        self.checkpoint_path = os.path.join(self.path, "checkpoint.pt")
        self.failed_state_path = os.path.join(self.path, "failed_state.pt")
        self.previous_checkpoint_path = os.path.join(self.path, "checkpoint.prev.pt")
        self.lock_path = os.path.join(self.path, ".lock")
        self.meta = {}
        self._lock = None

    # ------------------------------------------------------------ ownership
    def lock(self):
        """Create the directory and take its lock; RunDirectoryBusy if another run holds it."""
        os.makedirs(self.path, exist_ok=True)
        fh = open(self.lock_path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            owner = fh.read().strip() or "?"
            fh.close()
            raise RunDirectoryBusy(f"{self.path} is in use by another `mpcd run` (pid {owner}); "
                                   f"wait for it or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        self._lock = fh

    def unlock(self):
        if self._lock is not None:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    def status(self):
        """The status in run.json (None without a readable run.json)."""
        try:
            with open(self.meta_path) as fh:
                return json.load(fh).get("status")
        except (OSError, ValueError):
            return None

    def move_aside(self) -> str:
        """Move this directory's run files into previous/N/ (N = 1, 2, ...); returns that path."""
        base = os.path.join(self.path, "previous")
        n = 1
        while os.path.exists(os.path.join(base, str(n))):
            n += 1
        dest = os.path.join(base, str(n))
        os.makedirs(dest)
        for name in os.listdir(self.path):
            if name in ("previous", ".lock", "scene.yaml"):
                continue
            shutil.move(os.path.join(self.path, name), os.path.join(dest, name))
        return dest

    # ------------------------------------------------------------ lifecycle
    def start(self, sim, resume: bool = False):
        os.makedirs(self.path, exist_ok=True)
        old = None
        if resume and os.path.exists(self.meta_path):
            try:
                with open(self.meta_path) as fh:
                    old = json.load(fh)
            except (OSError, ValueError):
                old = None          # a corrupt run.json is rebuilt from the scene
        if isinstance(old, dict) and "scene" in old:
            self.meta = old
        else:
            self.meta = {"scene": sim.scene.to_dict(), "seed": sim.scene.run.seed,
                         "versions": {"squirmer-mpcd": VERSION, "torch": torch.__version__,
                                      "python": platform.python_version(), "h5py": h5py.__version__},
                         "device": str(sim.device), "dtype": sim.scene.run.dtype,
                         "host": platform.node(), "threads": torch.get_num_threads(),
                         "started": _now(), "plan": sim.plan.names, "provenance": provenance(sim)}
            if getattr(sim, "swimmer_numbers", None):
                self.meta["swimmer_numbers"] = sim.swimmer_numbers
        self.meta["status"] = "running"
        self.meta["updated"] = _now()
        # cost: one entry per process that ran the run (a segment), with its CPU time (process time,
        # which a SIGSTOP pause does not count), its wall time, and its wall time without the pauses
        # (engine.core.pause_clock); `cpu_s` is their sum
        from engine.core.pause_clock import PauseClock
        if getattr(self, "_pauses", None) is not None:
            self._pauses.stop()
        self._pauses = PauseClock().start()
        self._cpu0, self._wall0 = time.process_time(), time.perf_counter()
        # the segments travel in the checkpoint too: a retry whose run.json was removed (Snakemake
        # removes a failed job's outputs) keeps the cost of the segments before it
        kept = list(getattr(sim, "segments", None) or [])
        if len(kept) > len(self.meta.get("segments") or []):
            self.meta["segments"] = kept
        self.meta.setdefault("segments", []).append({"started": _now(), "from_step": sim.step_count,
                                                     "to_step": sim.step_count, "cpu_s": 0.0, "wall_s": 0.0})
        sim.segments = self.meta["segments"]
        self._cost()
        mode = "a" if resume and os.path.exists(self.h5_path) else "w"
        try:
            h5 = h5py.File(self.h5_path, mode)
        except OSError as exc:      # written after the file is open: a corrupt file leaves run.json as it was
            raise OSError(exc.errno, f"unreadable trajectory ({str(exc).splitlines()[0][:100]}); move it away "
                                     f"to start afresh, or resume from another copy", self.h5_path) from None
        atomic_write_json(self.meta_path, self.meta)
        with h5:
            if mode == "w":
                h5md.write_header(h5, "squirmer-mpcd", VERSION)
                p = h5.create_group("parameters")
                for k, v in provenance(sim).items():
                    p.attrs[f"provenance.{k}"] = v
                for k, v in _flatten(sim.scene.to_dict()).items():
                    if v is None or (isinstance(v, (list, tuple)) and len(v) == 0):
                        v = "none"
                    p.attrs[k] = v if not isinstance(v, (list, tuple)) else np.asarray(v)
            if sim.rods is not None and "particles/rods/box" not in h5:
                boundary = ["periodic", "periodic", "none" if sim.walls else "periodic"]
                h5md.write_box(h5.require_group("particles/rods"), sim.cells, boundary)
                # the initial configuration (step 0, time-independent H5MD elements)
                init = h5.require_group("particles/rods_initial")
                h5md.write_box(init, sim.cells, boundary)
                st = sim.rods
                for fld, t in (("position", st.position), ("orientation", st.axis), ("velocity", st.velocity),
                               ("angular_velocity", st.angular_velocity)):
                    ds = init.create_dataset(fld, data=t.double().cpu().numpy())
                    if h5md.UNITS.get(fld):
                        ds.attrs["unit"] = h5md.fixed(h5md.UNITS[fld])
                # plain parameter names read by the analysis (analysis.io)
                sh, sc = sim.rod_shape, sim.scene
                A = sh.midplane_area
                plain = {"n_spheres": sh.n_spheres, "radius": sh.radius, "spacing": sh.spacing or 0.0,
                         "aspect_ratio": sh.length / (2 * sh.radius), "chi": sh.chi, "B1": sh.B1,
                         "beta": sh.beta, "v0": 2.0 / 3.0 * sh.B1, "dz": float(sim.cells[2]),
                         "n_rods": int(sim.rods.position.shape[0]),
                         "phi": sim.rods.position.shape[0] * A / (sim.cells[0] * sim.cells[1]),
                         "n0": sc.fluid.n0, "dt": sc.fluid.dt, "rule": sc.fluid.rule}
                for k, v in plain.items():
                    h5["parameters"].attrs[k] = v
            h5["h5md"].attrs["complete"] = False
            # a resumed run drops samples written after the checkpoint it restarts from
            obs = h5.get("observables")
            for o in sim.observers:
                n = len(o.steps)
                groups = ([f"particles/rods/{fld}" for fld in o.fields] if getattr(o, "h5_group", None)
                          else ([f"observables/{o.name}"] if obs is not None else []))
                for gname in groups:
                    if gname in h5 and "step" in h5[gname]:
                        for ds in ("step", "time", "value"):
                            h5[gname][ds].resize(n, axis=0)

    def flush(self, sim):
        """Append the observer samples not yet in the file."""
        if not sim.observers:
            return
        dt = sim.scene.fluid.dt
        with h5py.File(self.h5_path, "a") as h5:
            obs = h5.require_group("observables")
            for o in sim.observers:
                if not o.steps or not o.values:
                    continue
                if getattr(o, "h5_group", None):
                    self._append_rods(h5, o, dt)
                    continue
                vals = np.asarray(o.values, dtype=np.float64)
                if vals.ndim == 1:
                    vals = vals[:, None]
                if o.name not in obs:
                    g = obs.create_group(o.name)
                    g.create_dataset("step", shape=(0,), maxshape=(None,), dtype="i8", chunks=True)
                    g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=True)
                    g.create_dataset("value", shape=(0,) + vals.shape[1:], maxshape=(None,) + vals.shape[1:],
                                     dtype="f8", chunks=True)
                    if o.columns:
                        g.attrs["columns"] = np.array(o.columns, dtype="S")
                g = obs[o.name]
                have = g["step"].shape[0]
                n = len(o.steps)
                if n <= have:
                    continue
                for ds, data in (("step", np.asarray(o.steps[have:], dtype=np.int64)),
                                 ("time", np.asarray(o.steps[have:], dtype=np.float64) * dt),
                                 ("value", vals[have:])):
                    g[ds].resize(n, axis=0)
                    g[ds][have:n] = data
            h5.flush()
        self.meta["updated"] = _now()
        self.meta["step"] = sim.step_count
        self._cost(sim)
        atomic_write_json(self.meta_path, self.meta)

    def _cost(self, sim=None):
        """The current segment's CPU and wall time so far, and the run's total CPU time."""
        segs = self.meta.get("segments") or []
        if segs and hasattr(self, "_cpu0"):
            segs[-1]["cpu_s"] = time.process_time() - self._cpu0
            segs[-1]["wall_s"] = time.perf_counter() - self._wall0
            paused = self._pauses.paused_s if getattr(self, "_pauses", None) is not None else None
            if paused is not None:
                segs[-1]["paused_s"] = paused
                segs[-1]["wall_running_s"] = segs[-1]["wall_s"] - paused
            if sim is not None:
                segs[-1]["to_step"] = sim.step_count
        self.meta["cpu_s"] = float(sum(s.get("cpu_s", 0.0) for s in segs))
        self.meta["core_hours"] = self.meta["cpu_s"] / 3600.0

    @staticmethod
    def _append_rods(h5, o, dt):
        """Rod snapshots into /particles/rods/<field>/{step, time, value} (value (T, N, 3))."""
        vals = np.asarray(o.values, dtype=np.float64)          # (T, 4, N, 3)
        n = len(o.steps)
        for i, fld in enumerate(o.fields):
            g = h5.require_group(f"{o.h5_group}/{fld}")
            if "step" not in g:
                g.create_dataset("step", shape=(0,), maxshape=(None,), dtype="i8", chunks=True)
                g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=True)
                g.create_dataset("value", shape=(0,) + vals.shape[2:], maxshape=(None,) + vals.shape[2:],
                                 dtype="f8", chunks=True)
            have = g["step"].shape[0]
            if n <= have:
                continue
            for ds, data in (("step", np.asarray(o.steps[have:], dtype=np.int64)),
                             ("time", np.asarray(o.steps[have:], dtype=np.float64) * dt),
                             ("value", vals[have:, i])):
                g[ds].resize(n, axis=0)
                g[ds][have:n] = data
            if "unit" not in g["value"].attrs:
                h5md.set_units(g, fld)

    def checkpoint(self, sim):
        """Flush the observables, keep the last checkpoint as checkpoint.prev.pt, write the new one."""
        self.flush(sim)
        if os.path.exists(self.checkpoint_path):
            os.replace(self.checkpoint_path, self.previous_checkpoint_path)
        sim.save_checkpoint(self.checkpoint_path)

    def finish(self, sim, status: str = "complete", message: str | None = None):
        self.flush(sim)
        summary = sim.summary()
        with h5py.File(self.h5_path, "a") as h5:
            obs = h5.require_group("observables")
            for k, v in summary.items():
                obs.attrs[k] = np.asarray(v)
            for o in sim.observers:
                if hasattr(o, "arrays") and o.n:
                    g = obs.require_group(o.name)
                    g.attrs["samples"] = o.n
                    for name, arr in o.arrays().items():
                        if name in g:
                            del g[name]
                        g.create_dataset(name, data=arr)
            h5["h5md"].attrs["complete"] = status == "complete"
        self._cost(sim)
        self.meta.update({"status": status, "finished": _now(), "step": sim.step_count,
                          "wall_s": sim.wall_s, "n_particles": sim.n_fluid,
                          "particle_steps_per_s": (sim.n_fluid * sim.step_count / sim.wall_s) if sim.wall_s else None,
                          "summary": summary})
        if message:
            self.meta["message"] = message
        atomic_write_json(self.meta_path, self.meta)
        if getattr(self, "_pauses", None) is not None:
            self._pauses.stop()


def _now():
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
