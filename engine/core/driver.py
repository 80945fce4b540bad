"""The run driver behind `mpcd run`: a scene run into a run directory, in segments, with
checkpoints, resume, a target error and a clean stop on a signal (engine.core.run_directory
holds the files, engine.core.simulation the state).

    from engine import Scene
    from engine.core.driver import run_in_directory
    code = run_in_directory(Scene.from_yaml("scene.yaml"), "runs/one", resume="auto", progress=False)

The exit code is the CLI's: 0 complete (or a segment ended at `until`), 1 unphysical state
(SimulationError: failed_state.pt kept for inspection), 3 the target error was not reached
within its budget, 128 + signal when stopped by a signal (a checkpoint of the last whole step is
written). Bad input raises InputError (the CLI prints it as one line, exit 2). A crash, a kill or
a full disk leaves run.json `failed`, never a result that looks complete.
"""
from __future__ import annotations

import errno
import json
import os
import sys

from engine.core.errors import InputError, SimulationError

_CURRENT = [None]       # the running Simulation, for a signal handler (request_stop)


def request_stop() -> None:
    """End the running simulation after its current step (a signal handler calls it)."""
    if _CURRENT[0] is not None:
        _CURRENT[0].stop_requested = True


def run_in_directory(scene, out, *, resume: str = "no", force: bool = False, until=None, progress: bool = True,
                     stopped=None, device_field: str = "run.device") -> int:
    """Run `scene` (validated) into the run directory `out`.

    resume: no (refuse a complete run unless `force`), yes (a checkpoint must exist and be of the
    same scene) or auto (continue a checkpoint of the same scene, else start afresh, moving a
    checkpoint of another scene aside). until: end the segment at this step (status partial).
    stopped: a list a signal handler appends the signal number to (the run then ends after the
    current step, with a checkpoint of it). device_field: the name an unusable device is refused
    under."""
    import signal

    from engine.core.run_directory import RunDirectory
    from engine.core.simulation import Simulation
    stopped = [] if stopped is None else stopped
    rd = RunDirectory(out)
    rd.lock()
    started = False
    sim = None
    try:
        if stopped:
            raise KeyboardInterrupt
        state = None
        if resume != "no":
            state = _read_checkpoint(rd, auto=resume == "auto")
            if state is None and resume == "yes":
                raise InputError("--resume", f"a run directory with a checkpoint ({rd.checkpoint_path} is missing)")
            if state is not None:
                changed = _changed_fields(_scene_key(state["scene"]), _scene_key(scene.to_dict()))
                if changed and resume == "yes":
                    raise InputError("--resume", "the scene of the checkpoint (changed since: "
                                     + ", ".join(changed[:8]) + ("…" if len(changed) > 8 else "")
                                     + "); run it into another --out, or without --resume")
                if changed:
                    dest = rd.move_aside()
                    print(f"mpcd: {rd.checkpoint_path} is of another scene ({', '.join(changed[:4])}): "
                          f"moved it aside to {dest}, starting afresh", file=sys.stderr)
                    state = None
        elif rd.status() == "complete" and not force:
            raise InputError("--out", f"a directory without a complete run ({rd.path} holds one; "
                                      f"--force overwrites it, --resume extends it)")
        from engine.core.plan import compile_plan
        from engine.core.simulation import resolve_device
        resolve_device(scene.run.device, device_field)
        need = compile_plan(scene).memory_bytes()
        have = _available_memory(scene.run.device)
        if have is not None and need > have:
            raise InputError("scene", f"a run that fits in memory: the plan needs {need / 2**30:.3g} GiB, "
                                      f"{have / 2**30:.3g} GiB are available (mpcd plan shows the buffers)")
        keep = state is not None and scene.run.compile == "auto"
        # a checkpoint from before md_compiled was stored compiled the MD with the kernels only
        sim = Simulation(scene, compiled=state.get("compiled") if keep else None,
                         md_compiled=state.get("md_compiled", state.get("compiled")) if keep else None)
        if state is not None:
            sim.load_state_dict(state)
            del state
        rd.start(sim, resume=sim.step_count > 0)
        if sim.step_count > 0:      # one line even with --quiet: a retry's log shows where it went on
            print(f"mpcd: resumed {rd.checkpoint_path} at step {sim.step_count}", file=sys.stderr)
        started = True
        total = scene.run.equilibration + scene.run.steps
        every = scene.run.checkpoint_every or 0
        write_every = scene.run.write_every or every
        if stopped:
            sim.stop_requested = True
        _CURRENT[0] = sim
        last = -1                              # step of the last checkpoint written
        target = scene.run.target_error
        if target is not None and sim.step_count >= total:    # resumed after the first segment
            total = _extend_to_target(sim, target, rd, every)
        while sim.step_count < total and not stopped:
            if until is not None and sim.step_count >= until:
                break
            chunk = (min(total, until) if until is not None else total) - sim.step_count
            for k in (every, write_every):
                if k:
                    chunk = min(chunk, k - sim.step_count % k)
            sim.run(chunk, progress=progress)
            if every and sim.step_count % every == 0:
                sim.check_health()             # never checkpoint an unphysical state
                rd.checkpoint(sim)
                last = sim.step_count
            elif write_every and sim.step_count % write_every == 0:
                rd.flush(sim)
            if sim.step_count >= total and target is not None and not stopped and (until is None or sim.step_count < until):
                total = _extend_to_target(sim, target, rd, every)
        sim.check_health()
        if last != sim.step_count:
            rd.checkpoint(sim)
        if until is not None and sim.step_count < total and not stopped:
            msg = f"segment ended at step {sim.step_count} of {total}; `mpcd run --resume` continues"
            rd.finish(sim, status="partial", message=msg)
            return 0
        if stopped and sim.step_count < total:
            name = signal.Signals(stopped[0]).name
            msg = f"stopped by {name} at step {sim.step_count} of {total}; `mpcd run --resume` continues"
            rd.finish(sim, status="failed", message=msg)
            print(f"mpcd: {msg}", file=sys.stderr)
            return 128 + stopped[0]
        if target is not None:
            if "target_error" not in rd.meta:
                _extend_to_target(sim, target, rd, 0)
            st = rd.meta["target_error"]
            if not st["met"]:
                msg = (f"target error not reached: {st['observable']} = {st['value']:.6g} +- {st['error']:.2g} "
                       f"(target {st['target']:.2g}) after {st['steps']} production steps, the budget "
                       f"run.target_error.max_steps = {target.max_steps}; about {st['predicted_steps']} are needed")
                rd.finish(sim, status="failed", message=msg)
                print(f"mpcd: {msg}", file=sys.stderr)
                return 3
        rd.finish(sim, status="complete")
        if progress:
            print(json.dumps({"out": str(out), "steps": sim.step_count, "wall_s": sim.wall_s,
                              "particle_steps_per_s": sim.n_fluid * sim.step_count / max(sim.wall_s, 1e-12)}))
        return 0
    except SimulationError as exc:
        # the state is unphysical (or from the middle of a step): checkpoint.pt stays the last good
        # state; the failing one goes to failed_state.pt for inspection
        sim.save_checkpoint(rd.failed_state_path)
        rd.finish(sim, status="failed", message=str(exc))
        print(f"mpcd: run stopped: {exc}", file=sys.stderr)
        return 1
    except BaseException as exc:
        if started:
            _mark_failed(rd, sim, exc)
        if isinstance(exc, KeyboardInterrupt) or (stopped and not isinstance(exc, (InputError, OSError))):
            sig = stopped[0] if stopped else signal.SIGINT
            print(f"mpcd: stopped by {signal.Signals(sig).name} during start-up; nothing to resume", file=sys.stderr)
            return 128 + sig
        raise
    finally:
        _CURRENT[0] = None
        rd.unlock()



