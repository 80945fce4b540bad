"""Step plans contain only what a scene needs; bad input gives one line and exit code 2;
run directories, checkpoints and resume."""
import json
import os
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import torch
import yaml

from engine import Scene, Simulation, compile_plan
from engine.core import checkpoint
from engine.cli import main

WALL_WORDS = ("wall", "ghost")
INERTIA_WORDS = ("inertia",)
OBS_WORDS = ("measure_", "pre_collision", "record_")


def _names_and_buffers(plan):
    return " ".join(plan.names).lower(), " ".join(plan.buffer_names()).lower()


def test_periodic_at_plan_is_minimal():
    plan = compile_plan(Scene.from_dict({"box": {"cells": [16, 16, 16]}, "fluid": {"rule": "at"}}))
    names, bufs = _names_and_buffers(plan)
    assert plan.names == ["stream_periodic", "grid_shift", "bin_cells", "collide_at", "sort_by_cell"]
    for w in WALL_WORDS + INERTIA_WORDS + OBS_WORDS + ("lees", "force"):
        assert w not in names and w not in bufs, w
    # memory: particle state + binning + AT scratch + sorting + the step's temporaries, nothing else
    from engine.core.plan import TEMPORARY_ARRAYS
    N, C = plan.n_particles, plan.n_cells
    expected = (6 * N * 4) + (8 * N + 3 * N * 4 + 4 * C) + (3 * N * 4 + 3 * C * 4) + (8 * (N + C + 1) + 3 * N * 4)
    assert plan.temporaries == TEMPORARY_ARRAYS * 3 * N * 4
    assert plan.memory_bytes() == expected + plan.temporaries


@pytest.mark.parametrize("scene,present,absent", [
    ({"fluid": {"rule": "at_a"}}, ["collide_at_a", "inertia"], ["wall", "ghost", "measure_"]),
    ({"fluid": {"rule": "at"}, "boundaries": {"walls": True}},
     ["bounce_back_walls", "wall_ghosts"], ["inertia", "measure_", "lees"]),
    ({"fluid": {"rule": "srd"}, "boundaries": {"lees_edwards": {"shear_rate": 0.01}},
      "observables": {"shear_stress": True}},
     ["lees_edwards_boundary", "measure_shear_stress", "pre-collision", "lees_edwards_unbin"], ["wall", "inertia"]),
    ({"fluid": {"rule": "extended", "angular_momentum": False}}, ["collide_extended"], ["inertia", "wall"]),
    ({"fluid": {"rule": "extended"}}, ["collide_extended", "inertia"], ["wall", "measure_"]),
    ({"fluid": {"rule": "at"}, "boundaries": {"body_force": {"kind": "double_poiseuille", "g": [0.001, 0, 0]}},
      "observables": {"profiles": [{"quantity": "vx", "axis": "y"}]}},
     ["stream_accelerated", "measure_profile_vx_y"], ["wall", "inertia", "pre-collision"]),
])
def test_plan_contents(scene, present, absent):
    d = {"box": {"cells": [8, 8, 8]}}
    d.update(scene)
    plan = compile_plan(Scene.from_dict(d))
    text = plan.describe().lower()
    for w in present:
        assert w in text, (w, text)
    for w in absent:
        assert w not in text, (w, text)


