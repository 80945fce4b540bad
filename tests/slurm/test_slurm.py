"""The workflow through a real Slurm (tests/slurm/up.sh brings up a single-node cluster from the
OS packages; `make slurm-test` runs this). Skipped unless MPCD_SLURM=1 and `sinfo` answers."""
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _slurm_up():
    if os.environ.get("MPCD_SLURM") != "1" or not shutil.which("sinfo"):
        return False
    return subprocess.run(["sinfo", "-h"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _slurm_up(), reason="needs MPCD_SLURM=1 and a Slurm cluster (tests/slurm/up.sh)")
def test_workflow_through_slurm_with_a_time_limit_kill_and_resumed_retry(tmp_path):
    log = tmp_path / "snakemake.log"
    work = tmp_path / "work"
    work.mkdir()
    r = subprocess.run(["bash", str(ROOT / "tests/slurm/run.sh"), str(log)], env={**os.environ, "WORK": str(work)},
                       capture_output=True, text=True, timeout=1800)
    text = log.read_text()
    assert r.returncode == 0, text[-3000:]
    sbatch = [ln for ln in text.splitlines() if ln.startswith("sbatch call:")]
    assert any("-p gpu -t 1 --mem 1000" in ln and "simulate_segment" in ln for ln in sbatch)
    assert "SLURM status is: 'TIMEOUT'" in text                       # a job hit its time limit
    assert any("--attempt 2" in ln and "-t 2" in ln for ln in sbatch)  # its retry, with 2x the time
    run = next((work / "runs/ci_slurm").glob("*/seed~1"))
    meta = json.loads((run / "run.json").read_text())
    assert meta["status"] == "complete" and meta["step"] == 6000
    killed = [p for p in (work / ".snakemake/slurm_logs").rglob("*.log") if "DUE TO TIME LIMIT" in p.read_text()]
    assert killed, "no job log shows the time-limit kill"
    # the retry continued from the checkpoint the SIGTERM left, in the middle of segment 1
    logs = "".join(p.read_text() for p in (work / "results/logs/ci_slurm/simulate").glob("*.log"))
    steps = [int(m) for m in re.findall(r"mpcd: resumed \S+ at step (\d+)", logs)]
    assert any(0 < k < 4000 for k in steps), logs
    assert (work / "results/tables/ci_slurm_runs.csv").exists() and (work / "results/tables/ci_slurm_points.csv").exists()
    assert re.search(r"Finished jobid: \d+ \(Rule: all\)", text)
