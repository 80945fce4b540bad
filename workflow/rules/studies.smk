# Studies of issue 6: `snakemake --cores 1 error_vs_runtime` and `snakemake --cores 1 stability`.
# One job per group of points (one thread each), then one job for the table and the figures.
# Outputs under results/studies/ only; the tracked copies in benchmarks/results/ are updated by
# hand (`python studies/<study>.py report ... --copy-to benchmarks/results`), never by a rule.
# Independent of the study grid of the config (any config works; the default is used if none).

#: groups of studies/error_vs_runtime.py (one job each)
ERROR_GROUPS = [
    "shear",
    "eos",
    "poiseuille",
    "swim",
    "multipoles",
    "collective",
    "dt_scan",
    "n0_scan",
    "cost",
]
#: cases of studies.stability (one job each)
STABILITY_CASES = [
    "wca_substeps",
    "dense_start",
    "half_passive",
    "largest_aspect_ratio",
    "dt_edges",
    "small_n0",
    "precision",
    "fast_swimmers",
    "failure_detection",
]
STUDIES = "results/studies"
#: the job environment's Python (see MPCD in common.smk)
PYTHON = "python"


rule error_vs_runtime_group:
    output:
        f"{STUDIES}/error_vs_runtime/{{group}}.jsonl",
    log:
        "results/logs/studies/error_vs_runtime_{group}.log",
    wildcard_constraints:
        group="|".join(ERROR_GROUPS),
    conda:
        "../envs/mpcd.yaml"
    threads: 1
    resources:
        runtime=lambda wc, attempt: 20 * attempt,
    params:
        python=PYTHON,
    shell:
        "OMP_NUM_THREADS=1 {params.python} studies/error_vs_runtime.py run {wildcards.group} --out {output}"
        " > {log} 2>&1"


rule error_vs_runtime:
    input:
        expand(f"{STUDIES}/error_vs_runtime/{{group}}.jsonl", group=ERROR_GROUPS),
    output:
        csv=f"{STUDIES}/error_vs_runtime/error_vs_runtime.csv",
        cost=f"{STUDIES}/error_vs_runtime/error_vs_runtime_cost.csv",
        md=f"{STUDIES}/error_vs_runtime/error_vs_runtime.md",
        png=f"{STUDIES}/error_vs_runtime/error_vs_runtime.png",
        figures=expand(
            f"{STUDIES}/error_vs_runtime/figures/{{name}}.png",
            name=[
                "shear",
                "poiseuille",
                "eos",
                "swim",
                "multipoles",
                "collective",
                "scans",
            ],
        ),
    log:
        "results/logs/studies/error_vs_runtime.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    params:
        python=PYTHON,
        out_dir=lambda wc, output: os.path.dirname(output.md),
    shell:
        "{params.python} studies/error_vs_runtime.py report {input} --out-dir {params.out_dir}"
        " > {log} 2>&1"


rule stability_case:
    output:
        f"{STUDIES}/stability/{{case}}.jsonl",
    log:
        "results/logs/studies/stability_{case}.log",
    wildcard_constraints:
        case="|".join(STABILITY_CASES),
    conda:
        "../envs/mpcd.yaml"
    threads: 1
    resources:
        runtime=lambda wc, attempt: 15 * attempt,
    params:
        python=PYTHON,
    shell:
        "OMP_NUM_THREADS=1 {params.python} studies/stability_suite.py run {wildcards.case} --out {output}"
        " > {log} 2>&1"


rule stability:
    input:
        expand(f"{STUDIES}/stability/{{case}}.jsonl", case=STABILITY_CASES),
    output:
        csv=f"{STUDIES}/stability/stability.csv",
        md=f"{STUDIES}/stability/stability.md",
    log:
        "results/logs/studies/stability.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    params:
        python=PYTHON,
        out_dir=lambda wc, output: os.path.dirname(output.md),
    shell:
        "{params.python} studies/stability_suite.py report {input} --out-dir {params.out_dir}"
        " > {log} 2>&1"