def test_plan_drives_the_simulation():
    """A slit's step is the physics' order, written out here (not read back from the plan):
    stream, bounce off the walls, wrap x and y, shift the grid, fill the wall ghosts, bin, collide,
    sort; `mpcd plan` shows that list, and a step calls each of its operations once, in that order."""
    sc = Scene.from_dict({"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "at"}, "boundaries": {"walls": True}})
    expected = ["stream", "bounce_back_walls", "wrap_periodic", "grid_shift", "wall_ghosts", "bin_cells",
                "collide_at", "sort_by_cell"]
    sim = Simulation(sc)
    assert sim.plan.names == expected
    called = []
    for op in sim._ops:
        op.__class__ = type("Recorded" + type(op).__name__, (type(op),),
                            {"__call__": lambda self, s, _f=type(op).__call__: (called.append(self.name), _f(self, s))})
    sim.step()
    assert called == expected


def _run_cli(*args):
    r = subprocess.run([sys.executable, "-m", "engine.cli", *args], capture_output=True, text=True,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return r.returncode, r.stdout, r.stderr


BAD = [
    ({"fluid": {"n0": -1}}, "fluid.n0"),
    ({"fluid": {"dt": 0}}, "fluid.dt"),
    ({"fluid": {"dt": -0.1}}, "fluid.dt"),
    ({"fluid": {"rule": "mpc"}}, "fluid.rule"),
    ({"box": {"cells": [16, 16.5, 16]}}, "box.cells[1]"),
    ({"box": {"cells": [16, 16, 1]}, "boundaries": {"walls": True}}, "box.cells[2]"),
    ({"fluid": {"probability": "quadratic", "rule": "extended"}}, "fluid.probability"),
    ({"fluid": {"srd_angle": 200}}, "fluid.srd_angle"),
    ({"fluid": {"viscosity": 3}}, "fluid.viscosity"),
    ({"run": {"dtype": "float16"}}, "run.dtype"),
]


@pytest.mark.parametrize("scene,field", BAD)
def test_bad_scene_one_line_exit_2(tmp_path, capsys, scene, field):
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(scene))
    rc = main(["plan", str(p)])
    err = capsys.readouterr().err
    assert rc == 2
    lines = [l for l in err.strip().splitlines() if l]
    assert len(lines) == 1 and field in lines[0], err


def test_bad_command_line_one_line_exit_2(tmp_path, capsys):
    for args in (["bench", "--rule", "foo"], ["validate", "eos", "--cells", "0"], ["validate", "nothing"],
                 ["run", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]):
        try:
            rc = main(args)
        except SystemExit as exc:
            rc = exc.code
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1, (args, err)
    # the installed console entry point really exits with status 2
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"fluid": {"rule": "mpc"}}))
    rc, out, err = _run_cli("plan", str(p))
    assert rc == 2 and err.strip() == "mpcd: error: fluid.rule: must be one of srd, at, at_a, extended (got 'mpc')"


def test_run_directory_checkpoint_resume(tmp_path):
    """A run writes run.json + H5MD observables; a resumed CPU run equals an uninterrupted one."""
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at_a", "n0": 5, "dt": 0.05},
             "observables": {"every": 2, "temperature": True, "momentum": True},
             "run": {"steps": 20, "checkpoint_every": 10, "seed": 7, "dtype": "float64"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "full"), "--quiet"]) == 0
    meta = json.loads((tmp_path / "full" / "run.json").read_text())
    assert meta["status"] == "complete" and meta["step"] == 20 and meta["particle_steps_per_s"] > 0
    with h5py.File(tmp_path / "full" / "trajectory.h5") as h5:
        assert h5["h5md"].attrs["complete"]
        assert list(h5["observables/temperature/step"][:]) == list(range(2, 21, 2))
        assert h5["observables/temperature/value"].shape == (10, 2)
        assert h5["parameters"].attrs["fluid.rule"] == "at_a"
    # interrupted after 10 steps, then resumed
    assert main(["run", str(p), "--out", str(tmp_path / "part"), "--steps", "10", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(tmp_path / "part"), "--resume", "--quiet"]) == 0
    a = checkpoint.load(tmp_path / "full" / "checkpoint.pt")
    b = checkpoint.load(tmp_path / "part" / "checkpoint.pt")
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])
    with h5py.File(tmp_path / "part" / "trajectory.h5") as h5:
        assert list(h5["observables/temperature/step"][:]) == list(range(2, 21, 2))


