#!/bin/bash
# The test of sharded verification on a real Slurm (docs/distributed.md): a one-node
# cluster on localhost runs contrib/slurm's job array and merge for a shipped spec, and
# the merged answers and flowpipe hull are compared with an unsharded run.
#
#   tests/slurm/run.sh [HNNC_BINARY]      (default target/release/hnnc; run as root)
#
# Installs Debian's slurm-wlm and munge when missing, starts munged, slurmctld and slurmd,
# and stops the daemons it started on exit. Exit 0 when the comparison holds.
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
hnnc=$(realpath "${1:-$root/target/release/hnnc}")
spec=specs/left_turn.hnn
only=()
shards=3
[ -x "$hnnc" ] || { echo "error: no hnnc binary at $hnnc (cargo build --release)" >&2; exit 2; }

say() { echo "slurm test: $*"; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq slurm-wlm munge >/dev/null 2>&1 || {
        apt-get update -qq
        apt-get install -y -qq slurm-wlm munge >/dev/null
    }
fi

work=$(mktemp -d /tmp/hnnc-slurm.XXXXXX)
chmod 755 "$work"
started=()
cleanup() {
    local rc=$?
    if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ]; then
        scontrol shutdown >/dev/null 2>&1 || true
    fi
    sleep 1
    for pidfile in "${started[@]}"; do
        if [ -f "$pidfile" ]; then
            kill "$(cat "$pidfile")" 2>/dev/null || true
        fi
    done
    if [ $rc -ne 0 ]; then
        for log in "$work"/*.log "$work"/out/*.out; do
            [ -f "$log" ] && { echo "--- $log"; tail -n 30 "$log"; }
        done
    else
        rm -rf "$work"
    fi
    exit $rc
}
trap cleanup EXIT

# munge: a key, its run folder, the daemon (as the munge user, as Debian runs it).
if ! pgrep -x munged >/dev/null; then
    if [ ! -s /etc/munge/munge.key ]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    runuser -u munge -- munged --pid-file=/run/munge/munged-test.pid
    started+=(/run/munge/munged-test.pid)
fi
munge -n | unmunge >/dev/null

# A one-node cluster: this host with the CPUs and memory slurmd reads off it.
host=$(hostname -s)
node=$(slurmd -C | head -n 1 | sed 's/ UpTime=.*//')
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<CONF
ClusterName=hnnc-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CryptoType=crypto/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
MinJobAge=3600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -f "$SLURM_CONF"
started+=("$work/slurmctld.pid")
slurmd -f "$SLURM_CONF"
started+=("$work/slurmd.pid")
for _ in $(seq 1 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
    sleep 1
done
sinfo -h -o '%T' | grep -qE '^(idle|mixed|allocated)' || { echo "error: the node did not come up"; sinfo; exit 1; }
say "cluster up: $(sinfo -h -o '%N %c CPUs %T')"

# The sharded run through contrib/slurm, from the project root (the spec's networks are
# named relative to it).
cd "$root"
out=$work/out
read -r array merge < <(HNNC=$hnnc contrib/slurm/submit.sh "$shards" "$spec" "$out" "${only[@]}")
say "submitted array job $array and merge job $merge"
deadline=$((SECONDS + 1200))
while squeue -h -j "$array,$merge" 2>/dev/null | grep -q .; do
    [ $SECONDS -lt $deadline ] || { echo "error: the jobs did not finish in 20 minutes"; squeue; exit 1; }
    sleep 2
done
state=$(scontrol show job "$merge" | grep -o 'JobState=[A-Z]*' | head -n 1)
exit_code=$(scontrol show job "$merge" | grep -o ' ExitCode=[0-9:]*' | head -n 1)
say "merge job: $state$exit_code"
[ -f "$out/report.json" ] || { echo "error: the merge job wrote no report"; exit 1; }
for k in $(seq 0 $((shards - 1))); do
    [ -f "$out/part-$k.json" ] || { echo "error: the array task $k wrote no part"; exit 1; }
done

# The unsharded run and sampled trajectories to compare with.
rc=0
"$hnnc" verify "$spec" "${only[@]}" --progress none --report "$work/whole.json" >/dev/null || rc=$?
case $rc in 0 | 1 | 3) ;; *) echo "error: the unsharded run failed ($rc)"; exit 1 ;; esac
rc=0
"$hnnc" simulate "$spec" "${only[@]}" --samples 200 --seed 5 --out "$work/traj.json" >/dev/null || rc=$?
case $rc in 0 | 1) ;; *) echo "error: simulate failed ($rc)"; exit 1 ;; esac

python3 - "$work/whole.json" "$out/report.json" "$work/traj.json" "$state$exit_code" <<'PY'
import json, sys
whole, merged, traj = (json.load(open(p)) for p in sys.argv[1:4])
job = sys.argv[4]
assert merged.get("merged", {}).get("count") == 3, "the merged report does not name its 3 shards"
assert merged["merged"]["parts"] == [0, 1, 2], "the merged report does not list parts 0, 1, 2"
a, b = whole["results"], merged["results"]
assert [r["name"] for r in a] == [r["name"] for r in b], "blocks differ"
code = 1 if any(r["verdict"] == "unsafe" for r in b) else 3 if any(r["verdict"] == "unknown" for r in b) else 0
assert job.endswith(f"ExitCode={code}:0"), f"the merge job ended {job}, expected exit code {code}"

def hull(r):
    h = None
    for e in r["flowpipe"]:
        h = [list(iv) for iv in e["box"]] if h is None else [
            [min(x[0], y[0]), max(x[1], y[1])] for x, y in zip(h, e["box"])]
    return h

for x, y, t in zip(a, b, traj["blocks"]):
    name = x["name"]
    assert (x["verdict"], x["answer"]) == (y["verdict"], y["answer"]), \
        f"{name}: merged {y['verdict']}/{y['answer']}, unsharded {x['verdict']}/{x['answer']}"
    print(f"slurm test: {name}: {y['answer']} (unsharded {x['answer']}), {y['stats']['cells']} cell runs")
    if x["verdict"] != "safe":
        continue
    hw, hm = hull(x), hull(y)
    pts = [s for tr in t["trajectories"] for s in tr["states"]]
    for i, (iw, im) in enumerate(zip(hw, hm)):
        lo = min(p[i] for p in pts)
        hi = max(p[i] for p in pts)
        for which, iv in (("unsharded", iw), ("merged", im)):
            assert iv[0] - 1e-9 <= lo and hi <= iv[1] + 1e-9, \
                f"{name}: state {i}: sampled [{lo}, {hi}] not inside the {which} hull {iv}"
        # Both enclose the same reachable set: neither hull may be far wider.
        wm, ww = im[1] - im[0], iw[1] - iw[0]
        assert wm <= 2 * ww + 1e-9 and ww <= 2 * wm + 1e-9, f"{name}: state {i}: hulls {im} and {iw} differ"
    print(f"slurm test: {name}: merged hull {[[round(v, 4) for v in iv] for iv in hm]}")
print("slurm test: ok")
PY
