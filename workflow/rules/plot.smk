# Figures: the state diagram of the study (papers' markers) and one figure per run.


rule state_diagram:
    input:
        points=f"{TABLES}/{STUDY}_points.parquet",
    output:
        png=report(
            f"{FIGURES}/{STUDY}_state_diagram.png",
            caption="../report/state_diagram.rst",
            category="State diagram",
        ),
        pdf=f"{FIGURES}/{STUDY}_state_diagram.pdf",
        svg=f"{FIGURES}/{STUDY}_state_diagram.svg",
    log:
        f"results/logs/{STUDY}/state_diagram.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    params:
        x=config["plots"]["x"],
        y=config["plots"]["y"],
        study=STUDY,
    script:
        "../scripts/plot_state_diagram.py"


rule run_figure:
    input:
        trajectory=f"{RUN_DIR}/trajectory.h5",
        runs=f"{TABLES}/{STUDY}_runs.parquet",
        curves=f"{ANALYSIS_DIR}/curves.npz",
    output:
        report(
            f"{FIGURES}/{STUDY}/{{point}}_seed~{{seed}}.png",
            caption="../report/run_figure.rst",
            category="Runs",
            subcategory="{point}",
            labels={"point": "{point}", "seed": "{seed}"},
        ),
    log:
        f"results/logs/{STUDY}/run_figure/{{point}}_seed~{{seed}}.log",
    conda:
        "../envs/mpcd.yaml"
    script:
        "../scripts/plot_run.py"
