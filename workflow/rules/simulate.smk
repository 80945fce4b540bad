# One simulation job per grid point x seed: scene YAML from the grid point, then `mpcd run`.


rule scene:
    output:
        RUN_DIR + "/scene.yaml",
    params:
        scene=lambda wc: scene_for(wc.point, wc.seed),
    log:
        f"results/logs/{STUDY}/scene/{{point}}_seed~{{seed}}.log",
    localrule: True
    script:
        "../scripts/make_scene.py"


def _simulate_resources():
    res = config["resources"]["simulate"]
    out = dict(mem_mb=res["mem_mb"], gpu=res["gpu"])
    if res["gpu_model"]:
        out["gpu_model"] = res["gpu_model"]
    return out


rule simulate:
    input:
        scene=RUN_DIR + "/scene.yaml",
    output:
        trajectory=RUN_DIR + "/trajectory.h5",
        meta=RUN_DIR + "/run.json",
    log:
        f"results/logs/{STUDY}/simulate/{{point}}_seed~{{seed}}.log",
    threads: config["threads_per_run"]
    resources:
        runtime=lambda wc, attempt: config["resources"]["simulate"]["runtime"] * attempt,
        **_simulate_resources(),
    params:
        mpcd=MPCD,
    shell:
        "OMP_NUM_THREADS={threads} {params.mpcd} run {input.scene} --out $(dirname {output.trajectory})"
        " --threads {threads} --quiet > {log} 2>&1"
