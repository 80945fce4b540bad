"""CI: the tiny end-to-end study config/ci.yaml (2 grid points x 2 seeds, 240 steps) through
simulate -> analyse -> aggregate -> figures; the tables have their columns, every run has a
state, and a second run has nothing to do."""
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from analysis.states import OUTCOMES, UNDECIDED

# one xdist worker runs this module (`make test` runs pytest -n 2): its module fixture is set up once
pytestmark = pytest.mark.xdist_group("test_workflow_ci")

ROOT = Path(__file__).resolve().parents[2]
STATES = set(OUTCOMES)          # the six states or undecided (with its reason)
RUN_COLUMNS = ["point", "seed", "grid.alpha", "grid.phi", "grid.chi", "n_rods", "n_snapshots", "phi_box",
               "swim_speed", "swim_speed_err", "largest_cluster_fraction", "largest_cluster_fraction_err",
               "phi_loc_std", "feature_cv_zero_crossings", "feature_ek_peak", "state", "confidence", "state_reason"]
POINT_COLUMNS = ["point", "grid.alpha", "grid.phi", "grid.chi", "n_seeds", "state", "state_agreement", "states",
                 "swim_speed_mean", "swim_speed_std", "swim_speed_sem", "largest_cluster_fraction_mean"]


def snakemake(workdir, *args):
    return subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                           "--directory", str(workdir), "--configfile", str(ROOT / "config" / "ci.yaml"),
                           "--cores", "2", *args], capture_output=True, text=True, timeout=600,
                          env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})


@pytest.fixture(scope="module")
def ci_run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("ci_workflow")
    result = snakemake(workdir)
    assert result.returncode == 0, result.stderr[-3000:]
    return workdir


def test_run_table_has_one_row_per_run_with_a_state(ci_run):
    runs = pd.read_parquet(ci_run / "results/tables/ci_runs.parquet")
    assert len(runs) == 4                                  # 2 grid points x 2 seeds
    assert set(RUN_COLUMNS) <= set(runs.columns)
    assert runs["state"].isin(STATES).all() and runs["state_reason"].str.len().gt(0).all()
    undecided = runs["state"] == UNDECIDED
    assert runs.loc[undecided, "undecided_reason"].str.len().gt(0).all()
    # what config/ci.yaml is known to produce: 240 steps from the start leave the rods' velocities
    # correlated beyond l_S by the start (C̃_v [l_S, 2 l_S] 0.05-0.13 on the EPYC VM), in boxes of
    # 10 and 20 rods where no cluster of >= 10 rods moves: the transition from disordered to swarms
    # (undecided, L8455-L8463), or disordered where the noise puts C̃_v below 0.05. The features
    # are measured, not missing: no run is undecided for want of snapshots or of a measure.
    assert runs["state"].isin(["disordered", UNDECIDED]).all()
    assert runs.loc[undecided, "undecided_reason"].str.contains("the transition from disordered to swarms").all()
    assert runs["feature_cv_beyond_ls"].notna().all() and runs["n_snapshots"].ge(10).all()
    assert sorted(runs["grid.phi"].unique()) == [0.2, 0.4] and sorted(runs["seed"].unique()) == [1, 2]
    assert runs["n_rods"].gt(0).all()
    csv = pd.read_csv(ci_run / "results/tables/ci_runs.csv")
    assert list(csv["state"]) == list(runs["state"])


def test_column_dictionary_provenance_and_html_tables(ci_run):
    columns = pd.read_csv(ci_run / "results/tables/ci_columns.csv")
    assert columns["meaning"].notna().all() and {"column", "meaning", "unit", "source"} <= set(columns.columns)
    runs = pd.read_parquet(ci_run / "results/tables/ci_runs.parquet")
    for c in ("provenance.commit", "provenance.dirty", "provenance.scene_hash", "provenance.device",
              "provenance.dtype", "provenance.torch", "provenance.wall_s", "provenance.particle_steps_per_s"):
        assert c in runs.columns and runs[c].notna().all(), c
    assert runs["provenance.scene_hash"].nunique() == 4            # 2 points x 2 seeds
    points = pd.read_parquet(ci_run / "results/tables/ci_points.parquet")
    assert "Lx" in points.columns and "Lx_std" not in points.columns   # constant columns carry no statistics
    html = (ci_run / "results/tables/ci_tables.html").read_text()
    assert "column dictionary" in html and "<table" in html


def test_point_table_has_seed_statistics(ci_run):
    runs = pd.read_parquet(ci_run / "results/tables/ci_runs.parquet")
    points = pd.read_parquet(ci_run / "results/tables/ci_points.parquet")
    assert len(points) == 2 and set(POINT_COLUMNS) <= set(points.columns)
    assert points["n_seeds"].eq(2).all() and points["state"].isin(STATES).all()
    for _, point in points.iterrows():
        seeds = runs[runs["point"] == point["point"]]
        assert point["swim_speed_mean"] == pytest.approx(seeds["swim_speed"].mean())
        assert point["swim_speed_std"] == pytest.approx(seeds["swim_speed"].std(ddof=1))


def test_figures_and_rerun_does_nothing(ci_run):
    assert (ci_run / "results/figures/ci_state_diagram.png").stat().st_size > 10_000
    for ext in ("pdf", "svg"):                                 # paper formats
        assert (ci_run / f"results/figures/ci_state_diagram.{ext}").stat().st_size > 5_000
    assert len(list((ci_run / "results/figures/ci").glob("*_seed~*.png"))) == 4
    result = snakemake(ci_run, "-n")
    assert result.returncode == 0 and "Nothing to be done" in result.stdout + result.stderr


def test_runs_in_chained_segments_are_complete(ci_run):
    """config/ci.yaml sets segment_steps = 150: each 240-step run is two jobs (mpcd run --until
    150, then the rest, resumed from the checkpoint); the run is complete and its trajectory holds
    every snapshot of both segments."""
    import h5py
    for run in (ci_run / "runs/ci").glob("*/seed~*"):
        assert (run / "segment~1.done").exists()
        meta = json.loads((run / "run.json").read_text())
        assert meta["status"] == "complete" and meta["step"] == 240
        # the cost of both segments (two processes), CPU time each, and their sum
        assert [(s["from_step"], s["to_step"]) for s in meta["segments"]] == [(0, 150), (150, 240)]
        assert all(s["cpu_s"] > 0 for s in meta["segments"]) and meta["core_hours"] > 0
        with h5py.File(run / "trajectory.h5") as h5:
            assert list(h5["particles/rods/position/step"][:]) == list(range(20, 241, 20))
            assert h5["h5md"].attrs["complete"]
    logs = sorted(p.name for p in (ci_run / "results/logs/ci/simulate").iterdir())
    assert sum("_segment~1" in n for n in logs) == 4


def test_report_links_the_state_diagram_from_its_landing_page(ci_run):
    """`snakemake --report`: the landing page (workflow/report/workflow.rst) links the study's state
    diagram, and the tables rendered with the column dictionary are in the report."""
    result = snakemake(ci_run, "--report", "report.html")
    assert result.returncode == 0, result.stderr[-2000:]
    html = (ci_run / "report.html").read_text()
    assert "ci_state_diagram.png</a>, is under" in html
    assert "ci_tables.html" in html
