#!/bin/bash
# Example: the paper-scale Figure 1 as a Slurm job array.
#
# Each array task runs its shard of every experiment of the figure (12 experiments: three
# domains x four agents). The shard comes from the array variables: task i of N runs the runs
# whose index r has r % N == i - 1, where i = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1 and
# N = SLURM_ARRAY_TASK_COUNT (so use an array without a step, e.g. --array=1-10 or 0-9).
# Results do not depend on N or on the threads: run r is seeded from (seed, r) only.
#
# Shards write to RESULTS/<domain>/<agent>/shard-<i>-of-<N>/. A task that hits its time limit
# gets SIGTERM from Slurm, keeps every finished run, and continues where it stopped when it is
# submitted again. When every task is done, one more command (the last line of this file) gathers
# the shards, runs whatever is still missing and draws RESULTS/figure1.png with RESULTS/figure1.txt.
#
# Submit from the repository root after building (cmake --build build --target fbrl):
#   mkdir -p logs && sbatch docs/slurm-array.sh
#
#SBATCH --job-name=fbrl-figure1
#SBATCH --array=1-10
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=2G
#SBATCH --time=24:00:00
#SBATCH --output=logs/fbrl-figure1-%A_%a.out

set -euo pipefail

FBRL=${FBRL:-build/release/apps/fbrl}
RESULTS=${RESULTS:-results/figure1-paper}

# --threads: the CPUs Slurm gave this task. No --shard: it is read from the array variables.
# --quiet is optional; without a terminal the progress goes to the log every 10 seconds.
srun "$FBRL" reproduce --figure 1 --preset paper --out "$RESULTS" \
  --threads "${SLURM_CPUS_PER_TASK:-1}"

# Afterwards, gather and plot (outside the array, e.g. a dependent job):
#   sbatch --dependency=afterok:<array job id> --cpus-per-task=8 --time=2:00:00 \
#     --wrap "build/release/apps/fbrl reproduce --figure 1 --preset paper --out results/figure1-paper"
