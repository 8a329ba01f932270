#!/usr/bin/env bash
# scripts/same-results.sh NEW_BINARY BASE_BINARY
# Runs both binaries on the same set of runs and compares every output file byte for byte
# (summary.json without its wall_clock_s line; CSV columns named *wall* dropped). Prints "SAME" or
# the differing files; exit 1 on any difference. For speed work that must not change a bit:
# build the old commit, keep its binary, compare.
set -uo pipefail
[[ $# -eq 2 ]] || { echo "usage: scripts/same-results.sh NEW_BINARY BASE_BINARY" >&2; exit 2; }
NEW=$(realpath "$1"); BASE=$(realpath "$2")
ROOT=$(cd "$(dirname "$0")/.." && pwd)
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
runs=()
for m in forces cbf cbf-cos cbf-perturb cbf-rhr cbf-yield cbf-robust; do
  runs+=("m-$m|--method $m --seed 1003 --jitter 0.1")
done
for s in course-forest course-slalom; do runs+=("s-$s|$ROOT/scenarios/$s.toml --method cbf-cos"); done
runs+=("noise|--method cbf-robust --seed 1001 --jitter 0.1 --set faults.noise.model=uniform --set faults.noise.position=0.01 --set faults.noise.velocity=0.01 --set faults.noise.obstacle=0.01 --set faults.noise.margin=true")
runs+=("loss|--method cbf-cos --seed 1002 --jitter 0.1 --set faults.messages.loss=0.3 --set faults.messages.delay=2")
runs+=("fail|--method cbf-yield --seed 1004 --jitter 0.1 --set faults.failures.time=30 --set faults.failures.count=2")
runs+=("limit|--method cbf-perturb --seed 1005 --jitter 0.1 --set faults.input_limit.u_max=5")
runs+=("big|--robots 400 --method cbf-cos --threads 2")
bad=0
for r in "${runs[@]}"; do
  name=${r%%|*}; args=${r#*|}
  for b in base new; do
    bin=$BASE; [[ $b == new ]] && bin=$NEW
    # shellcheck disable=SC2086
    "$bin" run $args --out "$T/$b/$name" >/dev/null 2>"$T/$b.$name.err" || echo "exit $? ($b $name): $(tail -1 "$T/$b.$name.err")"
    [[ -f $T/$b/$name/summary.json ]] && sed -i '/"wall_clock_s"/d' "$T/$b/$name/summary.json"
  done
  if ! diff -rq "$T/base/$name" "$T/new/$name" >/dev/null; then
    echo "DIFFERENT: $name"; diff -rq "$T/base/$name" "$T/new/$name" | head -5; bad=1
  fi
done
# a small sweep (runs.csv / summary.csv), all methods
for b in base new; do
  bin=$BASE; [[ $b == new ]] && bin=$NEW
  "$bin" sweep $ROOT/studies/paper/methods.toml --replicates 3 --jobs 2 --out "$T/sw-$b" --force >/dev/null 2>&1 || echo "sweep exit $? ($b)"
  for f in "$T/sw-$b"/*.csv; do
    python3 - "$f" <<'PY'
import csv,sys
p=sys.argv[1]; rows=list(csv.reader(open(p)))
if not rows: sys.exit()
h=rows[0]; drop=[i for i,c in enumerate(h) if 'wall' in c]
out=[[c for i,c in enumerate(r) if i not in drop] for r in rows]
csv.writer(open(p,'w',newline='')).writerows(out)
PY
  done
done
for f in runs.csv summary.csv; do
  cmp -s "$T/sw-base/$f" "$T/sw-new/$f" || { echo "DIFFERENT: sweep $f"; bad=1; }
done
[[ $bad == 0 ]] && echo SAME
exit $bad