def _extend_to_target(sim, target, rd, segment) -> int:
    """After a segment: assess run.target_error (engine.core.target_error), record it in run.json
    and return the new total step count (the current one: met, or the budget is spent)."""
    from engine.core.target_error import assess, next_segment
    st = assess(sim, target)
    rd.meta["target_error"] = st
    if st["met"]:
        return 0
    add = next_segment(sim, target, st, segment)
    if add:
        print(f"mpcd: {st['observable']} = {st['value']:.6g} +- {st['error']:.2g} after {st['steps']} steps, "
              f"target {st.get('target', float('nan')):.2g}: {add} more steps (predicted total "
              f"{st['predicted_steps']})", file=sys.stderr)
    sim.scene.run.steps = sim.step_count - sim.scene.run.equilibration + add
    return sim.step_count + add


def _mark_failed(rd, sim, exc):
    """run.json `failed` with the reason (best effort: the failure may be the disk itself)."""
    try:
        rd.meta.update({"status": "failed", "message": one_line(exc)})
        from engine.core.run_directory import atomic_write_json
        atomic_write_json(rd.meta_path, rd.meta)
    except Exception:
        pass


def one_line(exc) -> str:
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return f"{where}{exc.strerror or exc}" + (" (disk full)" if exc.errno == errno.ENOSPC else "") + \
               (" (read-only file system)" if exc.errno == errno.EROFS else "")
    if isinstance(exc, MemoryError) or type(exc).__name__ == "OutOfMemoryError":
        return f"out of memory ({str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__}); " \
               f"`mpcd plan` shows the buffers"
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__




