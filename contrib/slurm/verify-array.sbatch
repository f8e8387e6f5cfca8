#!/bin/bash
# One shard of a sharded `hnnc verify` (docs/distributed.md), as a task of a Slurm job
# array. Submit it with one task per shard, numbered from 0:
#
#   sbatch --array=0-$((N-1)) contrib/slurm/verify-array.sbatch SPEC OUTDIR [verify options]
#
# Task K writes OUTDIR/part-K.json (`hnnc verify SPEC --shard K/N`). The task succeeds
# when its part is written, whatever the part's answers (verify's exit codes 1 and 3 mean
# UNSAFE or UNKNOWN, not a failed task), so a merge job with --dependency=afterok runs;
# it fails (exit 2) on a spec error or a bad option. HNNC names the binary (default:
# `hnnc` on PATH).
#SBATCH --job-name=hnnc-shard
#SBATCH --cpus-per-task=2
#SBATCH --output=hnnc-shard-%A_%a.out
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: sbatch --array=0-(N-1) $0 SPEC OUTDIR [verify options]" >&2
    exit 2
fi
spec=$1
out=$2
shift 2
: "${SLURM_ARRAY_TASK_ID:?not a job array task: submit with sbatch --array=0-(N-1)}"
min=${SLURM_ARRAY_TASK_MIN:-0}
max=${SLURM_ARRAY_TASK_MAX:?not a job array task}
count=$((max - min + 1))
index=$((SLURM_ARRAY_TASK_ID - min))
mkdir -p "$out"
rc=0
"${HNNC:-hnnc}" verify "$spec" --shard "$index/$count" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --progress plain --report "$out/part-$index.json" "$@" || rc=$?
case $rc in
    0 | 1 | 3) exit 0 ;;
    *) exit "$rc" ;;
esac
