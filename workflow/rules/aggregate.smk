# One tidy table: one row per run, and one row per grid point with statistics over seeds.


rule aggregate:
    input:
        expand(
            f"{ANALYSIS_DIR}/summary.parquet",
            zip,
            point=[p for p, _ in run_ids()],
            seed=[s for _, s in run_ids()],
        )
        if HAS_GRID
        else [],
    output:
        runs_parquet=f"{TABLES}/{STUDY}_runs.parquet",
        runs_csv=report(
            f"{TABLES}/{STUDY}_runs.csv",
            caption="../report/runs_table.rst",
            category="Tables",
        ),
        points_parquet=f"{TABLES}/{STUDY}_points.parquet",
        points_csv=report(
            f"{TABLES}/{STUDY}_points.csv",
            caption="../report/points_table.rst",
            category="Tables",
        ),
        columns_csv=f"{TABLES}/{STUDY}_columns.csv",
        tables_html=report(
            f"{TABLES}/{STUDY}_tables.html",
            caption="../report/tables_html.rst",
            category="Tables",
        ),
    log:
        f"results/logs/{STUDY}/aggregate.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    script:
        "../scripts/aggregate_tables.py"
