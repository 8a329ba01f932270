#!/usr/bin/env bash
# Instructions per step of each variant of overhead.py under callgrind (load-independent):
# (Ir with 2S steps − Ir with S steps) / S, per variant (so one-time costs of the first call,
# such as numpy's C-API set-up, cancel out), and the binding's overhead in instructions per
# step against the Rust loop. Usage: instructions.sh [PYTHON] [ROBOTS] [STEPS]
set -euo pipefail
py=${1:-python3}
robots=${2:-1000}
steps=${3:-50}
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
ir() {
  PYTHONHASHSEED=0 valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" \
    "$py" "$here/overhead.py" --robots "$robots" --steps "$2" --only "$1" >/dev/null 2>"$tmp/log"
  grep -o 'Collected : [0-9]*' "$tmp/log" | grep -o '[0-9]*$'
}
declare -A per
for v in ${VARIANTS:-"rust" "step(n)" "rust nominal" "nominal"}; do
  a=$(ir "$v" "$steps")
  b=$(ir "$v" $((2 * steps)))
  per[$v]=$(( (b - a) / steps ))
  echo "$v: $(( per[$v] )) instructions/step"
done
echo "overhead step(n): $(( per['step(n)'] - per['rust'] )) instructions/step"
echo "overhead step(nominal=U): $(( per['nominal'] - per['rust nominal'] )) instructions/step"
