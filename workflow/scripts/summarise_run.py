"""Analyse one run (analysis.RunAnalysis): summary row with the grid point and seed, and the
run-averaged curves (C_v, C~_v, P(phi_loc)) that the per-run figure draws."""
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402

from analysis import RunAnalysis, read_rod_trajectory  # noqa: E402

sys.stderr = sys.stdout = open(snakemake.log[0], "w")
p = snakemake.params.analysis
trajectory = read_rod_trajectory(snakemake.input.trajectory)
run = RunAnalysis(start=p["start"], n_blocks=p["blocks"], bin_width=p["bin_width"],
                  cluster_cutoff=p["cluster_cutoff_diameters"] * 2 * trajectory.geometry.radius)
run.compute(trajectory)
row = run.summary_row()
# provenance of the simulation (run.json): wall time and throughput next to the code version,
# scene hash, seed, device, dtype and torch version that /parameters carries
import json  # noqa: E402

with open(os.path.join(os.path.dirname(snakemake.input.trajectory), "run.json")) as fh:
    meta = json.load(fh)
row["provenance.wall_s"] = meta.get("wall_s")
row["provenance.core_hours"] = meta.get("core_hours")
row["provenance.segments"] = len(meta.get("segments") or [])
row["provenance.particle_steps_per_s"] = meta.get("particle_steps_per_s")
row["provenance.threads"] = meta.get("threads")
row["provenance.steps"] = meta.get("step")
# a run with run.target_error: the observable, its value, the error it reached and the steps it took
te = meta.get("target_error") or {}
for key in ("observable", "value", "error", "target", "met", "steps"):
    row[f"target_error.{key}"] = te.get(key)
row.insert(0, "seed", int(snakemake.wildcards.seed))
row.insert(0, "point", snakemake.wildcards.point)
for i, (key, value) in enumerate(snakemake.params.grid.items()):
    row.insert(2 + i, key, value)
row.to_parquet(snakemake.output.summary, index=False)
np.savez(snakemake.output.curves, r=run.r, c_v=run.velocity_correlation,
         c_v_normalized=run.velocity_correlation_normalized,
         phi_loc_bins=run.phi_loc.bin_centers, phi_loc_distribution=run.phi_loc.distribution,
         rod_length=run.geometry.length)
print(f"{snakemake.input.trajectory}: {run.state} (confidence {run.confidence:.2f}); {run.decision.reason}")
