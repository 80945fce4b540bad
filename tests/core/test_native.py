"""The native kernels (engine/native, plain C through ctypes) give what their torch implementations
give, bit for bit; the library is built wherever a C compiler is (setup.py's optional extension).
"""
import os
import shutil
import subprocess
import sys

import pytest
import torch

from engine import native


def test_the_native_library_is_built_where_a_compiler_is():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler on this machine: the torch path runs (said once)")
    assert native.available(), "`pip install` should have built engine/native/_native*.so"


@pytest.mark.parametrize("case", ["random", "nearly sorted", "one cell", "every cell once", "empty", "one key"])
def test_cell_order_is_the_stable_sort(case):
    g = torch.Generator().manual_seed(7)
    n_keys = 1000
    keys = {"random": lambda: torch.randint(0, n_keys, (50_000,), generator=g),
            "nearly sorted": lambda: (torch.arange(50_000) // 50 + torch.randint(-3, 4, (50_000,), generator=g)).clamp(0, n_keys - 1),
            "one cell": lambda: torch.full((5000,), 17, dtype=torch.int64),
            "every cell once": lambda: torch.randperm(n_keys, generator=g),
            "empty": lambda: torch.zeros(0, dtype=torch.int64),
            "one key": lambda: torch.tensor([999])}[case]()
    perm = native.cell_order(keys, n_keys)
    assert perm.dtype == torch.int64 and torch.equal(perm, torch.sort(keys, stable=True).indices)


def test_cell_order_refuses_a_key_out_of_range():
    if not native.available():
        pytest.skip("the torch path sorts any key")
    with pytest.raises(ValueError, match="outside"):
        native.cell_order(torch.tensor([0, 5, 3]), 5)


def test_without_the_library_the_torch_path_gives_the_same_run(tmp_path):
    """MPCD_NATIVE=0 (the state of a machine without a compiler): a sorted SRD run is bit-identical
    to the run with the native sort."""
    code = ("import sys, torch; torch.set_num_threads(1); from engine import Scene, Simulation, native;"
            "sc = Scene.from_dict({'box': {'cells': [6, 7, 8]}, 'fluid': {'rule': 'at', 'n0': 7},"
            " 'run': {'sort_every': 2, 'seed': 4, 'compile': False}});"
            "sim = Simulation(sc); sim.run(7); torch.save({'x': sim.x_fluid.clone(), 'v': sim.v_fluid.clone(),"
            " 'native': native.available()}, sys.argv[1])")
    out = {}
    for flag in ("1", "0"):
        p = tmp_path / f"{flag}.pt"
        subprocess.run([sys.executable, "-W", "ignore", "-c", code, str(p)], check=True,
                       env={**os.environ, "MPCD_NATIVE": flag})
        out[flag] = torch.load(p, weights_only=True)
    assert not out["0"]["native"]
    assert torch.equal(out["1"]["x"], out["0"]["x"]) and torch.equal(out["1"]["v"], out["0"]["v"])


def test_the_plan_says_which_operations_run_in_c():
    """`mpcd plan` names the C passes on a CPU (Operation.how), and none on a scene for a GPU."""
    from engine import Scene
    from engine.core.plan import compile_plan
    d = {"box": {"cells": [12, 12, 6]}, "boundaries": {"walls": {"enabled": True}},
         "fluid": {"rule": "at_a", "n0": 4}, "rods": {"enabled": True, "count": 2, "radius": 1.0, "aspect_ratio": 2.0},
         "run": {"compile": False}}
    plan = compile_plan(Scene.from_dict(d))
    how = {op.name: op.how() for op in plan.ops}
    if native.available():
        assert "rod_bounce.c" in how["bounce_back_rods"] and "rod_bounce.c" in how["repair_overlaps"]
        assert "cell_sums.c" in how["collide_at_a"] and "cell_order.c" in how["sort_by_cell"]
        assert "runs as: one C pass" in plan.describe()
        assert "rod_md.c" in how["rod_md"]
        d2 = {**d, "rods": {**d["rods"], "confinement": "harmonic"}}     # a one-body force: the torch substeps
        assert not {op.name: op.how() for op in compile_plan(Scene.from_dict(d2)).ops}["rod_md"]
    else:
        assert not any(how.values())
    d["run"]["device"] = "cuda"
    gpu = Scene.from_dict(d)
    assert not any(op.how() for op in compile_plan(gpu).ops)
