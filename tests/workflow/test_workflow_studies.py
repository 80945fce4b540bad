"""The issue-6 study targets (workflow/rules/studies.smk): `error_vs_runtime` and `stability`
dry-run to one job per group/case plus the report, and the workflow passes --lint."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def snakemake(workdir, *args):
    return subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                           "--directory", str(workdir), "--configfile", str(ROOT / "config" / "config.yaml"),
                           "--cores", "1", "--nolock", *args],
                          capture_output=True, text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})


def job_counts(text):
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", text, re.M)}


@pytest.mark.parametrize("target, group_rule, module, names", [
    ("error_vs_runtime", "error_vs_runtime_group", "studies.error_vs_runtime", "GROUPS"),
    ("stability", "stability_case", "studies.stability_suite", "SUITE"),
])
def test_study_target_dry_run_lists_one_job_per_group(tmp_path, target, group_rule, module, names):
    result = snakemake(tmp_path, "-n", target)
    assert result.returncode == 0, result.stderr[-2000:]
    counts = job_counts(result.stdout)
    import importlib
    expected = len(getattr(importlib.import_module(module), names))   # the workflow's list equals the script's
    assert counts[group_rule] == expected and counts[target] == 1
    assert not (tmp_path / "results" / "studies").exists()


def test_workflow_lint_is_clean():
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(ROOT), "--lint", "--nolock"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "Congratulations" in result.stdout + result.stderr


@pytest.mark.parametrize("keep", [True, False])
def test_simulate_resumes_and_drops_checkpoints_only_when_asked(tmp_path, keep):
    """Every simulation job runs `mpcd run --resume auto` (a retry continues from the killed
    job's checkpoint); keep_checkpoints: false deletes checkpoint.pt after a complete run only."""
    result = snakemake(tmp_path, "-n", "-p", "--config", f"keep_checkpoints={keep}")
    assert result.returncode == 0, result.stderr[-2000:]
    cmds = [line for line in result.stdout.splitlines() if " run " in line and "--resume auto" in line]
    assert cmds, result.stdout[-2000:]
    # mpcd comes from the job's environment, never from an absolute path of this checkout
    assert all(" mpcd run " in c and "/bin/mpcd" not in c for c in cmds), cmds[:2]
    for c in cmds:
        assert ("&& rm -f" in c and c.endswith("/checkpoint.prev.pt") and "/checkpoint.pt " in c) != keep
