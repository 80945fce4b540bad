"""The plan's memory estimate (`mpcd plan`, and the check `mpcd run` makes before allocating)
against the peak memory a run really takes: the high-water mark of the process's resident set
during the run, less the resident set before the simulation is built. Each scene runs in its own
process. Scenes: plain SRD, the extended rule, a profile whose samples dominate, and a slit with
rods. The estimate holds the peak within 25 % (measured on the 2-core EPYC VM: 0.98-1.11 of the
estimate over repeated runs)."""
import json
import os
import subprocess
import sys
import textwrap

import pytest

PROBE = textwrap.dedent('''
    import json, sys
    import torch, yaml
    torch.set_num_threads(1)
    from engine import Scene, Simulation
    from engine.core.plan import compile_plan
    sc = Scene.from_dict(yaml.safe_load(sys.argv[1]))

    def status(key):
        for line in open("/proc/self/status"):
            if line.startswith(key):
                return int(line.split()[1]) * 1024

    base = status("VmRSS")
    open("/proc/self/clear_refs", "w").write("5")      # reset the high-water mark to now
    sim = Simulation(sc)
    sim.run(sc.run.equilibration + sc.run.steps, progress=False)
    print(json.dumps({"estimate": compile_plan(sc).memory_bytes(), "peak": status("VmHWM") - base}))
''')

SCENES = {
    "srd": {"box": {"cells": [40, 40, 40]}, "fluid": {"rule": "srd", "n0": 10}, "run": {"steps": 6}},
    "extended": {"box": {"cells": [40, 40, 40]}, "fluid": {"rule": "extended", "n0": 10}, "run": {"steps": 4}},
    "profile": {"box": {"cells": [16, 16, 16]}, "fluid": {"rule": "at", "n0": 10},
                "observables": {"every": 1, "temperature": True,
                                "profiles": [{"quantity": "vx", "axis": "y", "bins": 100000}]},
                "run": {"steps": 120}},
    "rods": {"box": {"cells": [60, 60, 6]}, "boundaries": {"walls": {"enabled": True, "ghosts": "thermal"}},
             "fluid": {"rule": "at", "n0": 30, "dt": 0.1},
             "rods": {"enabled": True, "phi": 0.4, "radius": 1.5, "aspect_ratio": 3.25, "B1": 0.11,
                      "confinement": "constraint", "trajectory_every": 2},
             "run": {"steps": 20}},
}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
@pytest.mark.parametrize("name", sorted(SCENES))
def test_the_estimate_holds_the_measured_peak_within_25_percent(name):
    import yaml
    result = subprocess.run([sys.executable, "-c", PROBE, yaml.safe_dump(SCENES[name])], capture_output=True,
                            text=True, timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert result.returncode == 0, result.stderr[-2000:]
    r = json.loads(result.stdout.strip().splitlines()[-1])
    print(name, r["peak"] / r["estimate"])
    assert 0.75 <= r["peak"] / r["estimate"] <= 1.25, (name, r)
