import os
import sys

import pytest
import torch

# MPCD_TEST_THREADS=1 when the machine is busy: two spinning threads on a loaded core pair run
# the small boxes here 10-20x slower
torch.set_num_threads(int(os.environ.get("MPCD_TEST_THREADS", min(2, os.cpu_count() or 1))))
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
