#!/usr/bin/env bash
# scripts/close-results.sh NEW_BINARY BASE_BINARY
# The guards of a change that may move results by rounding but must not change what they say
# (what replaces scripts/same-results.sh when bit-identical outputs are not required):
#   1. the exact scene (the built-in narrow passage, `phaseswarm run` defaults), every method:
#      the same termination, success and stall (both or neither, times within 0.05 s), and
#      trajectories within 1e-9 m over the first 10 s;
#   2. the 600-run methods study (studies/paper/methods.toml, `phaseswarm sweep`): per-run
#      outcomes (success, stall, termination, failure mode) identical in >= 98 % of the runs, and every
#      method's success rate within 2 points.
# Prints each check and "CLOSE" when all hold; exit 1 otherwise. JOBS (default 2) sweep jobs.
set -uo pipefail
[[ $# -eq 2 ]] || { echo "usage: scripts/close-results.sh NEW_BINARY BASE_BINARY" >&2; exit 2; }
NEW=$(realpath "$1"); BASE=$(realpath "$2")
ROOT=$(cd "$(dirname "$0")/.." && pwd)
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
for m in forces cbf cbf-cos cbf-perturb cbf-rhr cbf-yield cbf-robust; do
  for b in base new; do
    bin=$BASE; [[ $b == new ]] && bin=$NEW
    "$bin" run --method "$m" --out "$T/$b/$m" >/dev/null 2>"$T/$b.$m.err" \
      || echo "exit $? ($b $m): $(tail -1 "$T/$b.$m.err")"
  done
done
for b in base new; do
  bin=$BASE; [[ $b == new ]] && bin=$NEW
  "$bin" sweep "$ROOT/studies/paper/methods.toml" --jobs "${JOBS:-2}" --out "$T/sweep-$b" \
    --force >/dev/null 2>"$T/sweep-$b.err" || echo "sweep exit $? ($b): $(tail -1 "$T/sweep-$b.err")"
done
python3 - "$T" <<'PY'
import csv, json, sys
T = sys.argv[1]
ok = True
methods = ["forces", "cbf", "cbf-cos", "cbf-perturb", "cbf-rhr", "cbf-yield", "cbf-robust"]
print("exact scene (outcome, success / stall time, max trajectory difference over 0-10 s):")
for m in methods:
    s = [json.load(open(f"{T}/{b}/{m}/summary.json")) for b in ("base", "new")]
    def near(a, b):
        return (a is None) == (b is None) and (a is None or abs(a - b) <= 0.05)
    same = (s[0]["termination"] == s[1]["termination"]
            and near(s[0]["success_time"], s[1]["success_time"])
            and near(s[0]["stall_time"], s[1]["stall_time"]))
    rows = []
    for b in ("base", "new"):
        with open(f"{T}/{b}/{m}/trajectories.csv") as f:
            rows.append({(r["t"], r["robot"]): (float(r["x"]), float(r["y"]))
                         for r in csv.DictReader(f) if float(r["t"]) <= 10.0})
    keys = rows[0].keys() & rows[1].keys()
    worst = max(max(abs(rows[0][k][0] - rows[1][k][0]), abs(rows[0][k][1] - rows[1][k][1]))
                for k in keys)
    traj_ok = len(keys) == len(rows[0]) == len(rows[1]) and worst <= 1e-9
    ok &= same and traj_ok
    print(f"  {m:12} {s[0]['termination']}/{s[1]['termination']} "
          f"success {s[0]['success_time']}/{s[1]['success_time']} "
          f"stall {s[0]['stall_time']}/{s[1]['stall_time']} "
          f"traj {worst:.3g} m over {len(keys)} samples {'ok' if same and traj_ok else 'DIFFERENT'}")

def runs(b):
    with open(f"{T}/sweep-{b}/runs.csv") as f:
        return list(csv.DictReader(f))
base, new = runs("base"), runs("new")
key = lambda r: (r["method"], r["seed"])
nb = {key(r): r for r in new}
def outcome(r):
    return (r["success"], r["stall"], r["termination"], r["failure_mode"])
same = sum(outcome(r) == outcome(nb[key(r)]) for r in base if key(r) in nb)
share = same / len(base)
print(f"methods study: {len(base)} / {len(new)} runs, per-run outcome identical in {same} "
      f"({100 * share:.1f} %)")
ok &= len(base) == len(new) == len(nb) and share >= 0.98
for m in sorted({r["method"] for r in base}):
    rate = lambda rs: 100 * sum(r["success"] == "1" for r in rs if r["method"] == m) / \
        sum(r["method"] == m for r in rs)
    a, b = rate(base), rate(new)
    ok &= abs(a - b) <= 2.0
    print(f"  {m:12} success {a:.1f} % / {b:.1f} % ({b - a:+.1f} points)")
print("CLOSE" if ok else "NOT CLOSE")
sys.exit(0 if ok else 1)
PY
