#!/usr/bin/env bash
# The workflow through the Slurm profile on the single-node cluster of tests/slurm/up.sh:
# sbatch submissions with their resources, a job over its time limit and its resumed retry,
# the tables. Writes the Snakemake log to $1 (default results/logs/slurm_test.log).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
WORK=${WORK:-$(mktemp -d /tmp/mpcd-slurm.XXXXXX)}
LOG=${1:-$ROOT/results/logs/slurm_test.log}
mkdir -p "$(dirname "$LOG")"
export PATH="$ROOT/.venv/bin:$PATH"
cd "$WORK"
snakemake --snakefile "$ROOT/Snakefile" --workflow-profile "$ROOT/workflow/profiles/slurm" \
    --configfile "$ROOT/tests/slurm/ci_slurm.yaml" --slurm-no-account --slurm-status-command squeue \
    --slurm-init-seconds-before-status-checks 5 --jobs 2 --verbose > "$LOG" 2>&1
echo "$WORK"