def test_sigterm_mid_step_checkpoints_that_step_and_resume_auto_continues(tmp_path, monkeypatch):
    """A batch system's SIGTERM arriving in the middle of a step: the step is finished, checkpointed,
    the run is marked failed (exit 128 + 15); `--resume auto` (the workflow's retry) continues
    and ends bit-identical to an uninterrupted run, observables included. Without a checkpoint,
    or with one of another scene, --resume auto starts afresh."""
    import signal
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 5, "dt": 0.1},
             "observables": {"every": 3, "temperature": True},
             "run": {"steps": 60, "checkpoint_every": 25, "seed": 5, "dtype": "float64"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "full"), "--resume", "auto", "--quiet"]) == 0
    from engine.fluid.grid import GridShift
    orig = GridShift.__call__

    def term_at_37(self, sim):
        if sim.step_count == 37:
            os.kill(os.getpid(), signal.SIGTERM)
        orig(self, sim)
    monkeypatch.setattr(GridShift, "__call__", term_at_37)
    assert main(["run", str(p), "--out", str(tmp_path / "part"), "--quiet"]) == 128 + signal.SIGTERM
    monkeypatch.setattr(GridShift, "__call__", orig)
    meta = json.loads((tmp_path / "part" / "run.json").read_text())
    assert meta["status"] == "failed" and "SIGTERM" in meta["message"] and meta["step"] == 38
    assert checkpoint.load(tmp_path / "part" / "checkpoint.pt")["step"] == 38
    # Snakemake removes a failed job's outputs before the retry
    os.remove(tmp_path / "part" / "trajectory.h5")
    os.remove(tmp_path / "part" / "run.json")
    assert main(["run", str(p), "--out", str(tmp_path / "part"), "--resume", "auto", "--quiet"]) == 0
    # the cost of both processes is kept, though run.json was removed: the checkpoint carries it
    meta = json.loads((tmp_path / "part" / "run.json").read_text())
    segs = meta["segments"]
    assert [(s["from_step"], s["to_step"]) for s in segs] == [(0, 38), (38, 60)]
    assert all(s["cpu_s"] > 0 and s["wall_s"] > 0 for s in segs)
    assert meta["cpu_s"] == pytest.approx(sum(s["cpu_s"] for s in segs))
    assert meta["core_hours"] == pytest.approx(meta["cpu_s"] / 3600)
    a = checkpoint.load(tmp_path / "full" / "checkpoint.pt")
    b = checkpoint.load(tmp_path / "part" / "checkpoint.pt")
    assert a["step"] == b["step"] == 60
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])
    with h5py.File(tmp_path / "full" / "trajectory.h5") as fa, h5py.File(tmp_path / "part" / "trajectory.h5") as fb:
        assert fb["h5md"].attrs["complete"]
        assert list(fb["observables/temperature/step"][:]) == list(range(3, 61, 3))
        assert np.array_equal(fa["observables/temperature/value"][:], fb["observables/temperature/value"][:])
    # a checkpoint of another scene (other seed) is not resumed
    scene["run"]["seed"] = 6
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "part"), "--resume", "auto", "--quiet"]) == 0
    c = checkpoint.load(tmp_path / "part" / "checkpoint.pt")
    assert c["step"] == 60 and not torch.equal(c["v"], a["v"])
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_failed_run_is_not_marked_complete(tmp_path, monkeypatch):
    from engine.core.errors import SimulationError
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 5},
             "observables": {"temperature": True, "every": 1}, "run": {"steps": 10}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))

    from engine.fluid.grid import GridShift

    def boom(self, sim):
        if sim.step_count == 5:
            raise SimulationError("step 5: temperature is NaN (test)")
    monkeypatch.setattr(GridShift, "__call__", boom)
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 1
    meta = json.loads((tmp_path / "r" / "run.json").read_text())
    assert meta["status"] == "failed" and "temperature" in meta["message"]
    with h5py.File(tmp_path / "r" / "trajectory.h5") as h5:
        assert not h5["h5md"].attrs["complete"]


def test_field_observable_written(tmp_path):
    """The 3D field observer averages density and velocity per cell; density averages to n0."""
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 6},
             "observables": {"every": 1, "fields": True}, "run": {"steps": 10}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    with h5py.File(tmp_path / "r" / "trajectory.h5") as h5:
        dens = h5["observables/field/density"][:]
        vel = h5["observables/field/velocity"][:]
        assert dens.shape == (4, 4, 4) and vel.shape == (3, 4, 4, 4)
        assert abs(dens.mean() - 6.0) < 1e-12
        assert h5["observables/field"].attrs["samples"] == 10


