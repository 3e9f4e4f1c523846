#!/bin/sh
# `xtask regress` as a Slurm job array: task I of the array runs shard I/N, N the array's
# size, and writes $RESULTS/shard-I.json. Submit the array and the merge after it:
#   jid=$(sbatch --parsable --array=0-3 deploy/slurm/regress.sbatch)
#   sbatch --dependency=afterok:$jid deploy/slurm/merge.sbatch
# Run from the autolfd checkout (or the container's /autolfd) with xtask on PATH
# (`cargo build --release -p xtask`, then target/release). REGRESS_ARGS and RESULTS are taken
# from the environment sbatch passes on.
#SBATCH --job-name=autolfd-regress
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=04:00:00
REGRESS_ARGS=${REGRESS_ARGS:---full}
RESULTS=${RESULTS:-$PWD/results}
mkdir -p "$RESULTS"
xtask regress $REGRESS_ARGS --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT --json $RESULTS/shard-$SLURM_ARRAY_TASK_ID.json --journal $RESULTS/shard-$SLURM_ARRAY_TASK_ID.jsonl
