#!/bin/bash
# The speed-up of sharded verification on one machine (docs/distributed.md, "Measured
# speed-up"): SPEC verified unsharded, then for each N its N shards run by GNU parallel,
# `-j JOBS` processes of `--jobs 1` thread each, and merged. Prints a Markdown table of
# wall-clock seconds (shards and merge together) and checks that every merged answer
# equals the unsharded one.
#
#   benches/shard_speedup.sh SPEC "N1 N2 ..." [JOBS] [verify options]
#   benches/shard_speedup.sh specs/benchmarks/attitude_control.hnn "1 2 4 8" 2
#
# Needs GNU parallel (Debian: parallel) and python3; the binary is target/release/hnnc
# (or HNNC).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
hnnc=${HNNC:-$root/target/release/hnnc}
spec=$1
ns=$2
jobs=${3:-2}
shift $(($# < 3 ? $# : 3))
work=$(mktemp -d /tmp/hnnc-speedup.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$root"

now() { date +%s.%N; }
answers() { python3 -c 'import json,sys; print(" ".join(r["name"].replace(" ", "_") + "=" + r["answer"].replace(" ", "_") for r in json.load(open(sys.argv[1]))["results"]))' "$1"; }

t0=$(now)
"$hnnc" verify "$spec" --progress none --report "$work/whole.json" "$@" >/dev/null || true
t1=$(now)
whole=$(python3 -c "print(f'{$t1 - $t0:.2f}')")
expected=$(answers "$work/whole.json")
echo "unsharded ($(nproc) cores, default threads): $whole s: $expected"
echo
echo "| shards | processes x threads | wall s | speed-up | merged answers |"
echo "|---|---|---|---|---|"
for n in $ns; do
    dir=$work/n$n
    mkdir -p "$dir"
    t0=$(now)
    # parallel hands its command to a shell: the options are quoted for it (`--only "P on S"`).
    seq 0 $((n - 1)) | parallel -j "$jobs" "$(printf '%q ' "$hnnc" verify "$spec")" --shard "{}/$n" --jobs 1 \
        --progress none --report "$dir/part-{}.json" "$(printf '%q ' "$@")" ">/dev/null 2>&1" || true
    "$hnnc" merge "$dir"/part-*.json --report "$dir/merged.json" >/dev/null || true
    t1=$(now)
    got=$(answers "$dir/merged.json")
    same=$([ "$got" = "$expected" ] && echo "as unsharded" || echo "DIFFER: $got")
    python3 -c "print(f'| $n | $jobs x 1 | {$t1 - $t0:.2f} | {$whole / ($t1 - $t0):.2f} | $same |')"
    [ "$got" = "$expected" ] || exit 1
done
