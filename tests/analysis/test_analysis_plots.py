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
    import numpy as np
    from analysis.plots import STATE_MARKERS
    # state diagram: all states + undecided in the legend, one marker per row, at its (phi, alpha),
    # in its state's marker
    assert len(axes[0].get_legend().get_texts()) == len(OUTCOMES)
    lines = axes[0].get_lines()
    assert len(lines) == len(table)
    for line, (_, row) in zip(lines, table.iterrows()):
        assert (line.get_xdata()[0], line.get_ydata()[0]) == (row.phi, row.aspect_ratio)
        assert line.get_marker() == STATE_MARKERS[row.state]["marker"]
    # the curves are the data they were given
    np.testing.assert_allclose(axes[1].get_lines()[0].get_ydata(), run.phi_loc.distribution)
    np.testing.assert_allclose(axes[2].get_lines()[0].get_xdata(), run.r / g.length)
    # snapshot: every sphere of every rod in the box is drawn (images only add)
    circles = axes[4].collections[0]
    assert len(circles.get_offsets()) >= tr.positions.shape[1] * g.n_spheres
    # velocity field: the image is the vorticity, then the speed
    np.testing.assert_allclose(axes[5].get_images()[0].get_array(), field.vorticity)
    np.testing.assert_allclose(axes[6].get_images()[0].get_array(), field.speed)
    for i, ax in enumerate(axes):
        out = tmp_path / f"fig{i}.png"
        ax.figure.savefig(out, dpi=60)
        assert out.stat().st_size > 1000
    matplotlib.pyplot.close("all")
