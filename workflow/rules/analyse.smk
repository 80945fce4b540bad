# One analysis job per run: summary row (parameters, measures +- block errors, features,
# state) and the run's curves for the figures. Changing `analysis` re-runs only this and
# what depends on it (tables, figures), never the simulation.


rule analyse:
    input:
        trajectory=f"{RUN_DIR}/trajectory.h5",
    output:
        summary=f"{ANALYSIS_DIR}/summary.parquet",
        curves=f"{ANALYSIS_DIR}/curves.npz",
    log:
        f"results/logs/{STUDY}/analyse/{{point}}_seed~{{seed}}.log",
    conda:
        "../envs/mpcd.yaml"
    threads: 1
    resources:
        mem_mb=config["resources"]["analyse"]["mem_mb"],
        runtime=lambda wc, attempt: config["resources"]["analyse"]["runtime"] * attempt,
    params:
        analysis=config["analysis"],
        grid=lambda wc: grid_values(wc.point),
    script:
        "../scripts/summarise_run.py"