def _with_defaults(d, default):
    """d with the fields it lacks taken from `default` (nested dicts merged)."""
    if not isinstance(d, dict) or not isinstance(default, dict):
        return d
    return {k: _with_defaults(d[k], default.get(k)) if k in d else default[k] for k in set(d) | set(default)}


def _scene_key(d: dict) -> dict:
    """A scene dict without the fields a resumed run may change (run length, device); a field
    that a later version added counts with its default (a checkpoint of an older version
    resumes when it means the same scene)."""
    from engine.core.scene import Scene
    default = json.loads(json.dumps(Scene().to_dict(), default=str))
    d = _with_defaults(json.loads(json.dumps(d, default=str)), default)
    d.get("run", {}).pop("steps", None)
    d.get("run", {}).pop("device", None)
    d.get("run", {}).pop("target_error", None)    # a new target or budget applies to the same physics
    return d


def _changed_fields(a: dict, b: dict, prefix="") -> list:
    """Dotted names of the fields that differ between two scene dicts."""
    out = []
    for k in sorted(set(a) | set(b), key=str):
        name = f"{prefix}{k}"
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _changed_fields(x, y, name + ".")
        elif x != y:
            out.append(name)
    return out


def _available_memory(device) -> int | None:
    """Bytes the run may still allocate: MemAvailable (CPU) or the free device memory (CUDA)."""
    try:
        if str(device).startswith("cuda"):
            import torch
            return int(torch.cuda.mem_get_info(torch.device(device))[0])
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, RuntimeError, ValueError, IndexError):
        return None
    return None


def _read_checkpoint(rd, auto: bool):
    """The newest readable checkpoint of `rd` (None if there is none). With `auto`, an
    unreadable checkpoint.pt falls back to checkpoint.prev.pt; else it is refused (exit 2)."""
    from engine.core import checkpoint
    if not os.path.exists(rd.checkpoint_path):
        if auto and os.path.exists(rd.previous_checkpoint_path):
            return checkpoint.load(rd.previous_checkpoint_path)
        return None
    try:
        return checkpoint.load(rd.checkpoint_path)
    except checkpoint.CheckpointError as exc:
        if auto and os.path.exists(rd.previous_checkpoint_path):
            print(f"mpcd: {exc}; resuming from the one before it ({rd.previous_checkpoint_path})", file=sys.stderr)
            return checkpoint.load(rd.previous_checkpoint_path)
        raise


