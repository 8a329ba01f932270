#!/usr/bin/env bash
# Instructions per run and per robot-step of the built-in narrow passage (20 robots, 200 s,
# 10,000 steps), counted by callgrind: the stable speed figure on a shared, noisy machine
# (wall-clock times vary with load; instruction counts do not).
#
#   scripts/bench-instructions.sh [BINARY] [METHOD]
#   PARTS="run sweep threads" scripts/bench-instructions.sh ...   (the default: run only)
#
# BINARY defaults to target/release/phaseswarm (built first if missing), METHOD to cbf-cos.
# Parts (environment variable PARTS, space-separated):
#   run      a run with all outputs and one without trajectories.csv (`--no-trajectories`, what
#            a sweep run costs minus its summary): instructions per run, per robot-step, and per
#            stage (inclusive counts of the functions that implement each stage; "sensing"
#            includes the pair table's shared terms, "decide" the controllers it feeds — the
#            controller appears on its own only where it is not inlined, and "exp" counts libm's
#            calls wherever they are made)
#   sweep    the methods study's sweep (studies/paper/methods.toml, forces/cbf/cbf-cos) with
#            SWEEP_REPLICATES (default 2) replicates, one job: instructions per run, and the
#            share spent outside the simulation (scene, records, runs.csv)
#   threads  `phaseswarm bench --threads 2` at THREADS_ROBOTS (default 100000) robots, callgrind
#            per thread: instructions per step on the calling thread (serial: what the pool
#            waits for) and on the pool, and the speed-up they allow (Amdahl: (serial + pool) /
#            (serial + pool / 2)), an upper bound for the wall-clock speed-up on 2 free cores
#   floor    the arithmetic floor: the core crate's `arithmetic_floor` example (only the
#            per-neighbour equations — Eq. 4 with libm exp, Eq. 8/9 sums, Eq. 13 rows normalized,
#            the nominal tested against them — for 200,000 robot-steps × 6.2 neighbours, on flat
#            arrays): instructions per robot-step, the scalar bit-identical lower bound of a run
# Needs valgrind. KEEP=1 keeps the callgrind files.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/phaseswarm}
METHOD=${2:-cbf-cos}
PARTS=${PARTS:-run}
if [[ ! -x $BIN ]]; then
  cargo build --release -q
