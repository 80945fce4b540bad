"""`mpcd run` never leaves a result that looks complete, and bad input is one line with exit 2:
locks, resume against an edited scene, moving another scene's run aside, checkpoint fallback,
full disks, unwritable paths, start-up signals, scene-file and command-line errors."""
import errno
import json
import os
import subprocess
import sys
import time

import pytest
import yaml

from engine.core import checkpoint
from engine.cli import main

SCENE = {"box": {"cells": [4, 4, 4]}, "fluid": {"rule": "at", "n0": 5, "dt": 0.1},
         "observables": {"every": 2, "temperature": True},
         "run": {"steps": 20, "checkpoint_every": 10, "seed": 3, "dtype": "float64"}}


def _scene(tmp_path, **run):
    d = json.loads(json.dumps(SCENE))
    d["run"].update(run)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def _one_line_exit_2(capsys, args, *needles):
    try:
        rc = main(args)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, (args, rc, err)
    for n in needles:
        assert n in err, (n, err)
    return err


def _meta(out):
    return json.loads((out / "run.json").read_text())


def test_resume_with_an_edited_scene_is_refused_naming_the_fields(tmp_path, capsys):
    p, out = _scene(tmp_path), tmp_path / "r"
    assert main(["run", str(p), "--out", str(out), "--steps", "10", "--quiet"]) == 0
    d = yaml.safe_load(p.read_text())
    d["fluid"].update(rule="srd", dt=0.05)
    p.write_text(yaml.safe_dump(d))
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(out), "--resume", "--quiet"], "fluid.dt", "fluid.rule")
    assert _meta(out)["status"] == "complete" and _meta(out)["scene"]["fluid"]["rule"] == "at"


def test_resume_auto_moves_another_scenes_run_aside(tmp_path, capsys):
    p, out = _scene(tmp_path), tmp_path / "r"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    old_h5 = (out / "trajectory.h5").read_bytes()
    p2 = _scene(tmp_path, seed=4)
    assert main(["run", str(p2), "--out", str(out), "--resume", "auto", "--quiet"]) == 0
    assert "moved it aside" in capsys.readouterr().err
    assert (out / "previous" / "1" / "trajectory.h5").read_bytes() == old_h5
    assert _meta(out / "previous" / "1")["seed"] == 3 and _meta(out)["seed"] == 4


def test_resume_auto_falls_back_to_the_previous_checkpoint(tmp_path, capsys):
    p, out = _scene(tmp_path, steps=30), tmp_path / "r"
    assert main(["run", str(p), "--out", str(out), "--steps", "20", "--quiet"]) == 0
    assert checkpoint.load(out / "checkpoint.prev.pt")["step"] == 10
    (out / "checkpoint.pt").write_bytes(b"\0" * 100)             # corrupt the newest one
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(out), "--resume", "--quiet"], "checkpoint.pt")
    assert main(["run", str(p), "--out", str(out), "--resume", "auto", "--quiet"]) == 0
    assert "resuming from the one before it" in capsys.readouterr().err
    assert checkpoint.load(out / "checkpoint.pt")["step"] == 30 and _meta(out)["status"] == "complete"


def test_a_complete_run_is_not_overwritten_without_force(tmp_path, capsys):
    p, out = _scene(tmp_path), tmp_path / "r"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(out), "--quiet"], "--force")
    assert main(["run", str(p), "--out", str(out), "--force", "--quiet"]) == 0


def test_two_runs_on_one_directory(tmp_path):
    """The second `mpcd run` on a locked directory exits 2 with one line, whatever the first is
    doing; the first run is unaffected (here stopped by SIGTERM, which checkpoints its step)."""
    import signal
    # compile: false, or auto would compile this long run (minutes on a CI core) before it steps
    p, out = _scene(tmp_path, steps=10 ** 7, checkpoint_every=0, compile=False), tmp_path / "r"
    cmd = [sys.executable, "-m", "engine.cli", "run", str(p), "--out", str(out), "--quiet"]
    first = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(600):
            if (out / "run.json").exists():
                break
            time.sleep(0.05)
        second = subprocess.run(cmd, capture_output=True, text=True)
        assert second.returncode == 2 and len(second.stderr.strip().splitlines()) == 1
        assert "in use by another `mpcd run`" in second.stderr
        assert first.poll() is None                     # the first is still running
    finally:
        first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=300) == 128 + signal.SIGTERM
    meta = _meta(out)
    assert meta["status"] == "failed" and "SIGTERM" in meta["message"]
    assert checkpoint.load(out / "checkpoint.pt")["step"] == meta["step"] > 0


