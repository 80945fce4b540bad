"""`mpcd` command line: run, plan, validate, bench.

Bad input ends with exit code 2 and one line naming the field and the allowed values.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

from .errors import InputError, SimulationError
from .scene import RULES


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
    from .plan import compile_plan
    from .scene import Scene
    scene = Scene.from_yaml(args.scene)
    plan = compile_plan(scene)
    print(json.dumps(plan.to_dict(), indent=2) if args.json else plan.describe())
    return 0


def _scene_key(d: dict) -> dict:
    """A scene dict without the fields a resumed run may change (run length, device)."""
    d = json.loads(json.dumps(d, default=str))
    d.get("run", {}).pop("steps", None)
    d.get("run", {}).pop("device", None)
    return d


def cmd_run(args):
    import signal

    import torch

    from . import checkpoint
    from .io import RunDirectory
    from .scene import Scene
    from .simulation import Simulation
    scene = Scene.from_yaml(args.scene)
    if args.device:
        scene.run.device = args.device
    if args.steps is not None:
        scene.run.steps = args.steps
    scene.validate()
    _threads(args.threads)
    sim = Simulation(scene)
    rd = RunDirectory(args.out)
    # --resume: continue from OUT's checkpoint (it must exist); --resume auto: continue when OUT
    # holds a checkpoint of this scene (a workflow retry after a time limit or a kill), else start
    state = None
    if args.resume != "no":
        if os.path.exists(rd.checkpoint_path):
            state = checkpoint.load(rd.checkpoint_path)
            if args.resume == "auto" and _scene_key(state["scene"]) != _scene_key(scene.to_dict()):
                print(f"mpcd: {rd.checkpoint_path} is of another scene: starting afresh", file=sys.stderr)
                state = None
        elif args.resume == "yes":
            raise InputError("--resume", f"a run directory with a checkpoint ({rd.checkpoint_path} is missing)")
    if state is not None:
        sim.load_state_dict(state)
        del state
    rd.start(sim, resume=sim.step_count > 0)
    total = scene.run.equilibration + scene.run.steps
    every = scene.run.checkpoint_every or 0
    write_every = scene.run.write_every or every
    # SIGTERM (a batch system's time limit) and SIGINT stop the run after the current step, with
    # a checkpoint of that step: a signal in the middle of a step must not save half a step
    stopped = []

    def _stop(signum, frame):
        stopped.append(signum)
        sim.stop_requested = True

    handlers = {s: signal.signal(s, _stop) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        while sim.step_count < total and not stopped:
            chunk = total - sim.step_count
            for k in (every, write_every):
                if k:
                    chunk = min(chunk, k - sim.step_count % k)
            sim.run(chunk, progress=not args.quiet)
            if every and sim.step_count % every == 0:
                rd.checkpoint(sim)
            elif write_every and sim.step_count % write_every == 0:
                rd.flush(sim)
    except SimulationError as exc:
        # the state is unphysical (or from the middle of a step): checkpoint.pt stays the last good
        # state; the failing one goes to failed_state.pt for inspection
        sim.save_checkpoint(rd.failed_state_path)
        rd.finish(sim, status="failed", message=str(exc))
        print(f"mpcd: run stopped: {exc}", file=sys.stderr)
        return 1
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
    rd.checkpoint(sim)
    if stopped and sim.step_count < total:
        name = signal.Signals(stopped[0]).name
        msg = f"stopped by {name} at step {sim.step_count} of {total}; `mpcd run --resume` continues"
        rd.finish(sim, status="failed", message=msg)
        print(f"mpcd: {msg}", file=sys.stderr)
        return 128 + stopped[0]
    rd.finish(sim, status="complete")
    if not args.quiet:
        print(json.dumps({"out": args.out, "steps": sim.step_count, "wall_s": sim.wall_s,
                          "particle_steps_per_s": sim.n_fluid * sim.step_count / max(sim.wall_s, 1e-12)}))
    return 0


def cmd_validate(args):
    from .validate import CASES
    threads = _threads(args.threads)
    kw = {k: getattr(args, k) for k in ("n0", "dt", "c", "probability", "cells", "steps", "seed",
                                         "device", "dtype", "shear_rate", "g", "aspect_ratio", "chi", "kind", "dz")}
    kw = {k: v for k, v in kw.items() if v is not None}
    if args.compressibility:
        kw["compressibility"] = True
    if args.compile:
        kw["compile"] = True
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
        print(f"{args.name} [{args.rule}] {out['quantity']}: measured {out['measured']:.5g} +- "
              f"{out['stat_error']:.2g}, theory {out['theory']:.5g}, rel. error {100 * out['rel_error']:+.2f} % "
              f"(stat {100 * out['rel_stat_error']:.2f} %), {out['wall_s']:.1f} s")
    return 0


def cmd_bench(args):
    from .bench import bench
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
              f"{out['particle_steps_per_s']:.3g} particle-steps/s")
        for k, v in out.get("breakdown_ms", {}).items():
            print(f"  {k:<24s} {v:8.2f} ms/step")
    return 0


def _positive_int(name):
    def conv(s):
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1 (got {s!r})")
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= 1 (got {s!r})")
        return v
    return conv


def build_parser():
    p = _Parser(prog="mpcd", description="MPCD engine for squirmer-rod parameter studies")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a scene into a run directory")
    r.add_argument("scene")
    r.add_argument("--out", required=True)
    r.add_argument("--device")
    r.add_argument("--steps", type=int)
    r.add_argument("--resume", nargs="?", const="yes", default="no", choices=["yes", "auto", "no"],
                   help="continue from the checkpoint in --out (auto: when there is one of this scene, "
                        "else start; for workflow retries)")
    r.add_argument("--threads", type=int)
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_run)

    pl = sub.add_parser("plan", help="print the step plan and memory estimate of a scene")
    pl.add_argument("scene")
    pl.add_argument("--json", action="store_true")
    pl.set_defaults(func=cmd_plan)

    v = sub.add_parser("validate", help="one validation case against theory")
    v.add_argument("name", choices=["eos", "shear", "poiseuille", "swim", "multipoles", "dipole"])
    v.add_argument("--rule", default="at", choices=RULES)
    v.add_argument("--n0", type=float)
    v.add_argument("--dt", type=float)
    v.add_argument("--c", type=float)
    v.add_argument("--probability", choices=["bounded", "linear"])
    v.add_argument("--cells", type=_positive_int("--cells"))
    v.add_argument("--steps", type=_positive_int("--steps"))
    v.add_argument("--shear-rate", dest="shear_rate", type=float)
    v.add_argument("--g", type=float)
    v.add_argument("--aspect-ratio", dest="aspect_ratio", type=float, help="swim: rod aspect ratio alpha")
    v.add_argument("--chi", type=float, help="swim, multipoles: pusher/puller parameter")
    v.add_argument("--kind", choices=["bulk", "slit"], help="multipoles: bulk box or Hele-Shaw slit")
    v.add_argument("--dz", type=int, help="multipoles: slit height (cells)")
    v.add_argument("--seed", type=int)
    v.add_argument("--device")
    v.add_argument("--dtype", choices=["float32", "float64"])
    v.add_argument("--threads", type=int)
    v.add_argument("--compressibility", action="store_true", help="eos: also beta/beta_id from n0 +- 2")
    v.add_argument("--compile", action="store_true", help="swim, multipoles: fused kernels (run.compile)")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_validate)

    b = sub.add_parser("bench", help="throughput in particle-steps per second")
    b.add_argument("--rule", default="srd", choices=RULES)
    b.add_argument("--cells", type=_positive_int("--cells"), default=64)
    b.add_argument("--n0", type=float, default=10.0)
    b.add_argument("--steps", type=_positive_int("--steps"), default=20)
    b.add_argument("--warmup", type=int, default=20,
                   help="untimed steps first (the particles are sorted by cell at the first step)")
    b.add_argument("--device", default="cpu")
    b.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    b.add_argument("--threads", type=int)
    b.add_argument("--walls", action="store_true", help="slit walls normal to z")
    b.add_argument("--breakdown", action="store_true", help="time every plan operation")
    b.add_argument("--compile", action="store_true", help="fuse the per-particle kernels (torch.compile)")
    b.add_argument("--slit", type=int, default=0, help="Hele-Shaw slit of this height (cells), walls normal to z")
    b.add_argument("--rods-phi", dest="rods_phi", type=float, default=0.0, help="squirmer rods at this area fraction")
    b.add_argument("--aspect-ratio", dest="aspect_ratio", type=float, default=2.5)
    b.add_argument("--scene", help="benchmark this scene file instead (its fluid, box and rods; "
                                   "--compile, --device and --dtype still apply)")
    b.add_argument("--no-rods", dest="no_rods", action="store_true", help="with --scene: the same scene without rods")
    b.add_argument("--json", action="store_true")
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


if __name__ == "__main__":
    sys.exit(main())
