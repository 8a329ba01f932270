#!/usr/bin/env bash
# A sweep on a real Slurm: start a single-node cluster on localhost (Debian's slurm-wlm and munge,
# every file in a temporary directory), submit a 4-task array sweep with
# scripts/slurm/sweep.sbatch, merge the shards, and compare with the same sweep run locally:
# runs.csv must be byte-identical apart from its wall-clock column, summary.csv and the resolved
# sweep byte-identical.
#
# Needs root (to install the packages and run the daemons). Installs slurm-wlm and munge with
# apt-get when they are missing; skips, with a message and exit 0, only if they cannot be installed.
# Daemons are stopped and the temporary directory removed on every exit.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)

say() { echo "slurm-test: $*"; }

# ---- Packages.
have_all() { command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
  command -v sbatch >/dev/null && command -v munged >/dev/null; }
if ! have_all; then
  if [ "$(id -u)" != 0 ]; then
    say "SKIP: slurm-wlm and munge are not installed and this is not root (cannot apt-get install)"
    exit 0
  fi
  say "installing slurm-wlm and munge (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  # Keep the packages' own services (system munged, slurmctld, slurmd) from starting: this test
  # starts its own daemons, with every file in a temporary directory.
  policy=/usr/sbin/policy-rc.d
  made_policy=
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && made_policy=1
    trap 'rm -f "$policy"' EXIT
  fi
  log=$(mktemp /tmp/phaseswarm-slurm-apt.XXXXXX)
  installed=1
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge; } \
    >"$log" 2>&1 || installed=
  if [ -n "$made_policy" ]; then rm -f "$policy"; trap - EXIT; fi
  if [ -z "$installed" ] || ! have_all; then
    tail -n 20 "$log" || true
    rm -f "$log"
    say "SKIP: the packages slurm-wlm and munge could not be installed (log above)"
    exit 0
  fi
  rm -f "$log"
fi
if [ "$(id -u)" != 0 ]; then
  say "FAIL: the daemons need root"
  exit 1
fi

# ---- The binary.
bin="$repo/target/release/phaseswarm"
if [ -n "${CARGO_TARGET_DIR:-}" ]; then bin="$CARGO_TARGET_DIR/release/phaseswarm"; fi
say "building $bin"
cargo build --release --quiet -p phaseswarm
[ -x "$bin" ] || { say "FAIL: no binary at $bin"; exit 1; }

# ---- A cluster in a temporary directory.
tmp=$(mktemp -d /tmp/phaseswarm-slurm.XXXXXX)
chmod 755 "$tmp"
mkdir -p "$tmp"/{munge,state,spool,log,run,out}
chmod 755 "$tmp/munge"
pids=()
cleanup() {
  local rc=$?
  set +e
  if [ -f "$tmp/slurm.conf" ] && [ -n "${jobid:-}" ]; then
    SLURM_CONF="$tmp/slurm.conf" scancel "$jobid" >/dev/null 2>&1
  fi
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  done
  if [ "$rc" != 0 ]; then
    for f in "$tmp"/log/*; do [ -f "$f" ] && { echo "---- $f"; tail -n 30 "$f"; }; done
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

say "munge key and daemon in $tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --force --foreground --key-file="$tmp/munge/munge.key" \
  --socket="$tmp/munge/munge.socket" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/log/munged.log" --seed-file="$tmp/munge/munged.seed" \
  >"$tmp/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$tmp/munge/munge.socket" ] || { say "FAIL: munged did not start"; exit 1; }

host=$(hostname -s 2>/dev/null || hostname)
cpus=$(nproc)
port=$((20000 + (RANDOM % 5000) * 2))
cat >"$tmp/slurm.conf" <<EOF
# A throw-away single-node cluster for scripts/ci/slurm-test.sh.
ClusterName=phaseswarm-ci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmdParameters=config_overrides
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=psnode NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=psnode Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$tmp/slurm.conf"

say "slurmctld and slurmd on $host (ports $port, $((port + 1)))"
slurmctld -D -i -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N psnode -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=
for _ in $(seq 100); do
  if sinfo -h -n psnode -o '%t' 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then up=1; break; fi
  sleep 0.2
done
[ -n "$up" ] || { say "FAIL: the node did not come up"; sinfo -N -l || true; exit 1; }
sinfo

# ---- The sweep, as a 4-task array, then merged.
sweep="$repo/crates/phaseswarm-testkit/fixtures/small.toml"
out="$tmp/out/slurm"
say "submitting a 4-task array sweep of $sweep"
jobid=$(PHASESWARM="$bin" sbatch --parsable --wait --array=0-3 --cpus-per-task=1 \
  --output="$tmp/log/task-%a.out" --chdir="$tmp" \
  "$repo/scripts/slurm/sweep.sbatch" "$sweep" "$out") || {
  say "FAIL: the array job failed"
  cat "$tmp"/log/task-*.out 2>/dev/null || true
  exit 1
}
jobid=${jobid%%;*}
say "array job $jobid done"
for k in 0 1 2 3; do
  [ -f "$out/shard-$k-of-4/runs.csv" ] || { say "FAIL: shard $k wrote no runs.csv"; cat "$tmp/log/task-$k.out"; exit 1; }
  tail -n 1 "$tmp/log/task-$k.out"
done
"$bin" merge "$out"/shard-*-of-4 --out "$tmp/out/merged"
"$bin" sweep "$sweep" --out "$tmp/out/local" --jobs 2 >/dev/null 2>&1

# ---- Same results.
strip() { sed 's/,[^,]*$//' "$1"; }
strip "$tmp/out/local/runs.csv" >"$tmp/local.csv"
strip "$tmp/out/merged/runs.csv" >"$tmp/merged.csv"
if ! cmp "$tmp/local.csv" "$tmp/merged.csv"; then
  diff "$tmp/local.csv" "$tmp/merged.csv" | head -20
  say "FAIL: runs.csv of the Slurm sweep differs from the local sweep"
  exit 1
fi
for f in summary.csv sweep.resolved.toml shard.json; do
  cmp "$tmp/out/local/$f" "$tmp/out/merged/$f" || { say "FAIL: $f differs"; exit 1; }
done
runs=$(($(wc -l <"$tmp/out/merged/runs.csv") - 1))
say "PASS: $runs runs over 4 Slurm array tasks, merged, identical to the local sweep"