def test_nan_is_detected_with_step_and_cause(make_scene):
    from engine.core.errors import SimulationError
    sc = make_scene("at", run={"check_every": 5})
    sim = Simulation(sc)
    sim.run(3)
    sim.v_fluid[0, 7] = float("nan")
    with pytest.raises(SimulationError, match=r"step 4: a particle position is NaN/Inf"):
        sim.run(5)


def test_temperature_runaway_is_detected(make_scene):
    """SRD without thermostat heats up under a strong body force; the health check stops it."""
    from engine.core.errors import SimulationError
    sc = make_scene("srd", boundaries={"body_force": {"kind": "uniform", "g": [0.5, 0.0, 0.0]}},
                    run={"check_every": 10})
    sc.boundaries.walls.enabled = False
    sim = Simulation(sc)
    # a uniform force on a periodic fluid accelerates it; velocities relative to rest grow
    with pytest.raises(SimulationError, match="temperature run-away"):
        sim.run(400)


def test_compile_auto_resolves_from_the_run_length_and_a_resume_keeps_it(tmp_path, monkeypatch):
    """run.compile: auto (the default) compiles runs of at least COMPILE_AUTO_STEPS steps; a
    resumed run keeps its start's decision (and so its random stream) when its length changes."""
    import engine.core.scene as scene_module
    from engine import Scene
    assert Scene.from_dict({}).run.compile == "auto"
    short = Scene.from_dict({"run": {"steps": 100}})
    long = Scene.from_dict({"run": {"steps": scene_module.COMPILE_AUTO_STEPS}})
    assert not short.run.compiled() and long.run.compiled()
    assert short.run.rng_kind() == "torch" and long.run.rng_kind() == "counter"
    monkeypatch.setattr(scene_module, "COMPILE_AUTO_STEPS", 30)
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 3}, "run": {"steps": 20, "seed": 1}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert checkpoint.load(tmp_path / "r" / "checkpoint.pt")["compiled"] is False
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--steps", "40", "--resume", "--quiet"]) == 0
    st = checkpoint.load(tmp_path / "r" / "checkpoint.pt")
    assert st["step"] == 40 and st["compiled"] is False and st["counter_rng"] is None
    assert st["md_compiled"] is False


def test_compile_auto_compiles_the_rods_md_alone_in_mid_length_runs(tmp_path, monkeypatch):
    """run.compile: auto compiles the rods' MD substeps alone from COMPILE_MD_AUTO_STEPS steps on,
    and the whole step from COMPILE_AUTO_STEPS on; true and false apply to both. A resume keeps the
    MD decision of its start; a checkpoint without it (older) takes the kernels' decision."""
    import engine.core.scene as scene_module
    from engine import Scene, Simulation
    n_md, n_all = scene_module.COMPILE_MD_AUTO_STEPS, scene_module.COMPILE_AUTO_STEPS
    assert 1 < n_md < n_all
    rods = {"box": {"cells": [16, 16, 6]}, "boundaries": {"walls": True}, "fluid": {"rule": "at", "n0": 3},
            "rods": {"enabled": True, "phi": 0.2, "radius": 1.5, "aspect_ratio": 2.5, "confinement": "constraint"}}
    for steps, compile_, kernels, md in ((n_md - 1, "auto", False, False), (n_md, "auto", False, True),
                                         (n_all, "auto", True, True), (n_all, False, False, False),
                                         (10, True, True, True)):
        sc = Scene.from_dict({**rods, "run": {"steps": steps, "compile": compile_}})
        assert (sc.run.compiled(), sc.run.md_compiled() or sc.run.compiled()) == (kernels, md)
        sim = Simulation(sc)         # nothing compiles before the first step
        assert (sim.compiled, sim.md_compiled, sim.rod_integrator._compiled) == (kernels, md, md)
        assert sim.state_dict()["md_compiled"] is md
        # `mpcd plan` says what the run compiles
        text = compile_plan(sc).describe().splitlines()[-2]
        assert text.startswith("compilation: " + ("all kernels and the rods' MD" if kernels else
                                                  "the rods' MD substeps alone" if md else "none, eager"))
    assert compile_plan(Scene.from_dict({"run": {"steps": 10}})).to_dict()["compilation"] == \
        f"none, eager (run.compile auto, 10 steps < {n_all})"
    one = Scene.from_dict({"box": {"cells": [16, 16, 16]}, "rods": {"enabled": True, "count": 1, "radius": 1.5, "aspect_ratio": 2.5},
                           "run": {"steps": n_md}})      # one free rod: no MD kernel to compile
    assert compile_plan(one).compilation == f"none, eager (run.compile auto, {n_md} steps < {n_all})"
    assert not getattr(Simulation(one).rod_integrator, "_compiled", False)
    sc = Scene.from_dict({**rods, "run": {"steps": 10}})
    assert Simulation(sc, compiled=False, md_compiled=True).rod_integrator._compiled
    assert Simulation(sc, compiled=True, md_compiled=False).md_compiled     # compiled kernels: MD too
    # the resume keeps the start's MD decision (a fluid scene: the decision only, nothing compiles)
    monkeypatch.setattr(scene_module, "COMPILE_MD_AUTO_STEPS", 30)
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 3}, "run": {"steps": 20, "seed": 1}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--steps", "40", "--resume", "--quiet"]) == 0
    st = checkpoint.load(tmp_path / "r" / "checkpoint.pt")
    assert st["step"] == 40 and st["md_compiled"] is False and st["compiled"] is False
    # an older checkpoint without the MD decision: the MD followed the kernels
    st.pop("md_compiled")
    checkpoint.save(st, tmp_path / "r" / "checkpoint.pt")
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--steps", "50", "--resume", "--quiet"]) == 0
    st = checkpoint.load(tmp_path / "r" / "checkpoint.pt")
    assert st["step"] == 50 and st["md_compiled"] is False


