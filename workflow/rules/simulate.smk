# One simulation job per grid point x seed: scene YAML from the grid point, then `mpcd run`.
# A job killed by its time limit (SIGTERM) checkpoints the step it was in and fails; Snakemake's
# retry (profiles: retries, runtime x attempt) then continues from that checkpoint (--resume auto;
# checkpoint.pt is not an output, so Snakemake keeps it when it removes the failed job's outputs).


rule scene:
    output:
        f"{RUN_DIR}/scene.yaml",
    log:
        f"results/logs/{STUDY}/scene/{{point}}_seed~{{seed}}.log",
    localrule: True
    conda:
        "../envs/mpcd.yaml"
    params:
        scene=lambda wc: scene_for(wc.point, wc.seed),
    script:
        "../scripts/make_scene.py"


# With config segment_steps = S, a run of T steps is K = ceil(T / S) chained jobs: segment k < K
# runs to step k S (`mpcd run --until`, checkpoint, status partial) and leaves a marker; the
# rule simulate runs the last segment. Each job resumes from the checkpoint of the one before
# (the trajectory is rebuilt from the checkpoint when Snakemake removes an output it re-makes).
rule simulate_segment:
    input:
        scene=f"{RUN_DIR}/scene.yaml",
        previous=previous_segment,
    output:
        touch(f"{RUN_DIR}/segment~{{k}}.done"),
    log:
        f"results/logs/{STUDY}/simulate/{{point}}_seed~{{seed}}_segment~{{k}}.log",
    conda:
        "../envs/mpcd.yaml"
    threads: config["threads_per_run"]
    resources:
        **_simulate_resources(),
        runtime=lambda wc, attempt: config["resources"]["simulate"]["runtime"] * attempt,
    params:
        mpcd=MPCD,
        until=lambda wc: segments_of(wc.point, wc.seed)[int(wc.k) - 1],
    shell:
        "OMP_NUM_THREADS={threads} {params.mpcd} run {input.scene} --out $(dirname {input.scene})"
        " --threads {threads} --resume auto --until {params.until} --quiet >> {log} 2>&1"


rule simulate:
    input:
        scene=f"{RUN_DIR}/scene.yaml",
        previous=previous_segment,
    output:
        trajectory=f"{RUN_DIR}/trajectory.h5",
        meta=f"{RUN_DIR}/run.json",
    log:
        f"results/logs/{STUDY}/simulate/{{point}}_seed~{{seed}}.log",
    conda:
        "../envs/mpcd.yaml"
    threads: config["threads_per_run"]
    resources:
        **_simulate_resources(),
        runtime=lambda wc, attempt: config["resources"]["simulate"]["runtime"] * attempt,
    params:
        mpcd=MPCD,
    shell:
        "OMP_NUM_THREADS={threads} {params.mpcd} run {input.scene} --out $(dirname {output.trajectory})"
        " --threads {threads} --resume auto --quiet >> {log} 2>&1"
        + (
            ""
            if config["keep_checkpoints"]
            else " && rm -f $(dirname {output.trajectory})/checkpoint.pt $(dirname {output.trajectory})/checkpoint.prev.pt"
        )
