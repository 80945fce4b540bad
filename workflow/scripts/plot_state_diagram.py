"""State diagram of a study in the papers' style (analysis.plots.plot_state_diagram): one
marker per grid point, the majority state over seeds; points where seeds disagree get a grey
ring and the fraction that agrees. One panel per variant."""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.plots import plot_state_diagram  # noqa: E402

sys.stderr = sys.stdout = open(snakemake.log[0], "w")
NAMES = {"alpha": "aspect_ratio", "phi": "phi", "chi": "chi"}    # labels known to analysis.plots
points = pd.read_parquet(snakemake.input.points)
for k, v in NAMES.items():          # the grid values (a constant measure of the same name is replaced)
    if f"grid.{k}" in points:
        points[v] = points[f"grid.{k}"]
x, y = NAMES[snakemake.params.x], NAMES[snakemake.params.y]
variants = sorted(points["grid.variant"].unique()) if "grid.variant" in points else [None]
fig, axes = plt.subplots(1, len(variants), figsize=(6.4 * len(variants), 3.9), constrained_layout=True, squeeze=False)
for ax, variant in zip(axes[0], variants):
    table = points if variant is None else points[points["grid.variant"] == variant]
    plot_state_diagram(table, x=x, y=y, ax=ax, confidence="confidence_mean")   # opacity: mean confidence over seeds
    split = table[table["state_agreement"] < 1]
    ax.plot(split[x], split[y], "o", mfc="none", mec="0.5", ms=15, ls="none")
    for _, row in split.iterrows():
        ax.annotate(f"{row.state_agreement:.2f}", (row[x], row[y]), textcoords="offset points", xytext=(8, 8),
                    fontsize="x-small", color="0.4")
    ax.set_xticks(sorted(table[x].unique()))
    ax.set_yticks(sorted(table[y].unique()))
    seeds = int(table["n_seeds"].max())
    ax.set_title(f"{snakemake.params.study}{'' if variant is None else ' — ' + variant} "
                 f"({seeds} seed{'s' * (seeds > 1)} per point)", fontsize="medium")
for path in (snakemake.output.png, snakemake.output.pdf, snakemake.output.svg):
    fig.savefig(path, dpi=200)
print(points[["point", "state", "states"]].to_string(index=False))
