import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402

from analysis import plots  # noqa: E402
from analysis.fields import CoarseGrainedVelocityField  # noqa: E402
from analysis.states import OUTCOMES, STATES  # noqa: E402
from analysis.summary import RunAnalysis  # noqa: E402
from analysis.synthetic import synthetic_trajectory  # noqa: E402


def test_figures_are_written(tmp_path):
    run = RunAnalysis().compute(synthetic_trajectory("dynamic swarms", n_frames=3))
    tr, g = run.trajectory, run.geometry
    table = pd.DataFrame(dict(phi=[0.1, 0.2, 0.4, 0.6, 0.7, 0.77, 0.2], aspect_ratio=[1.75, 2.5, 3.25, 4.0, 4.0, 4.75, 4.0],
                              state=list(STATES)))
    field = CoarseGrainedVelocityField(g).compute(tr.box, tr.positions[0], tr.orientations[0], tr.velocities[0])
    axes = [plots.plot_state_diagram(table),
            plots.plot_phi_loc_distribution(run.phi_loc.bin_centers, run.phi_loc.distribution, label="φ = 0.3"),
            plots.plot_velocity_correlation(run.r, run.velocity_correlation_normalized, g.length),
            plots.plot_power_spectrum(run.spectrum),
            plots.plot_snapshot(tr.box, tr.positions[0], tr.orientations[0], g),
            plots.plot_velocity_field(field, color="vorticity"),
            plots.plot_velocity_field(field, color="speed")]
    assert len(axes[0].get_legend().get_texts()) == len(OUTCOMES)     # all states + undecided
    for i, ax in enumerate(axes):
        out = tmp_path / f"fig{i}.png"
        ax.figure.savefig(out, dpi=60)
        assert out.stat().st_size > 1000
    matplotlib.pyplot.close("all")
