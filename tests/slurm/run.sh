#!/usr/bin/env bash
# The quick preset through a real Slurm on this machine, compared with a local run.
#
# Installs Debian's slurm-wlm and munge (apt, as root or through sudo), starts munged,
# slurmctld and slurmd by hand (no systemd) on a one-node configuration in a temporary
# directory (its own munge socket and ports, nothing in /etc is changed; slurmd under
# `nice -n 19`, so the jobs run at low priority), then:
#   1. a local `wrinkling figures --preset quick` from an empty cache (the reference) and the
#      cost table of that cache;
#   2. `wrinkling slurm --partition nope` must fail with sbatch's error, exit 2;
#   3. `wrinkling slurm --preset quick` from another empty cache, packed by that cost table;
#      waits for every job (squeue, with a timeout), checks each ended COMPLETED;
#   4. every figure's JSON but its `cost` field, and every image, must equal the reference's.
# Stops the daemons it started and exits non-zero on any difference. Run by `just test-slurm`.
# WRINKLING_SLURM_TIMEOUT (seconds, default 3600) bounds the wait; KEEP=1 keeps the
# temporary directory; WRINKLING_SLURM_REFERENCE=DIR takes the reference's tasks from a copy
# of the cache DIR (one holding the quick preset, computed locally) instead of computing them;
# WRINKLING_SLURM_ONLY=FIG,.. runs only those figures (both runs); WRINKLING_BIN=PATH tests that
# binary instead of building target/release/wrinkling.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
timeout_s=${WRINKLING_SLURM_TIMEOUT:-3600}
say() { echo "test-slurm: $*" >&2; }