def test_disk_full_is_one_line_and_the_run_is_failed(tmp_path, capsys, monkeypatch):
    p, out = _scene(tmp_path), tmp_path / "r"
    real = checkpoint.save

    def full(state, path):
        if state["step"] >= 20:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(state, path)
    monkeypatch.setattr(checkpoint, "save", full)
    err = _one_line_exit_2(capsys, ["run", str(p), "--out", str(out), "--quiet"], "disk full")
    assert "checkpoint.pt" in err
    assert _meta(out)["status"] == "failed" and "disk full" in _meta(out)["message"]
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]
    assert checkpoint.load(out / "checkpoint.prev.pt")["step"] == 10     # the last good state


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_directory(tmp_path, capsys):
    p, ro = _scene(tmp_path), tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(ro / "r"), "--quiet"], "Permission denied")


def test_bad_output_paths_and_options(tmp_path, capsys):
    p = _scene(tmp_path)
    (tmp_path / "file").write_text("x")
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(tmp_path / "file" / "r"), "--quiet"], "file")
    _one_line_exit_2(capsys, ["run", str(p), "--out", "", "--quiet"], "--out")
    for bad in ("-1", "0", "100000"):
        _one_line_exit_2(capsys, ["run", str(p), "--out", str(tmp_path / "t"), "--threads", bad], "--threads")
    _one_line_exit_2(capsys, ["bench", "--warmup", "-3"], "--warmup")
    _one_line_exit_2(capsys, ["validate", "eos", "--dt", "nan"], "--dt")
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("content, needle", [
    (b"", "empty"), (b"# only a comment\n", "empty"), (b"\x00\x01\x02binary", "NUL"),
    ("box: {cells: [4, 4, 4]}\n".encode("utf-16"), "UTF-8"), (b"box: {cells: [4, 4\n", "valid YAML"),
    (b"box: {cells: [4, 4, 4]}\nbox: {cells: [5, 5, 5]}\n", "duplicate"),
    (b"box: {cells: [8, 8, a]}\n", "box.cells[2]"), (b"box: {cells: [8, 8, null]}\n", "box.cells[2]"),
    (b"run: {seed: 1180591620717411303424}\n", "run.seed"), (b"fluid: {n0: 0.0001}\nbox: {cells: [4, 4, 4]}\n", "fluid.n0"),
    (b"fluid: {dt: 1000000.0}\n", "fluid.dt"), (b"boundaries: {lees_edwards: {shear_rate: 1.0e6}}\n", "shear_rate"),
    # a body force whose kick per step is 5 thermal speeds: refused before the run (the health
    # check would stop it at step 40)
    (b"boundaries: {body_force: {kind: uniform, g: [50.0, 0, 0]}}\n", "boundaries.body_force.g: must be at most 1 in"),
    # rods that leave no room for the fluid: blamed on the rods, not on fluid.n0
    (b"box: {cells: [20, 20, 3]}\nboundaries: {walls: true}\nrods: {enabled: true, count: 200, radius: 1.5, "
     b"aspect_ratio: 2, confinement: constraint}\n", "rods.count: must be small enough to leave room for the fluid"),
])
def test_bad_scene_files_are_one_line(tmp_path, capsys, content, needle):
    p = tmp_path / "bad.yaml"
    p.write_bytes(content)
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(tmp_path / "r"), "--quiet"], needle)
    assert not (tmp_path / "r").exists() or not (tmp_path / "r" / "run.json").exists()
    _one_line_exit_2(capsys, ["plan", str(tmp_path)], "directory")


def test_corrupt_trajectory_and_run_json_on_resume(tmp_path, capsys):
    p, out = _scene(tmp_path, steps=30), tmp_path / "r"
    assert main(["run", str(p), "--out", str(out), "--steps", "20", "--quiet"]) == 0
    good = (out / "trajectory.h5").read_bytes()
    (out / "trajectory.h5").write_bytes(b"garbage" * 100)
    _one_line_exit_2(capsys, ["run", str(p), "--out", str(out), "--resume", "--quiet"], "trajectory.h5")
    assert _meta(out)["status"] == "complete"                    # not rewritten to running
    (out / "trajectory.h5").write_bytes(good)
    (out / "run.json").write_text("{not json")
    assert main(["run", str(p), "--out", str(out), "--resume", "--quiet"]) == 0
    assert _meta(out)["status"] == "complete" and _meta(out)["step"] == 30


