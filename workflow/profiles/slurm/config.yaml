# SLURM with GPUs: pip install snakemake-executor-plugin-slurm, then
#   snakemake --workflow-profile workflow/profiles/slurm --configfile config/neutral.yaml
# Each simulation job asks for one GPU (resources gpu / gpu_model from the config's
# resources.simulate); runtime (minutes) grows with the attempt: attempt n gets n x runtime.
executor: slurm
jobs: 100
retries: 2
latency-wait: 60
rerun-incomplete: true
keep-going: true
printshellcmds: true
default-resources:
  slurm_partition: "gpu"
  mem_mb: 4000
  runtime: 60
set-resources:
  analyse:
    slurm_partition: "cpu"
  run_figure:
    slurm_partition: "cpu"
    runtime: 30
  validate_case:
    slurm_partition: "cpu"
