"""`mpcd` command line: run, plan, validate, bench.

Bad input ends with exit code 2 and one line naming the field and the allowed values.
"""
from __future__ import annotations

import argparse
import errno
import json
import os
import sys

from engine.core.errors import InputError, SimulationError
from engine.fluid import rules


class _Parser(argparse.ArgumentParser):
    def error(self, message):            # one line, exit code 2
        print(f"mpcd: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _threads(n):
    import torch
    if n:
        torch.set_num_threads(int(n))
    return torch.get_num_threads()


def cmd_plan(args):
    from engine.core.plan import compile_plan
    from engine.core.scene import Scene
    scene = Scene.from_yaml(args.scene)
    plan = compile_plan(scene)
    print(json.dumps(plan.to_dict(), indent=2) if args.json else plan.describe())
    return 0


def _scene_key(d: dict) -> dict:
    """A scene dict without the fields a resumed run may change (run length, device)."""
    d = json.loads(json.dumps(d, default=str))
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


def cmd_run(args):
    """`mpcd run`: one error path. Signals are caught from the start; the run directory is
    locked before anything is written; every failure after that leaves run.json `failed`."""
    import signal

    stopped = []

    def _stop(signum, frame):
        # SIGTERM (a batch system's time limit) and SIGINT stop the run after the current step,
        # with a checkpoint of that step: a signal in the middle of a step must not save half a step
        stopped.append(signum)
        if _CURRENT[0] is not None:
            _CURRENT[0].stop_requested = True

    handlers = {s: signal.signal(s, _stop) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        return _run(args, stopped)
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)


def _run(args, stopped):
    import signal

    import torch

    from engine.core.run_directory import RunDirectory
    from engine.core.scene import Scene
    from engine.core.simulation import Simulation
    if args.out.strip() == "":
        raise InputError("--out", "a directory path (got an empty string)")
    scene = Scene.from_yaml(args.scene)
    if args.device:
        scene.run.device = args.device
    if args.steps is not None:
        if args.steps < 0:
            raise InputError("--steps", "an integer >= 0 (production steps, after run.equilibration)", args.steps)
        scene.run.steps = args.steps
    scene.validate()
    _threads(args.threads)
    rd = RunDirectory(args.out)
    rd.lock()
    started = False
    sim = None
    try:
        if stopped:
            raise KeyboardInterrupt
        state = None
        if args.resume != "no":
            state = _read_checkpoint(rd, auto=args.resume == "auto")
            if state is None and args.resume == "yes":
                raise InputError("--resume", f"a run directory with a checkpoint ({rd.checkpoint_path} is missing)")
            if state is not None:
                changed = _changed_fields(_scene_key(state["scene"]), _scene_key(scene.to_dict()))
                if changed and args.resume == "yes":
                    raise InputError("--resume", "the scene of the checkpoint (changed since: "
                                     + ", ".join(changed[:8]) + ("…" if len(changed) > 8 else "")
                                     + "); run it into another --out, or without --resume")
                if changed:
                    dest = rd.move_aside()
                    print(f"mpcd: {rd.checkpoint_path} is of another scene ({', '.join(changed[:4])}): "
                          f"moved it aside to {dest}, starting afresh", file=sys.stderr)
                    state = None
        elif rd.status() == "complete" and not args.force:
            raise InputError("--out", f"a directory without a complete run ({rd.path} holds one; "
                                      f"--force overwrites it, --resume extends it)")
        from engine.core.plan import compile_plan
        from engine.core.simulation import resolve_device
        resolve_device(scene.run.device, "--device" if args.device else "run.device")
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
        until = getattr(args, "until", None)
        while sim.step_count < total and not stopped:
            if until is not None and sim.step_count >= until:
                break
            chunk = (min(total, until) if until is not None else total) - sim.step_count
            for k in (every, write_every):
                if k:
                    chunk = min(chunk, k - sim.step_count % k)
            sim.run(chunk, progress=not args.quiet)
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
        if not args.quiet:
            print(json.dumps({"out": args.out, "steps": sim.step_count, "wall_s": sim.wall_s,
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


_CURRENT = [None]       # the running Simulation, for the signal handler


def _mark_failed(rd, sim, exc):
    """run.json `failed` with the reason (best effort: the failure may be the disk itself)."""
    try:
        rd.meta.update({"status": "failed", "message": _one_line(exc)})
        from engine.core.run_directory import atomic_write_json
        atomic_write_json(rd.meta_path, rd.meta)
    except Exception:
        pass


def _one_line(exc) -> str:
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return f"{where}{exc.strerror or exc}" + (" (disk full)" if exc.errno == errno.ENOSPC else "") + \
               (" (read-only file system)" if exc.errno == errno.EROFS else "")
    if isinstance(exc, MemoryError) or type(exc).__name__ == "OutOfMemoryError":
        return f"out of memory ({str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__}); " \
               f"`mpcd plan` shows the buffers"
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__


def cmd_choose(args):
    """`mpcd choose`: targets (a YAML mapping or key=value pairs) -> a scene, with the achieved
    groups, the warnings and the predicted cost."""
    import yaml

    from engine.choose import choose_scene
    from engine.core.scene import read_scene_file
    targets = read_scene_file(args.targets) if args.targets and os.path.exists(args.targets) else {}
    for kv in args.set or []:
        if "=" not in kv:
            raise InputError("--set", "key=value pairs, e.g. --set peclet=180", kv)
        k, v = kv.split("=", 1)
        targets[k] = yaml.safe_load(v)
    choice = choose_scene(targets)
    text = yaml.safe_dump(choice.scene, sort_keys=False, default_flow_style=None)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    if args.json:
        print(json.dumps({"scene": choice.scene, "achieved": choice.achieved, "warnings": choice.warnings,
                          "cost": choice.cost}, default=str))
        return 0
    if not args.out:
        print(text)
    print(choice.table())
    for w in choice.warnings:
        print(f"warning: {w}")
    c = choice.cost
    walls = ", ".join(f"{k}: {v:.3g} h" if isinstance(v, float) else f"{k}: {v}" for k, v in c["wall_h"].items())
    print(f"cost: {c['particles']:.3g} fluid particles, {c['memory_GiB']:.3g} GiB (plan estimate), "
          f"{c['steps']} steps; wall time {walls}")
    return 0


def cmd_validate(args):
    from engine import validate
    from engine.validate import CASES
    validate.PROGRESS = not args.quiet
    threads = _threads(args.threads)
    kw = {k: getattr(args, k) for k in ("n0", "dt", "c", "probability", "cells", "steps", "seed",
                                         "device", "dtype", "shear_rate", "g", "aspect_ratio", "chi", "kind", "dz",
                                         "length", "radius", "B1", "ghosts")}
    kw = {k: v for k, v in kw.items() if v is not None}
    if args.chis:
        kw["chis"] = args.chis
    if args.compressibility:
        kw["compressibility"] = True
    if args.compile:
        kw["compile"] = True
    if args.seeds > 1:
        out = validate.validate_seeds(args.name, args.seeds, rule=args.rule, **kw)
    else:
        out = CASES[args.name](rule=args.rule, **kw)
    out["threads"] = threads
    if args.json:
        print(json.dumps(out))
    else:
        for r in out.get("rows", []):
            print(f"  chi = {r['chi']:+.2f}: A2 = {r['A2']:.4g} +- {r['A2_error']:.2g}, "
                  f"v/v0 = {r['v_over_v0']:.3f} +- {r['v_error']:.3f}")
        for k, e in out.get("exponents", {}).items():
            print(f"  {k}: exponent {e['exponent']:.2f} +- {e['error']:.2f} (expected {e['expected']:g})")
        if "seed_values" in out:
            for i, (x, e) in enumerate(zip(out["seed_values"], out["seed_errors"])):
                print(f"  seed {out['seed'] + i}: {x:.5g} +- {e:.2g}")
            print(f"  {out['seeds']} seeds: scatter {out['scatter']:.2g}, error of the mean stated "
                  f"{out['stated_error_of_mean']:.2g} / from the scatter {out['scatter_error_of_mean']:.2g}; "
                  f"chi2 = {out['chi2']:.2f} for {out['dof']} dof (95 % range {out['chi2_range_95'][0]:.2f}-"
                  f"{out['chi2_range_95'][1]:.2f}): "
                  + {True: "errors cover the scatter", False: "errors do NOT match the scatter",
                     None: "undecided (no errors)"}[out["errors_cover_scatter"]])
        kind = f" ({out['reference_kind']})" if out.get("reference_kind") else ""
        print(f"{args.name} [{args.rule}] {out['quantity']}: measured {out['measured']:.5g} +- "
              f"{out['stat_error']:.2g}, reference {out['theory']:.5g}{kind}, rel. error {100 * out['rel_error']:+.2f} % "
              f"(stat {100 * out['rel_stat_error']:.2f} %), {out['wall_s']:.1f} s")
    return 0


def cmd_bench(args):
    from engine.bench import bench
    threads = _threads(args.threads)
    out = bench(rule=args.rule, cells=args.cells, n0=args.n0, steps=args.steps, device=args.device,
                dtype=args.dtype, walls=args.walls, warmup=args.warmup, breakdown=args.breakdown,
                compile=args.compile, slit=args.slit, rods_phi=args.rods_phi, aspect_ratio=args.aspect_ratio,
                scene=args.scene, no_rods=args.no_rods)
    out["threads"] = threads
    if args.json:
        print(json.dumps(out))
    else:
        what = (f"{args.scene}{' without rods' if args.no_rods else ''}" if args.scene
                else f"{args.rule} L={args.cells} n0={args.n0}")
        print(f"{what} {args.dtype} {args.device} threads={threads}"
              f"{' compiled' if args.compile else ''}: "
              f"{out['particle_steps_per_s']:.3g} particle-steps/s"
              f" ({out['steps']} steps timed after {out['warmup']}"
              + (f"; {out['steps_left_out_compiling']} steps in which torch.compile built a graph left out"
                 if out["steps_left_out_compiling"] else "") + ")")
        for k, v in out.get("breakdown_ms", {}).items():
            print(f"  {k:<24s} {v:8.2f} ms/step")
    return 0


def _int_range(name, lo, hi=None, what=""):
    def conv(text):
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or v < lo or (hi is not None and v > hi):
            rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
            raise argparse.ArgumentTypeError(f"{name} must be an integer {rng}{what} (got {text!r})")
        return v
    return conv


def _positive_int(name):
    return _int_range(name, 1)


def _finite_float(name, positive=False):
    def conv(text):
        import math
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not math.isfinite(v) or (positive and v <= 0):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number{' > 0' if positive else ''} (got {text!r})")
        return v
    return conv


def _chi_list(text):
    import math
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        vals = []
    if len(vals) < 2 or any(not math.isfinite(v) or abs(v) > 1 for v in vals):
        raise argparse.ArgumentTypeError(f"--chis must be two or more comma-separated numbers in [-1, 1] (got {text!r})")
    return tuple(vals)


MAX_THREADS = 1024
_THREADS_HELP = "torch CPU threads (default: torch's, i.e. OMP_NUM_THREADS or the cores)"


def _version():
    from engine.core.run_directory import VERSION
    return VERSION


class _Help(argparse.HelpFormatter):
    """Help with the default of every option: the value, or the help text says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def build_parser():
    p = _Parser(prog="mpcd", description="MPCD engine for squirmer-rod parameter studies", formatter_class=_Help)
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    threads = _int_range("--threads", 1, MAX_THREADS)

    r = sub.add_parser("run", help="run a scene into a run directory", formatter_class=_Help)
    r.add_argument("scene", help="scene YAML file (README: A scene)")
    r.add_argument("--out", required=True, help="run directory (run.json, trajectory.h5, checkpoint.pt)")
    r.add_argument("--device", help="cpu or cuda[:N] (default: the scene's run.device)")
    r.add_argument("--steps", type=_int_range("--steps", 0),
                   help="production steps, after run.equilibration (default: the scene's run.steps)")
    r.add_argument("--resume", nargs="?", const="yes", default="no", choices=["yes", "auto", "no"],
                   help="continue from the checkpoint in --out; the scene must be the same (else exit 2). "
                        "auto: continue when there is a checkpoint of this scene, move a run of another "
                        "scene aside to previous/N and start (workflow retries)")
    r.add_argument("--until", type=_int_range("--until", 1),
                   help="end this call at step N (equilibration included) with a checkpoint and status "
                        "'partial', exit 0; the next call with --resume continues (workflow segments)")
    r.add_argument("--force", action="store_true", help="overwrite a complete run in --out")
    r.add_argument("--threads", type=threads, help=_THREADS_HELP)
    r.add_argument("--quiet", action="store_true", help="no progress lines and no summary")
    r.set_defaults(func=cmd_run)

    pl = sub.add_parser("plan", help="print the step plan and memory estimate of a scene", formatter_class=_Help)
    pl.add_argument("scene", help="scene YAML file")
    pl.add_argument("--json", action="store_true", help="the plan as JSON")
    pl.set_defaults(func=cmd_plan)

    ch = sub.add_parser("choose", help="a scene from physical targets (Pe, Ma, Re, Sc, compressibility, box, run length)",
                        formatter_class=_Help)
    ch.add_argument("targets", nargs="?", help="YAML mapping of targets (docs/choose.md); optional with --set")
    ch.add_argument("--set", action="append", metavar="KEY=VALUE", help="a target, e.g. --set peclet=180 (repeatable)")
    ch.add_argument("--out", help="write the scene YAML here (default: print it)")
    ch.add_argument("--json", action="store_true", help="scene, achieved groups, warnings and cost as JSON")
    ch.set_defaults(func=cmd_choose)

    v = sub.add_parser("validate", help="one validation case against theory", formatter_class=_Help)
    v.add_argument("name", choices=["eos", "shear", "poiseuille", "kolmogorov", "swim", "multipoles", "dipole"],
                   help="the case (docs/validation.md)")
    v.add_argument("--rule", default="at", choices=rules.names(), help="collision rule")
    v.add_argument("--n0", type=_finite_float("--n0", True), help="particles per cell (default: the case's)")
    v.add_argument("--dt", type=_finite_float("--dt", True), help="time step (default: the case's)")
    v.add_argument("--c", type=_finite_float("--c", True), help="extended rule: collision parameter c")
    v.add_argument("--probability", choices=["bounded", "linear"], help="extended rule: eq. (5) or eq. (6)")
    v.add_argument("--cells", type=_positive_int("--cells"), help="box edge in cells (default: the case's)")
    v.add_argument("--steps", type=_positive_int("--steps"), help="sampled steps (default: the case's)")
    v.add_argument("--shear-rate", dest="shear_rate", type=_finite_float("--shear-rate", True),
                   help="shear: Lees-Edwards rate")
    v.add_argument("--g", type=_finite_float("--g", True), help="poiseuille, kolmogorov: body force per mass")
    v.add_argument("--length", type=_positive_int("--length"),
                   help="kolmogorov: box length Ly along the gradient, the force's wavelength (cells)")
    v.add_argument("--seeds", type=_positive_int("--seeds"), default=1,
                   help="run K seeds (seed, seed+1, ...): mean, scatter and chi^2 of the seeds")
    v.add_argument("--aspect-ratio", dest="aspect_ratio", type=_finite_float("--aspect-ratio", True),
                   help="swim: rod aspect ratio alpha")
    v.add_argument("--chi", type=_finite_float("--chi"), help="swim, multipoles: pusher/puller parameter")
    v.add_argument("--chis", type=_chi_list, help="dipole: the chi values, comma-separated (default -1,-0.5,0,0.5,1)")
    v.add_argument("--kind", choices=["bulk", "slit"], help="multipoles, dipole: bulk box or Hele-Shaw slit")
    v.add_argument("--dz", type=_positive_int("--dz"), help="multipoles, dipole: slit height (cells; dipole default 6R)")
    v.add_argument("--radius", type=_finite_float("--radius", True), help="dipole: rod sphere radius R (default 3)")
    v.add_argument("--B1", dest="B1", type=_finite_float("--B1", True), help="swim, multipoles, dipole: squirmer B1")
    v.add_argument("--ghosts", choices=["mirror", "thermal"], help="dipole (slit): wall ghost particles")
    v.add_argument("--seed", type=_int_range("--seed", 0, 2 ** 63 - 1), help="random seed (default: the case's)")
    v.add_argument("--device", help="cpu or cuda[:N] (default: cpu)")
    v.add_argument("--dtype", choices=["float32", "float64"], help="floating-point type (default: the case's)")
    v.add_argument("--threads", type=threads, help=_THREADS_HELP)
    v.add_argument("--compressibility", action="store_true", help="eos: also beta/beta_id from n0 +- 2")
    v.add_argument("--compile", action="store_true", help="swim, multipoles: fused kernels (run.compile)")
    v.add_argument("--json", action="store_true", help="the result as one JSON line")
    v.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    v.set_defaults(func=cmd_validate)

    b = sub.add_parser("bench", help="throughput in particle-steps per second", formatter_class=_Help)
    b.add_argument("--rule", default="srd", choices=rules.names(), help="collision rule")
    b.add_argument("--cells", type=_positive_int("--cells"), default=64, help="box edge L in cells")
    b.add_argument("--n0", type=_finite_float("--n0", True), default=10.0, help="particles per cell")
    b.add_argument("--steps", type=_positive_int("--steps"), default=20, help="timed steps")
    b.add_argument("--warmup", type=_int_range("--warmup", 0), default=20,
                   help="untimed steps first (the particles are sorted by cell at the first step); "
                   "timed steps in which torch.compile builds a graph are left out and replaced")
    b.add_argument("--device", default="cpu", help="cpu or cuda[:N]")
    b.add_argument("--dtype", default="float32", choices=["float32", "float64"], help="floating-point type")
    b.add_argument("--threads", type=threads, help=_THREADS_HELP)
    b.add_argument("--walls", action="store_true", help="slit walls normal to z")
    b.add_argument("--breakdown", action="store_true", help="time every plan operation")
    b.add_argument("--compile", action="store_true", help="fuse the per-particle kernels (torch.compile)")
    b.add_argument("--slit", type=_int_range("--slit", 0), default=0,
                   help="Hele-Shaw slit of this height (cells), walls normal to z")
    b.add_argument("--rods-phi", dest="rods_phi", type=_finite_float("--rods-phi"), default=0.0,
                   help="squirmer rods at this area fraction")
    b.add_argument("--aspect-ratio", dest="aspect_ratio", type=_finite_float("--aspect-ratio", True), default=2.5,
                   help="rod aspect ratio alpha")
    b.add_argument("--scene", help="benchmark this scene file instead (its fluid, box and rods; "
                                   "--compile, --device and --dtype still apply)")
    b.add_argument("--no-rods", dest="no_rods", action="store_true", help="with --scene: the same scene without rods")
    b.add_argument("--json", action="store_true", help="the result as one JSON line")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"mpcd: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"mpcd: error: {exc.filename}: no such file", file=sys.stderr)
        return 2
    except OSError as exc:           # disk full, read-only file system, a path under a file, a busy directory
        print(f"mpcd: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError as exc:
        print(f"mpcd: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except RuntimeError as exc:      # torch's allocation failures (OutOfMemoryError, "can't allocate memory")
        text = str(exc)
        if type(exc).__name__ == "OutOfMemoryError" or "allocate" in text or "DefaultCPUAllocator" in text:
            print(f"mpcd: error: {_one_line(MemoryError(text.splitlines()[0] if text else ''))}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