def test_health_check_runs_before_complete(tmp_path, capsys):
    """A run-away shorter than run.check_every still ends failed, not complete."""
    d = {"box": {"cells": [6, 6, 6]}, "fluid": {"rule": "srd", "n0": 5},
         "boundaries": {"body_force": {"kind": "uniform", "g": [0.5, 0, 0]}},
         "run": {"steps": 60, "check_every": 1000}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 1
    assert _meta(tmp_path / "r")["status"] == "failed" and "temperature" in _meta(tmp_path / "r")["message"]


def test_sigint_during_start_up_is_one_line(tmp_path, capsys, monkeypatch):
    import signal

    import engine.core.simulation as simulation
    p = _scene(tmp_path)
    real = simulation.Simulation.__init__

    def interrupted(self, *a, **k):
        os.kill(os.getpid(), signal.SIGINT)
        real(self, *a, **k)
    monkeypatch.setattr(simulation.Simulation, "__init__", interrupted)
    before = signal.getsignal(signal.SIGINT)   # default_int_handler; SIG_IGN in a background job
    rc = main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 128 + signal.SIGINT and len(err.splitlines()) == 1 and "SIGINT" in err
    assert signal.getsignal(signal.SIGINT) is before          # the handler of the caller is back


@pytest.mark.parametrize("built, count, device, needle", [
    (False, 0, "cuda", "run.device: must be cpu with this torch build, which has no CUDA"),
    (True, 0, "cuda", "run.device: must be cpu here (this machine has no usable CUDA device)"),
    (True, 2, "cuda:2", "run.device: must be cpu or cuda:0 … cuda:1 (this machine has 2 CUDA device(s))"),
    (True, 2, "cuda:x", "run.device: must be cpu, cuda or cuda:N"),
])
def test_a_device_the_machine_lacks_is_one_line_before_anything_is_allocated(tmp_path, capsys, monkeypatch,
                                                                             built, count, device, needle):
    """run.device of a scene file (and --device, named as such) that this torch build or this
    machine does not have: one line, exit 2, no run directory written. The build and the device
    count are patched so that every branch runs on any machine."""
    import torch
    monkeypatch.setattr(torch.backends.cuda, "is_built", lambda: built)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: count > 0)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: count)
    out = tmp_path / "r"
    _one_line_exit_2(capsys, ["run", str(_scene(tmp_path, device=device)), "--out", str(out), "--quiet"], needle)
    assert not (out / "run.json").exists()
    _one_line_exit_2(capsys, ["run", str(_scene(tmp_path)), "--out", str(out), "--device", device, "--quiet"],
                     needle.replace("run.device", "--device"))
    from engine import Scene, Simulation
    from engine.core.errors import InputError
    with pytest.raises(InputError, match="run.device"):
        Simulation(Scene.from_dict({**SCENE, "run": {**SCENE["run"], "device": device}}))


def test_a_paused_run_records_its_wall_time_without_the_pause(tmp_path):
    """A run stopped with SIGSTOP for 2.5 s and continued: its segment in run.json has the pause
    (`paused_s`, to within the pause clock's tick and the signals' delivery) and the wall time
    without it (`wall_running_s` = wall_s - paused_s); the CPU time does not count the pause."""
    import signal
    p, out = _scene(tmp_path, steps=10 ** 7, checkpoint_every=0, compile=False), tmp_path / "r"
    run = subprocess.Popen([sys.executable, "-m", "engine.cli", "run", str(p), "--out", str(out), "--quiet",
                            "--threads", "1"],
                           stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(600):
            if (out / "run.json").exists():
                break
            time.sleep(0.05)
        time.sleep(0.5)
        run.send_signal(signal.SIGSTOP)
        time.sleep(2.5)
        run.send_signal(signal.SIGCONT)
        time.sleep(1.0)
    finally:
        run.send_signal(signal.SIGCONT)
        run.send_signal(signal.SIGTERM)
    assert run.wait(timeout=300) == 128 + signal.SIGTERM
    seg = _meta(out)["segments"][-1]
    assert 2.2 <= seg["paused_s"] <= 3.2, seg
    assert seg["wall_running_s"] == pytest.approx(seg["wall_s"] - seg["paused_s"])
    assert seg["cpu_s"] <= seg["wall_running_s"] + 0.5, seg
