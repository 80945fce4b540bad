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
  # your cluster's account, QoS and node constraint (sbatch -A, --qos, -C):
  # slurm_account: "my_project"
  # slurm_extra: "'--qos=normal --constraint=a100'"
# a cluster without accounting (sacct): add --slurm-status-command squeue on the command line
# (tests/slurm runs this profile on a single-node Slurm with --slurm-no-account as well)
set-resources:
  analyse:
    slurm_partition: "cpu"
  run_figure:
    slurm_partition: "cpu"
    runtime: 30
  validate_case:
    slurm_partition: "cpu"
