#!/bin/bash
# Submits a sharded `hnnc verify` to Slurm: an array of N shard tasks, then a merge job
# that runs when all of them succeeded (docs/distributed.md).
#
#   contrib/slurm/submit.sh N SPEC OUTDIR [verify options]
#
# Prints the two job IDs (array, merge). Extra sbatch options (a partition, an account,
# a time limit) go in SBATCH_OPTS, split on spaces: SBATCH_OPTS="--partition=short".
set -euo pipefail

if [ $# -lt 3 ]; then
    echo "usage: $0 N SPEC OUTDIR [verify options]" >&2
    exit 2
fi
n=$1
spec=$2
out=$3
shift 3
case $n in
    '' | *[!0-9]* | 0) echo "error: N must be a positive number, got '$n'" >&2; exit 2 ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTS:-} --array="0-$((n - 1))" --output="$out/shard-%a.out" \
    "$here/verify-array.sbatch" "$spec" "$out" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --dependency="afterok:$array" --output="$out/merge.out" \
    "$here/merge.sbatch" "$out")
merge=${merge%%;*}
echo "$array $merge"