if [ "$(id -u)" -eq 0 ]; then sudo=""
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then sudo="sudo -n"
else say "slurmd and munged run as root: needs root or passwordless sudo"; exit 2
fi
need=()
command -v slurmctld >/dev/null || need+=(slurm-wlm)
command -v munged >/dev/null || need+=(munge)
if [ ${#need[@]} -gt 0 ]; then
    say "installing ${need[*]}"
    $sudo apt-get update -qq
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
if command -v jq >/dev/null; then json_sans_cost() { jq -S 'del(.cost)' "$1"; }
elif command -v python3 >/dev/null; then
    json_sans_cost() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); d.pop("cost"); print(json.dumps(d, sort_keys=True, indent=1))' "$1"; }
else say "needs jq or python3 to compare the figures' JSON"; exit 2
fi
if [ -n "${WRINKLING_BIN:-}" ]; then bin=$WRINKLING_BIN
else
    nice -n 19 cargo build --release --bins -q
    bin="$repo/target/release/wrinkling"
fi
only=()
[ -z "${WRINKLING_SLURM_ONLY:-}" ] || only=(--only "$WRINKLING_SLURM_ONLY")

work=$(mktemp -d /tmp/wrinkling-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
    for p in "${pids[@]}"; do $sudo kill "$p" 2>/dev/null || true; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
    if [ "${KEEP:-}" = 1 ]; then say "kept $work"; else $sudo rm -rf "$work"; fi
}
trap cleanup EXIT

# munge: a key of our own and a socket in the temporary directory.
mkdir -p "$work/munge" "$work/run" "$work/state" "$work/spool"
chmod 700 "$work/munge"
chmod 755 "$work/run"
if command -v mungekey >/dev/null; then
    $sudo mungekey --create --keyfile "$work/munge/munge.key"
else
    $sudo dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
    $sudo chmod 600 "$work/munge/munge.key"
fi
socket="$work/run/munge.socket"
$sudo munged -F --socket="$socket" --key-file="$work/munge/munge.key" \
    --pid-file="$work/run/munged.pid" --log-file="$work/munge/munged.log" \
    --seed-file="$work/munge/munged.seed" >"$work/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.2; done
[ -S "$socket" ] || { say "munged did not start:"; cat "$work/munged.out" >&2; exit 1; }

mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
conf="$work/slurm.conf"
cat >"$conf" <<EOF
ClusterName=wrinklingtest
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/filetxt
JobCompLoc=$work/jobcomp.txt
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MinJobAge=3600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"
$sudo slurmctld -D -f "$conf" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
sleep 2
$sudo nice -n 19 slurmd -D -N localhost -f "$conf" >"$work/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 60); do [ "$(sinfo -h -o %t 2>/dev/null)" = idle ] && break; sleep 1; done
if [ "$(sinfo -h -o %t 2>/dev/null)" != idle ]; then
    say "the node did not come up:"; tail -5 "$work/slurmctld.log" "$work/slurmd.log" >&2; exit 1
fi
say "Slurm is up ($(sinfo -h -o '%P %D node(s) %c CPUs %m MB'))"

# 1. The reference: one local process from an empty cache, and the costs it recorded.
t0=$(date +%s)
if [ -n "${WRINKLING_SLURM_REFERENCE:-}" ]; then
    cp -r "$WRINKLING_SLURM_REFERENCE" "$work/ref-data"
    say "the reference's tasks come from a copy of $WRINKLING_SLURM_REFERENCE"
fi
nice -n 19 "$bin" figures --preset quick "${only[@]}" --data "$work/ref-data" --out "$work/ref" --quiet >"$work/ref.out"
say "local run: $(( $(date +%s) - t0 )) s"
"$bin" costs --preset quick "${only[@]}" --data "$work/ref-data" --out "$work/quick-costs.json" >/dev/null

# 2. An unknown partition: one error line quoting sbatch's, exit 2.
set +e
"$bin" slurm --preset quick "${only[@]}" --data "$work/data" --partition nope >/dev/null 2>"$work/nope.err"
rc=$?
set -e
if [ $rc -ne 2 ] || [ "$(grep -c '^error: ' "$work/nope.err")" -ne 1 ] \
    || ! grep -q "^error: .*invalid partition specified: nope" "$work/nope.err"; then
    say "an unknown partition gave exit $rc and:"; cat "$work/nope.err" >&2; exit 1
fi

# 3. The Slurm run, packed by the recorded costs. The time limits get a wide margin: at nice
# 19 on two cores shared with other work, a task was seen taking 15 times its recorded seconds.
t0=$(date +%s)
"$bin" slurm --preset quick "${only[@]}" --data "$work/data" --out "$work/figures" \
    --costs "$work/quick-costs.json" --margin 100 --job-dir "$work/jobs" \
    | tee "$work/submit.out"
ids=$(sed -n 's/^.*\.sh: job \([0-9]*\)$/\1/p' "$work/submit.out" | paste -sd, -)
[ -n "$ids" ] || { say "no job ids in $work/jobs/state.json"; exit 1; }
while [ -n "$(squeue -h -j "$ids" -t PD,CF,R,CG,S -o %i 2>/dev/null)" ]; do
    if [ $(( $(date +%s) - t0 )) -gt "$timeout_s" ]; then
        say "jobs $ids still queued after $timeout_s s"; squeue >&2; scancel ${ids//,/ }; exit 1
    fi
    sleep 5
done
wall=$(( $(date +%s) - t0 ))
elements=$(grep -c . "$work/jobcomp.txt" || true)
failed=$(grep -v "JobState=COMPLETED" "$work/jobcomp.txt" || true)
if [ -n "$failed" ]; then
    say "jobs that did not complete:"; echo "$failed" >&2; tail -n 5 "$work"/jobs/logs/* >&2; exit 1
fi
say "Slurm run: $wall s for $elements jobs and array elements, all COMPLETED"

# 4. The same figures.
diffs=0
for ref in "$work"/ref/*.json; do
    name=$(basename "$ref" .json)
    got="$work/figures/$name.json"
    if [ ! -f "$got" ]; then say "$name.json missing"; diffs=$((diffs + 1)); continue; fi
    if ! diff <(json_sans_cost "$ref") <(json_sans_cost "$got") >"$work/$name.diff"; then
        say "$name.json differs beyond its cost:"; head -20 "$work/$name.diff" >&2; diffs=$((diffs + 1))
    fi
    for ext in svg png; do
        cmp -s "$work/ref/$name.$ext" "$work/figures/$name.$ext" || { say "$name.$ext differs"; diffs=$((diffs + 1)); }
    done
done
figures=$(ls "$work"/ref/*.json | wc -l)
# One figure per configuration file (figures/<fig>.toml).
want=$(ls figures/*.toml | wc -l)
[ -z "${WRINKLING_SLURM_ONLY:-}" ] || want=$(tr ',' '\n' <<<"$WRINKLING_SLURM_ONLY" | grep -c .)
[ "$figures" -eq "$want" ] || { say "$figures figures in the reference, not $want"; exit 1; }
if [ $diffs -gt 0 ]; then say "$diffs differences"; exit 1; fi
say "all $figures figures equal the local run's (JSON but cost, SVG, PNG); Slurm wall time $wall s"
