"""`mpcd` command line: run, plan, validate, bench.

Bad input ends with exit code 2 and one line naming the field and the allowed values.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from engine.core.driver import one_line
from engine.core.errors import InputError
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
    if args.allocated:
        from engine.core.simulation import Simulation
        plan = Simulation(scene).plan       # built: each operation attached, its buffers allocated
    else:
        plan = compile_plan(scene)
    print(json.dumps(plan.to_dict(), indent=2) if args.json else plan.describe())
    return 0


def cmd_run(args):
    """`mpcd run`: one error path. Signals are caught from the start; the run directory is
    locked before anything is written; every failure after that leaves run.json `failed`."""
    import signal

    stopped = []

    def _stop(signum, frame):
        # SIGTERM (a batch system's time limit) and SIGINT stop the run after the current step,
        # with a checkpoint of that step: a signal in the middle of a step must not save half a step
        stopped.append(signum)
        from engine.core.driver import request_stop
        request_stop()

    handlers = {s: signal.signal(s, _stop) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        return _run(args, stopped)
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)


def _run(args, stopped):
    from engine.core.driver import run_in_directory
    from engine.core.scene import Scene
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
    return run_in_directory(scene, args.out, resume=args.resume, force=args.force,
                            until=getattr(args, "until", None), progress=not args.quiet, stopped=stopped,
                            device_field="--device" if args.device else "run.device")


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
    pl.add_argument("--allocated", action="store_true",
                    help="build the simulation and report the buffers its operations really allocated")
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
        print(f"mpcd: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError as exc:
        print(f"mpcd: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except RuntimeError as exc:      # torch's allocation failures (OutOfMemoryError, "can't allocate memory")
        text = str(exc)
        if type(exc).__name__ == "OutOfMemoryError" or "allocate" in text or "DefaultCPUAllocator" in text:
            print(f"mpcd: error: {one_line(MemoryError(text.splitlines()[0] if text else ''))}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
