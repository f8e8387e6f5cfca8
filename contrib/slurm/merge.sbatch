#!/bin/bash
# The merge of a sharded `hnnc verify` (docs/distributed.md), run after every task of
# the array:
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID contrib/slurm/merge.sbatch OUTDIR [merge options]
#
# Writes OUTDIR/report.json and prints the table in its output file. The job's exit code
# is `hnnc merge`'s: 0 SAFE, 1 UNSAFE, 3 UNKNOWN (as verify), 2 when the parts are not one
# run or a cell is missing. HNNC names the binary (default: `hnnc` on PATH).
#SBATCH --job-name=hnnc-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=hnnc-merge-%j.out
set -euo pipefail

if [ $# -lt 1 ]; then
    echo "usage: sbatch --dependency=afterok:JOB $0 OUTDIR [merge options]" >&2
    exit 2
fi
out=$1
shift
shopt -s nullglob
parts=("$out"/part-*.json)
if [ ${#parts[@]} -eq 0 ]; then
    echo "error: no part-*.json in $out" >&2
    exit 2
fi
exec "${HNNC:-hnnc}" merge "${parts[@]}" --report "$out/report.json" "$@"
