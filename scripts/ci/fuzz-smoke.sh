#!/usr/bin/env bash
# Fuzz smoke test: run every cargo-fuzz target of fuzz/ for a bounded time (docs/fuzzing.md).
#
# Needs a nightly toolchain (cargo-fuzz builds with -Z flags). Without one it prints that fuzzing
# was skipped and why, and exits 0. With one it installs cargo-fuzz when absent
# (`cargo install cargo-fuzz --locked`), builds the targets, and runs each for FUZZ_SECONDS
# (30) seconds from its committed seed corpus (fuzz/seeds/TARGET, read only; new inputs go to
# target/fuzz-smoke/), one worker at a time at nice 10. A crash, a time-out (FUZZ_TIMEOUT, 5 s
# per input here: instrumented code on a loaded CI machine; the campaign uses 1 s) or an input
# over 2 GB of memory fails the script, and the input is left in target/fuzz-smoke/artifacts/.
#
# Environment: FUZZ_SECONDS (30), FUZZ_TIMEOUT (5), FUZZ_TARGETS (all targets, space separated),
# FUZZ_STRICT=1 to fail instead of skipping when cargo-fuzz cannot be installed.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
say() { echo "fuzz-smoke: $*"; }

seconds=${FUZZ_SECONDS:-30}
timeout=${FUZZ_TIMEOUT:-5}

if ! command -v rustup >/dev/null 2>&1; then
  say "skipped: rustup is not installed, so no nightly toolchain can be selected (cargo-fuzz needs nightly)"
  exit 0
fi
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
  say "skipped: no nightly toolchain (cargo-fuzz needs one; install it with: rustup toolchain install nightly)"
  exit 0
fi
say "nightly: $(rustup run nightly rustc --version)"

if ! cargo fuzz --version >/dev/null 2>&1; then
  say "cargo-fuzz is not installed: cargo install cargo-fuzz --locked"
  if ! cargo install cargo-fuzz --locked; then
    if [ "${FUZZ_STRICT:-0}" = 1 ]; then
      say "FAILED: cargo-fuzz could not be installed"
      exit 1
    fi
    say "skipped: cargo-fuzz could not be installed (see the error above)"
    exit 0
  fi
fi
say "$(cargo fuzz --version)"

cd "$repo/fuzz"
targets=${FUZZ_TARGETS:-$(cargo +nightly fuzz list)}
# Release build with debug assertions and overflow checks; no sanitizer (the code under test is
# safe Rust, and the sanitizer would only slow the search down).
flags=(-O -a -s none)
say "building: ${targets//$'\n'/ }"
cargo +nightly fuzz build "${flags[@]}"

out="$repo/target/fuzz-smoke"
status=0
for t in $targets; do
  mkdir -p "$out/corpus/$t" "$out/artifacts/$t"
  seeds="$repo/fuzz/seeds/$t"
  [ -d "$seeds" ] || { say "FAILED: no seed corpus $seeds"; exit 1; }
  say "$t: ${seconds} s from $(find "$seeds" -type f | wc -l) seeds"
  log="$out/$t.log"
  if nice -n 10 cargo +nightly fuzz run "${flags[@]}" "$t" "$out/corpus/$t" "$seeds" -- \
      -artifact_prefix="$out/artifacts/$t/" -max_total_time="$seconds" -timeout="$timeout" \
      -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    say "$t: ok, ${runs:-?} executions, no crash, time-out or memory blow-up"
  else
    say "FAILED: $t (log: $log; inputs: $out/artifacts/$t/)"
    grep -E "ERROR|panicked|SUMMARY" "$log" | head -20 || true
    status=1
  fi
done
exit $status
