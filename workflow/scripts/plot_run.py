"""Per-run figure: last snapshot coloured by orientation, C~_v(R), E(k) with fitted power laws
and P(phi_loc) (analysis.plots), from the run's trajectory and its analysis curves; the state is
the runs table's (classified against the study's dilute reference)."""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis import read_rod_trajectory  # noqa: E402
from analysis.plots import (plot_phi_loc_distribution, plot_power_spectrum, plot_snapshot,  # noqa: E402
                            plot_velocity_correlation)
from analysis.spectrum import PowerSpectrum  # noqa: E402

sys.stderr = sys.stdout = open(snakemake.log[0], "w")
runs = pd.read_parquet(snakemake.input.runs)
row = runs[(runs["point"] == snakemake.wildcards.point) & (runs["seed"].astype(str) == str(snakemake.wildcards.seed))].iloc[0]
curves = np.load(snakemake.input.curves)
trajectory = read_rod_trajectory(snakemake.input.trajectory)
fig, axes = plt.subplots(2, 2, figsize=(9, 7.5), constrained_layout=True)
plot_snapshot(trajectory.box, trajectory.positions[-1], trajectory.orientations[-1], trajectory.geometry,
              ax=axes[0, 0])
axes[0, 0].set_title(f"step {int(trajectory.steps[-1])}", fontsize="small")
plot_velocity_correlation(curves["r"], curves["c_v_normalized"], float(curves["rod_length"]), ax=axes[0, 1])
spectrum = PowerSpectrum(float(curves["rod_length"])).compute(curves["r"], curves["c_v"])
if np.any(spectrum.spectrum > 0):
    plot_power_spectrum(spectrum, ax=axes[1, 0])
else:
    axes[1, 0].text(0.5, 0.5, "E(k) has no positive values", ha="center", transform=axes[1, 0].transAxes)
plot_phi_loc_distribution(curves["phi_loc_bins"], curves["phi_loc_distribution"], ax=axes[1, 1])
label = f"{row.state} ({row.state_detail})" if row.get("state_detail") else row.state
fig.suptitle(f"{snakemake.wildcards.point} seed {snakemake.wildcards.seed}: {label} "
             f"(confidence {row.confidence:.2f}), {int(row.n_rods)} rods, φ = {row.phi_box:.3f}", fontsize="medium")
fig.savefig(snakemake.output[0], dpi=110)
print(row.state_reason)
