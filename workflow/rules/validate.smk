# `mpcd validate` cases of config `validation.cases`, one job each, into one table.


rule validate_case:
    output:
        "results/validation/{name}.json",
    log:
        "results/logs/validation/{name}.log",
    wildcard_constraints:
        name="|".join(CASES) or "NO_CASES",
    conda:
        "../envs/mpcd.yaml"
    threads: 1
    resources:
        runtime=lambda wc, attempt: 60 * attempt,
    params:
        mpcd=MPCD,
        case=lambda wc: CASES[wc.name]["case"],
        options=validate_arguments,
    shell:
        "OMP_NUM_THREADS=1 {params.mpcd} validate {params.case} {params.options} --threads 1 --json"
        " > {output} 2> {log}"


rule validation_table:
    input:
        expand("results/validation/{name}.json", name=list(CASES)),
    output:
        parquet=f"{TABLES}/validation.parquet",
        csv=report(
            f"{TABLES}/validation.csv",
            caption="../report/validation_table.rst",
            category="Tables",
        ),
    log:
        "results/logs/validation/table.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    params:
        cases=CASES,
    script:
        "../scripts/validation_table.py"
