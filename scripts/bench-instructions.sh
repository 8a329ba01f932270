#!/usr/bin/env bash
# Instructions per run and per robot-step of the built-in narrow passage (20 robots, 200 s,
# 10,000 steps), counted by callgrind: the stable speed figure on a shared, noisy machine
# (wall-clock times vary with load; instruction counts do not).
#
#   scripts/bench-instructions.sh [BINARY] [METHOD]
#
# BINARY defaults to target/release/phaseswarm (built first if missing), METHOD to cbf-cos.
# Prints, for a run with all outputs and one without trajectories.csv (`--no-trajectories`,
# what a sweep run costs minus its summary), the instructions per run, per robot-step, and per
# stage (inclusive counts of the functions that implement each stage). Needs valgrind.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/phaseswarm}
METHOD=${2:-cbf-cos}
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

report() { # label, extra args
  local label=$1; shift
  local out=$TMP/cg.$label
  valgrind --tool=callgrind --callgrind-out-file="$out" "$BIN" run --method "$METHOD" "$@" \
    --out "$TMP/run-$label" >/dev/null 2>"$TMP/vg.$label"
  local total
  total=$(grep -E "Collected" "$TMP/vg.$label" | awk '{print $4}' | tr -d ,)
  # From $TMP, so that annotate does not find the sources (it then splits inlined code apart).
  (cd "$TMP" && callgrind_annotate --inclusive=yes "$out" 2>/dev/null > "$out.txt")
  printf '%-18s %12s instructions/run %8.0f /robot-step\n' "$label" \
    "$total" "$(echo "$total / $ROBOT_STEPS" | bc -l)"
  for s in "sense+decide:sim::Simulation::decide \[" \
           "  sensing:sense::SensorModel::observe_(scan|indexed) \[" \
           "  controller:controller::Controller::decide \[" \
           "    qp:qp::solve \[" \
           "measure:sim::Simulation::measure \[" \
           "apply:sim::Simulation::apply \[" \
           "outputs:RunWriter as phaseswarm_core::sim::Observer>::record \["; do
    local name=${s%%:*} pat=${s#*:}
    local ir
    ir=$(stage "$out.txt" "$pat")
    [[ -z $ir ]] && continue
    printf '  %-16s %12s %8.0f /robot-step\n' "$name" "$ir" \
      "$(echo "$ir / $ROBOT_STEPS" | bc -l)"
  done
}

echo "phaseswarm run --method $METHOD (built-in narrow passage, $ROBOT_STEPS robot-steps), callgrind:"
report with-outputs
report no-trajectories --no-trajectories
