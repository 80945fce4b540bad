"""studies/chi_study.py: the points table's majority over seeds and verdicts, the run-length
truncation and the cost read from run.json."""
import json

import numpy as np
import pandas as pd

from analysis.synthetic import disordered
from studies.chi_study import cost, points_table, truncated
from studies.papers_states import PAPERS_CHI


def _table(rows):
    return pd.DataFrame([dict(alpha=a, phi=p, chi=c, seed=s, state=st, confidence=cf, state_detail="",
                              undecided_reason=why) for a, p, c, s, st, cf, why in rows])


def test_points_majority_verdict_and_not_run():
    t = _table([(3.25, 0.6, -1.0, 1, "turbulent", 0.9, ""), (3.25, 0.6, -1.0, 2, "turbulent", 0.7, ""),
                (3.25, 0.2, 1.0, 1, "disordered", 0.8, ""),
                (1.75, 0.6, -1.0, 1, "turbulent", 0.9, ""), (1.75, 0.6, -1.0, 2, "dynamic cluster", 0.6, "")])
    pts = points_table(t, [(3.25, 0.6, -1.0), (3.25, 0.2, 1.0), (1.75, 0.6, -1.0), (2.5, 0.2, 1.0)]).set_index(
        ["alpha", "phi", "chi"])
    assert pts.loc[(3.25, 0.6, -1.0), "state"] == "turbulent" and pts.loc[(3.25, 0.6, -1.0), "verdict"] == "agree"
    assert np.isclose(pts.loc[(3.25, 0.6, -1.0), "confidence"], 0.8)
    assert pts.loc[(3.25, 0.2, 1.0), "verdict"] == "disagree"          # the papers: swarming
    # two seeds, two states: no majority, so undecided, and the detail says why
    assert pts.loc[(1.75, 0.6, -1.0), "state"] == "undecided"
    assert "seeds disagree" in pts.loc[(1.75, 0.6, -1.0), "detail"]
    assert pts.loc[(2.5, 0.2, 1.0), "state"] == "not run" and pts.loc[(2.5, 0.2, 1.0), "papers"] == "swarming"


def test_every_stated_point_of_the_config_has_a_papers_line():
    """Each papers' statement names its thesis lines; every point of config/chi_reduced.yaml
    but the two dilute references without a statement has one."""
    import os

    from studies.chi_study import ROOT, grid_points
    pts = grid_points(os.path.join(ROOT, "config", "chi_reduced.yaml"))
    missing = [p for p in pts if (round(p[0], 2), round(p[1], 2), round(p[2], 2)) not in PAPERS_CHI]
    assert missing == [(1.75, 0.2, -1.0), (3.25, 0.2, 0.0)]
    for state, source, how in PAPERS_CHI.values():
        assert "L" in source and how in ("E", "I")


def test_truncated_keeps_the_first_snapshots():
    tr = disordered(seed=3, n_frames=40)
    half = truncated(tr, 0.5)
    assert half.n_frames == 20 and np.array_equal(half.positions, tr.positions[:20])
    assert np.array_equal(half.steps, tr.steps[:20]) and half.parameters == tr.parameters


def test_cost_prefers_cpu_time_and_says_so(tmp_path):
    p = tmp_path / "run.json"
    p.write_text(json.dumps({"wall_s": 7200.0, "core_hours": 1.5, "segments": [{}, {}]}))
    assert cost(str(p)) == (1.5, "CPU time, 2 segment(s)")
    p.write_text(json.dumps({"wall_s": 7200.0}))
    assert cost(str(p)) == (2.0, "wall time (upper bound)")
