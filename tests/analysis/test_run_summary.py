import numpy as np
import pandas as pd
import pytest

from analysis.io import TrajectoryError, write_rod_trajectory
from analysis.summary import RunAnalysis, block_mean_error, summary_table, write_summary_table
from analysis.synthetic import synthetic_trajectory


def _write(tmp_path, state, name, **kw):
    tr = synthetic_trajectory(state, **kw)
    path = tmp_path / f"{name}.h5"
    write_rod_trajectory(path, tr.box_edges, tr.positions, tr.orientations, tr.velocities,
                         steps=tr.steps, times=tr.times, parameters=tr.parameters)
    return path


def test_summary_rows_from_files(tmp_path):
    """Three runs of one α: the dilute one is the others' reference (their mobility is measured
    against its free rods)."""
    paths = [_write(tmp_path, "disordered", "dilute", n_frames=20), _write(tmp_path, "jammed cluster", "jam"),
             _write(tmp_path, "single swarm", "swarm")]
    table = summary_table(paths)
    assert list(table.state) == ["disordered", "jammed cluster", "single swarm"]
    assert list(table.state_detail) == ["", "static", "translating"]
    assert all(r.endswith("dilute.h5 (φ = 0.101, 1 run(s))") for r in table.reference), list(table.reference)
    # the jam's rods push at 0.15 v0 (their stored velocities) but their cages keep them in place:
    # from the displacements (the default estimator) they hardly move
    assert table.feature_ce_decay_ratio.iloc[1] == np.inf and abs(table.feature_speed_ratio.iloc[1]) < 0.02
    alone = summary_table(paths[1:])                         # no dilute run among them
    assert list(alone.state) == ["undecided", "undecided"] and "reference" in alone.undecided_reason.iloc[0]
    row = table.iloc[1]
    for column in ("aspect_ratio", "phi", "chi", "v0", "n_rods", "largest_cluster_fraction",
                   "largest_cluster_fraction_err", "swim_speed_err", "feature_ce_probe", "confidence", "state_reason"):
        assert column in table.columns
    assert row.aspect_ratio == pytest.approx(1.75)
    assert row.phi_box == pytest.approx(row.phi)
    assert row.largest_cluster_fraction == 1.0 and row.largest_cluster_fraction_err == 0.0
    assert abs(row.swim_speed) < 0.02
    stored = RunAnalysis(velocities="instantaneous").compute(paths[1])
    assert stored.series.swim_speed.mean() == pytest.approx(0.15, abs=0.02)
    assert 0 <= row.confidence <= 1
    parquet, csv = write_summary_table(table, tmp_path / "tables" / "states")
    back = pd.read_parquet(parquet)
    assert list(back.state) == list(table.state)
    assert pd.read_csv(csv).shape == table.shape


def test_block_mean_error():
    x = np.r_[np.zeros(5), np.ones(5)]
    mean, err = block_mean_error(x, 2)
    assert mean == 0.5 and err == pytest.approx(0.5)
    assert np.isnan(block_mean_error(x, 1)[1])
    assert np.isnan(block_mean_error([np.nan, np.nan], 2)[0])


def test_start_beyond_the_snapshots(tmp_path):
    path = _write(tmp_path, "disordered", "short", n_frames=3)
    with pytest.raises(TrajectoryError, match=r"short.h5: /particles/rods/position/value: no snapshots after start = 5"):
        RunAnalysis(start=5).compute(path)


def test_single_snapshot_run_is_undecided(tmp_path):
    path = _write(tmp_path, "single swarm", "one", n_frames=1)
    run = RunAnalysis().compute(path)
    assert run.state == "undecided" and "only 1 snapshots" in run.decision.undecided_reason
    assert np.isnan(run.confidence)
    row = run.summary_row()
    assert row.n_snapshots.item() == 1 and "snapshots" in row.undecided_reason.item()


def test_command_line(tmp_path, capsys):
    from analysis.__main__ import main
    path = _write(tmp_path, "jammed cluster", "cli", n_frames=10)
    dilute = _write(tmp_path, "disordered", "dilute", n_frames=20)
    assert main(["summarise", str(path), "--out", str(tmp_path / "t" / "runs"), "--reference", str(dilute)]) == 0
    assert "jammed cluster (static)" in capsys.readouterr().out
    assert (tmp_path / "t" / "runs.parquet").exists() and (tmp_path / "t" / "runs.csv").exists()
    assert main(["summarise", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.h5" in err[0] and "does not exist" in err[0]


def test_dotted_engine_parameter_names(tmp_path):
    tr = synthetic_trajectory("jammed cluster", n_frames=2)
    params = {f"rods.{k}": v for k, v in tr.parameters.items()}
    path = tmp_path / "dotted.h5"
    write_rod_trajectory(path, tr.box_edges, tr.positions, tr.orientations, tr.velocities, parameters=params)
    from analysis.io import read_rod_trajectory
    back = read_rod_trajectory(path)
    assert back.geometry == tr.geometry and back.v0 == pytest.approx(tr.v0)


def test_the_reference_is_found_by_the_requested_area_fraction():
    """The χ study's dilute pullers asked for φ = 0.2 and their box holds 0.2006 (N rounded up):
    they are their own and the dense pullers' reference; a run that asked for 0.3 is no
    reference, and a run of another χ does not borrow the pullers'."""
    from analysis.summary import study_references
    table = pd.DataFrame({"point": ["dilute", "dense", "denser", "pushers"], "aspect_ratio": [2.5] * 4,
                          "rods.chi": [1.0, 1.0, 1.0, -1.0], "fluid.rule": ["at_a"] * 4,
                          "phi": [0.2, 0.77, 0.3, 0.77], "phi_box": [0.200597, 0.77126, 0.2995, 0.7701],
                          "feature_ce_decay_time": [5.2, 9.9, 7.0, 4.0], "feature_swim_speed": [0.97, 0.3, 0.8, 0.5],
                          "feature_ce_decay_time_err": [0.5] * 4, "feature_swim_speed_err": [0.01] * 4})
    refs = study_references(table)
    assert refs[0] is not None and refs[0].source == "dilute (φ = 0.2, 1 run(s))"
    assert refs[1] == refs[0] and refs[2] == refs[0] and refs[1].ce_decay_time == 5.2
    assert refs[3] is None
    # without the requested φ the box's own value decides, and 0.2006 is above the bound
    assert study_references(table.drop(columns="phi"))[1] is None
