"""Concatenate the per-run summary rows (one row per run), classify each against the study's
dilute reference of its alpha, and reduce them per grid point:
mean, standard deviation and standard error over seeds of every measure, majority state and
the fraction of seeds that agree with it."""
import sys

import numpy as np
import pandas as pd

sys.stderr = sys.stdout = open(snakemake.log[0], "w")
runs = pd.concat([pd.read_parquet(p) for p in snakemake.input], ignore_index=True)
runs = runs.sort_values(["point", "seed"]).reset_index(drop=True)
# every run classified against the study's dilute run of the same alpha, chi and rule (the mobility
# of a big cluster is measured against free rods; analysis.summary.classify_with_references)
from analysis.summary import classify_with_references  # noqa: E402

runs = classify_with_references(runs)
grid_columns = [c for c in runs.columns if c.startswith("grid.")]
skip = {"seed", "n_rods", "n_snapshots", "confidence"} | set(grid_columns)
measures = [c for c in runs.columns if c not in skip and not c.startswith(("run.", "rods.", "fluid.", "box.",
            "boundaries.", "observables.")) and pd.api.types.is_numeric_dtype(runs[c])
            and not pd.api.types.is_bool_dtype(runs[c])]
measures = [c for c in measures if not c.endswith("_err")]     # block errors stay in the run table


def reduce(group):
    counts = group["state"].value_counts()
    out = {c: group[c].iloc[0] for c in grid_columns}
    out.update(n_seeds=len(group), seeds=" ".join(str(s) for s in group["seed"]),
               n_rods=group["n_rods"].iloc[0], state=counts.index[0],
               state_detail=(group.loc[group["state"] == counts.index[0], "state_detail"].fillna("").mode().iloc[0]
                             if "state_detail" in group else ""),
               state_agreement=counts.iloc[0] / len(group),
               states=" ".join(f"{s}:{n}" for s, n in counts.items()),
               confidence_mean=group["confidence"].mean())
    for c in measures:
        values = group[c].to_numpy(dtype=float)
        good = values[np.isfinite(values)]
        if c in constant:                      # the same in every run (a scene field, the box): no statistics
            out[c] = good[0] if good.size else np.nan
            continue
        out[c + "_mean"] = good.mean() if good.size else np.nan
        out[c + "_std"] = good.std(ddof=1) if good.size > 1 else np.nan
        out[c + "_sem"] = good.std(ddof=1) / np.sqrt(good.size) if good.size > 1 else np.nan
    return pd.Series(out)


def _constant(column):
    v = runs[column].to_numpy(dtype=float)
    return bool(np.all(v == v[0]) or np.all(np.isnan(v)))


constant = {c for c in measures if _constant(c)}


points = pd.DataFrame([reduce(g).rename(p) for p, g in runs.groupby("point", sort=True)])
points.index.name = "point"
points = points.reset_index()
for table, parquet, csv in ((runs, snakemake.output.runs_parquet, snakemake.output.runs_csv),
                            (points, snakemake.output.points_parquet, snakemake.output.points_csv)):
    table.to_parquet(parquet, index=False)
    table.to_csv(csv, index=False)

# the column dictionary (analysis.columns) of both tables, and the tables rendered as HTML
from analysis.columns import dictionary  # noqa: E402

columns = dictionary(list(dict.fromkeys(list(runs.columns) + list(points.columns))))
columns.to_csv(snakemake.output.columns_csv, index=False)
KEY = [c for c in ["point", "seed", *grid_columns, "n_rods", "state", "confidence", "undecided_reason",
                   "swim_speed", "swim_speed_err", "largest_cluster_fraction", "phi_loc_std",
                   "provenance.commit", "provenance.scene_hash", "provenance.wall_s", "provenance.core_hours"] if c in runs.columns]


def _html(table, title):
    heads = "".join(f'<th title="{dictionary([c]).iloc[0].meaning} [{dictionary([c]).iloc[0].unit}]">{c}</th>'
                    for c in table.columns)
    body = table.to_html(index=False, border=0, float_format=lambda x: f"{x:.4g}", na_rep="")
    body = body.split("<tbody>", 1)[1] if "<tbody>" in body else body
    return f"<h2>{title}</h2><table><thead><tr>{heads}</tr></thead><tbody>{body}"


with open(snakemake.output.tables_html, "w") as fh:
    fh.write("<html><head><meta charset='utf-8'><style>table{border-collapse:collapse;font:12px sans-serif}"
             "td,th{border:1px solid #ccc;padding:2px 6px}</style></head><body>")
    fh.write(_html(points, f"{snakemake.config['study']}: grid points (hover a heading for its meaning and unit)"))
    fh.write(_html(runs[KEY], "runs (key columns; all columns in the CSV)"))
    fh.write(_html(columns, "column dictionary"))
    fh.write("</body></html>")
print(f"{len(runs)} runs, {len(points)} grid points; states per point:")
print(points[["point", "state", "states"]].to_string(index=False))
