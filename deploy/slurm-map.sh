#!/usr/bin/env bash
# A response map on a Slurm cluster: one array task per shard, then one job that merges.
#
#   sbatch deploy/slurm-map.sh            # 8 shards of the study's default map
#   SHARDS=16 MAP_ARGS="--points 81" sbatch --array=0-15 deploy/slurm-map.sh
#
# Each task computes shard $SLURM_ARRAY_TASK_ID of $SHARDS (`--shard auto/N` reads the
# index from the environment) into $WORK/shard-<i>; the last task to finish submits the
# merge, which checks that every shard is there and of one configuration and writes the
# same products as one run, bit for bit. A task that is killed (preempted, timed out) can
# be requeued: `--resume` keeps the work units it had finished.
#SBATCH --job-name=ridemap-map
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --requeue
set -euo pipefail

SHARDS=${SHARDS:-8}
WORK=${WORK:-$PWD/ridemap-shards}
OUT=${OUT:-$PWD/ridemap-out}
RIDEMAP=${RIDEMAP:-ridemap}
MAP_ARGS=${MAP_ARGS:-}

mkdir -p "$WORK"
# shellcheck disable=SC2086  # MAP_ARGS is a list of flags.
"$RIDEMAP" map $MAP_ARGS --threads "${SLURM_CPUS_PER_TASK:-2}" \
    --shard "auto/$SHARDS" --out "$WORK/shard-$SLURM_ARRAY_TASK_ID" --force --resume

# The merge: once, after every task of the array (a dependency on the whole array).
if [ "$SLURM_ARRAY_TASK_ID" = "0" ]; then
    sbatch --dependency="afterok:${SLURM_ARRAY_JOB_ID}" --job-name=ridemap-merge \
        --cpus-per-task=2 --mem=4G --time=00:30:00 \
        --wrap="$RIDEMAP merge $WORK/shard-* --out $OUT --force"
fi