def test_three_segments_equal_one_run_with_walls(tmp_path):
    """A run in three segments (--steps 7, 14, then the rest, each resumed from its checkpoint)
    equals one uninterrupted run bit for bit on CPU, including the no-slip ghosts' time-averaged
    near-wall flow, which the checkpoint carries."""
    scene = {"box": {"cells": [4, 4, 5]}, "fluid": {"rule": "at", "n0": 5, "dt": 0.1},
             "boundaries": {"walls": {"enabled": True, "ghosts": "mirror"},
                            "body_force": {"kind": "uniform", "g": [0.01, 0.0, 0.0]}},
             "observables": {"every": 2, "temperature": True},
             "run": {"steps": 21, "seed": 9, "dtype": "float64"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    assert main(["run", str(p), "--out", str(tmp_path / "one"), "--quiet"]) == 0
    seg = tmp_path / "seg"
    assert main(["run", str(p), "--out", str(seg), "--steps", "7", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(seg), "--steps", "14", "--resume", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(seg), "--resume", "--quiet"]) == 0
    a = checkpoint.load(tmp_path / "one" / "checkpoint.pt")
    b = checkpoint.load(seg / "checkpoint.pt")
    assert a["step"] == b["step"] == 21
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])
    assert a["wall_flow"] is not None and torch.equal(a["wall_flow"], b["wall_flow"])
    with h5py.File(seg / "trajectory.h5") as h5, h5py.File(tmp_path / "one" / "trajectory.h5") as h1:
        assert list(h5["observables/temperature/step"][:]) == list(h1["observables/temperature/step"][:])
        assert (h5["observables/temperature/value"][:] == h1["observables/temperature/value"][:]).all()


