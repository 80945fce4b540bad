import os
import sys

import pytest
import torch


def _test_threads() -> int:
    """Intra-op threads of a test process: MPCD_TEST_THREADS if set (1 when the machine is busy),
    else the cores shared among the pytest-xdist workers (make test runs two), at most 2. Two
    spinning threads on a loaded core pair run the small boxes here 10-20x slower, so workers
    must not oversubscribe the cores; tests of the threaded paths set their own counts."""
    if "MPCD_TEST_THREADS" in os.environ:
        return int(os.environ["MPCD_TEST_THREADS"])
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    return max(1, min(2, (os.cpu_count() or 1) // max(1, workers)))


torch.set_num_threads(_test_threads())
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture
def make_scene():
    from engine import Scene

    def _make(rule="at", cells=(6, 6, 6), n0=8, dt=0.1, dtype="float64", seed=3, **extra):
        d = {"box": {"cells": list(cells)}, "fluid": {"rule": rule, "n0": n0, "dt": dt},
             "run": {"dtype": dtype, "seed": seed}}
        for k, v in extra.items():
            if k in d and isinstance(v, dict):
                d[k].update(v)
            else:
                d[k] = v
        return Scene.from_dict(d)
    return _make


@pytest.fixture
def one_run_and_two_segments(tmp_path):
    """run(scene_dict, until) -> (checkpoint of one uninterrupted `mpcd run`, checkpoint of the same
    scene run to step `until`, then resumed with --resume auto), after `mpcd plan` of the scene."""
    import yaml

    from engine.cli import main
    from engine.core import checkpoint

    def run(scene, until):
        p = tmp_path / "s.yaml"
        p.write_text(yaml.safe_dump(scene))
        assert main(["plan", str(p)]) == 0
        assert main(["run", str(p), "--out", str(tmp_path / "one"), "--quiet"]) == 0
        assert main(["run", str(p), "--out", str(tmp_path / "seg"), "--until", str(until), "--quiet"]) == 0
        assert main(["run", str(p), "--out", str(tmp_path / "seg"), "--resume", "auto", "--quiet"]) == 0
        return checkpoint.load(tmp_path / "one" / "checkpoint.pt"), checkpoint.load(tmp_path / "seg" / "checkpoint.pt")
    return run
