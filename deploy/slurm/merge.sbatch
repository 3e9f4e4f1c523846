#!/bin/sh
# Merges the array's shard outputs into one report and checks the floors (the job fails if a
# rate is below its floor). Submitted with --dependency=afterok on regress.sbatch's array.
#SBATCH --job-name=autolfd-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:10:00
REGRESS_ARGS=${REGRESS_ARGS:---full}
RESULTS=${RESULTS:-$PWD/results}
xtask regress $REGRESS_ARGS --merge $RESULTS/shard-*.json --json $RESULTS/merged.json --markdown $RESULTS/report.md