def test_until_ends_a_segment_partial_and_resume_completes(tmp_path):
    """`mpcd run --until N` stops at step N with status partial (the H5MD is not complete), exit 0;
    the next --resume call completes the run, equal to an uninterrupted one."""
    scene = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 5, "dt": 0.1},
             "observables": {"every": 2, "temperature": True}, "run": {"steps": 12, "seed": 4, "dtype": "float64"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(scene))
    out = tmp_path / "seg"
    assert main(["run", str(p), "--out", str(out), "--until", "5", "--quiet"]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "partial" and meta["step"] == 5
    with h5py.File(out / "trajectory.h5") as h5:
        assert not h5["h5md"].attrs["complete"]
    assert main(["run", str(p), "--out", str(out), "--resume", "auto", "--until", "9", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(out), "--resume", "auto", "--quiet"]) == 0
    assert main(["run", str(p), "--out", str(tmp_path / "one"), "--quiet"]) == 0
    a, b = checkpoint.load(out / "checkpoint.pt"), checkpoint.load(tmp_path / "one" / "checkpoint.pt")
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert torch.equal(a["x"], b["x"]) and torch.equal(a["v"], b["v"])


def test_bench_leaves_out_the_steps_in_which_torch_compile_built_a_graph(monkeypatch):
    """engine.bench.timed_steps: a step in which a graph was compiled (a one-off that read as an
    80 ms repair_overlaps in the small slit) is left out and replaced, so the figure is the
    steady step; the count of left-out steps is reported."""
    import types
    import engine.bench as B
    built = {"n": 0}
    monkeypatch.setattr(B, "compiled_graphs", lambda: built["n"])

    clock = {"t": 0.0}                 # a fake clock: a step takes 1 ms, a step that builds a graph 1 s
    monkeypatch.setattr(B.time, "perf_counter", lambda: clock["t"])

    class FakeSim:
        device = types.SimpleNamespace(type="cpu")

        def __init__(self, late):
            self.steps, self.late = 0, late

        def step(self):
            self.steps += 1
            if self.steps in self.late:              # a graph built in this step, which takes long
                built["n"] += 1
                clock["t"] += 1.0
            else:
                clock["t"] += 0.001

        def step_timed(self, t):
            t0 = B.time.perf_counter()
            self.step()
            t["op"] = t.get("op", 0.0) + B.time.perf_counter() - t0

    sim = FakeSim({3, 7})
    wall, timings, kept, left_out = B.timed_steps(sim, 10, breakdown=True)
    assert (kept, left_out, sim.steps) == (10, 2, 12)
    # the two slow steps are not in the figure: exactly ten 1-ms steps
    assert wall == pytest.approx(0.010) and timings["op"] == pytest.approx(0.010)
    sim = FakeSim(set(range(1, 100)))                       # compiling every step: gives up, says so
    assert B.timed_steps(sim, 10)[2:] == (0, 30)


def test_progress_leaves_the_first_step_out_of_the_rate(monkeypatch, capsys):
    """The first step of a simulation compiles what run.compile asks for (minutes): the progress
    line reports its duration and what it compiled, and the rate and the time left come from the
    steps after it. Later calls (a run's chunks between checkpoints) count all their steps."""
    import engine.core.simulation as simulation_module
    clock = [0.0]
    monkeypatch.setattr(simulation_module.time, "perf_counter", lambda: clock[0])

    def sim_with_slow_first_step():      # a first step of 100 s, then 2 s each
        sim = Simulation(Scene.from_dict({"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 3},
                                          "run": {"steps": 10, "compile": False}}))
        real = sim.step

        def step():
            real()
            clock[0] += 100.0 if sim.step_count == 1 else 2.0
        sim.step = step
        return sim

    sim = sim_with_slow_first_step()
    sim.run(5, progress=True)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "step 1 (production 1/10; this call 1/5) took 100.0 s"
    # reported after more than 5 s: step 4 at 106 s, then the last step: 0.5 steps/s, not 4/106
    assert err[1].startswith("step 4 (production 4/10; this call 4/5) 0.5 steps/s") and err[1].endswith(" 2 s left")
    assert err[2].startswith("step 5 (production 5/10; this call 5/5) 0.5 steps/s") and err[2].endswith(" 0 s left")
    sim.run(2, progress=True)            # a later call: all its steps count
    assert capsys.readouterr().err.splitlines()[-1].startswith("step 7 (production 7/10; this call 2/2) 0.5 steps/s")
    sim = sim_with_slow_first_step()
    sim.compiled = True                  # the line names what the first step compiled
    sim.run(1, progress=True)
    assert capsys.readouterr().err.strip() == "step 1 (production 1/10; this call 1/1) took 100.0 s (compiling the kernels)"