fi
BIN=$(realpath "$BIN")
command -v valgrind >/dev/null || { echo "error: valgrind is not installed" >&2; exit 2; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT; [[ -n ${KEEP:-} ]] && trap - EXIT && echo "kept $TMP"
ROBOT_STEPS=$((20 * 10000))

stage() { # inclusive Ir of the first function matching $2 in annotate output $1
  grep -E "$2" "$1" | head -1 | awk '{gsub(",", "", $1); print $1}' || true
}

collected() { # total Ir from a valgrind log
  grep -E "Collected" "$1" | awk '{print $4}' | tr -d ,
}

report() { # label, extra args
  local label=$1; shift
  local out=$TMP/cg.$label
  valgrind --tool=callgrind --callgrind-out-file="$out" "$BIN" run --method "$METHOD" "$@" \
    --out "$TMP/run-$label" >/dev/null 2>"$TMP/vg.$label"
  local total
  total=$(collected "$TMP/vg.$label")
  # From $TMP, so that annotate does not find the sources (it then splits inlined code apart).
  (cd "$TMP" && callgrind_annotate --inclusive=yes "$out" 2>/dev/null > "$out.txt")
  printf '%-18s %12s instructions/run %8.0f /robot-step\n' "$label" \
    "$total" "$(echo "$total / $ROBOT_STEPS" | bc -l)"
  for s in "sense+decide:sim::Simulation::decide \[" \
           "  sensing:sense::(SensorModel::observe_(scan|scan_fast|indexed)|ScanTable::rebuild_observing) \[" \
           "  decide:sim::stages::decide_and_integrate \[" \
           "  controller:controller::Controller::decide \[" \
           "    qp:qp::solve(_normalized)? \[" \
           "    exp (libm):w_exp_template.c:exp" \
           "measure:sim::Simulation::measure \[" \
           "apply:sim::Simulation::apply \[" \
           "diagnosis (end):DiagnosisRecorder::finish \[" \
           "outputs:RunWriter as phaseswarm_core::sim::(observer::)?Observer>::record \["; do
    local name=${s%%:*} pat=${s#*:}
    local ir
    ir=$(stage "$out.txt" "$pat")
    [[ -z $ir ]] && continue
    printf '  %-16s %12s %8.0f /robot-step\n' "$name" "$ir" \
      "$(echo "$ir / $ROBOT_STEPS" | bc -l)"
  done
}

sweep_part() {
  local reps=${SWEEP_REPLICATES:-2}
  local runs=$((3 * reps))
  local out=$TMP/cg.sweep
  valgrind --tool=callgrind --callgrind-out-file="$out" "$BIN" sweep studies/paper/methods.toml \
    --replicates "$reps" --jobs 1 --out "$TMP/sweep" --force >/dev/null 2>"$TMP/vg.sweep"
  local total sim
  total=$(collected "$TMP/vg.sweep")
  (cd "$TMP" && callgrind_annotate --inclusive=yes "$out" 2>/dev/null > "$out.txt")
  sim=$(stage "$out.txt" "sim::Simulation::run \[")
  printf 'sweep methods.toml (%d runs: forces, cbf, cbf-cos × %d), 1 job:\n' "$runs" "$reps"
  printf '  %-16s %12.0f instructions/run\n' "whole sweep" "$(echo "$total / $runs" | bc -l)"
  printf '  %-16s %12.0f instructions/run (%.1f %% of the sweep)\n' "simulation" \
    "$(echo "$sim / $runs" | bc -l)" "$(echo "100 * $sim / $total" | bc -l)"
}

threads_part() {
  local n=${THREADS_ROBOTS:-100000}
  # Two runs (1 and 4 timed steps, no warm-up) so that the set-up cancels: the difference is
  # three steps.
  local s
  for s in 1 4; do
    valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$TMP/cg.thr$s" \
      "$BIN" bench --robots "$n" --threads 2 --steps "$s" --repeats 1 --warmup 0 --method "$METHOD" \
      >/dev/null 2>"$TMP/vg.thr$s"
  done
  thread_ir() { # file prefix, main|pool
    local main=0 pool=0 f ir
    for f in "$1"-*; do
      ir=$(grep -E '^(summary|totals):' "$f" | head -1 | awk '{print $2}')
      if [[ $f == *-01 ]]; then main=$((main + ir)); else pool=$((pool + ir)); fi
    done
    if [[ $2 == main ]]; then echo "$main"; else echo "$pool"; fi
  }
  local m1 m4 p1 p4
  m1=$(thread_ir "$TMP/cg.thr1" main); m4=$(thread_ir "$TMP/cg.thr4" main)
  p1=$(thread_ir "$TMP/cg.thr1" pool); p4=$(thread_ir "$TMP/cg.thr4" pool)
  local serial pool
  serial=$(echo "($m4 - $m1) / 3" | bc -l)
  pool=$(echo "($p4 - $p1) / 3" | bc -l)
  printf 'bench --robots %d --threads 2 (%s), instructions per step:\n' "$n" "$METHOD"
  printf '  %-16s %12.0f %8.0f /robot\n' "serial" "$serial" "$(echo "$serial / $n" | bc -l)"
  printf '  %-16s %12.0f %8.0f /robot\n' "on the pool" "$pool" "$(echo "$pool / $n" | bc -l)"
  printf '  %-16s %12.2f×\n' "Amdahl, 2 cores" \
    "$(echo "($serial + $pool) / ($serial + $pool / 2)" | bc -l)"
}

floor_part() {
  cargo build --release -q -p phaseswarm-core --example arithmetic_floor || exit 2
  valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.floor" \
    target/release/examples/arithmetic_floor >/dev/null 2>"$TMP/vg.floor"
  local total
  total=$(collected "$TMP/vg.floor")
  (cd "$TMP" && callgrind_annotate --inclusive=yes "$TMP/cg.floor" 2>/dev/null > "$TMP/cg.floor.txt")
  local exp_ir
  exp_ir=$(stage "$TMP/cg.floor.txt" "w_exp_template.c:exp")
  echo "arithmetic floor (examples/arithmetic_floor.rs: per-neighbour equations only, 6.2 neighbours):"
  printf '  %-16s %12s %8.0f /robot-step\n' "whole" "$total" "$(echo "$total / $ROBOT_STEPS" | bc -l)"
  printf '  %-16s %12s %8.0f /robot-step\n' "  exp (libm)" "$exp_ir" "$(echo "$exp_ir / $ROBOT_STEPS" | bc -l)"
}

for part in $PARTS; do
  case $part in
    run)
      echo "phaseswarm run --method $METHOD (built-in narrow passage, $ROBOT_STEPS robot-steps), callgrind:"
      report with-outputs
      report no-trajectories --no-trajectories
      ;;
    sweep) sweep_part ;;
    threads) threads_part ;;
    floor) floor_part ;;
    *) echo "error: unknown part \"$part\" (expected run, sweep, threads or floor)" >&2; exit 2 ;;
  esac
done
