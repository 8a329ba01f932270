#!/usr/bin/env bash
# The Python package: build the wheel from ./python in a fresh virtual environment
# (`pip install ./python[env]`, which runs maturin and cargo), install pytest, numpy and the
# MCAP readers (mcap, rosbags), and run python/tests — once without pandas and once with it
# (as_frame=True DataFrames) when pandas installs. PettingZoo's parallel_api_test and
# parallel_seed_test and Gymnasium's check_env run in tests/test_env.py. The CLI comparisons use
# target/release/phaseswarm (built here when it is
# missing). Prints the time of each phase. Exits non-zero on any failure.
#
# Environment: PYTHON (default python3, >= 3.9), PYTHON_TEST_VENV (default
# target/python-test/venv; removed and made afresh), PYTHON_TEST_PANDAS=0 to skip the pandas pass.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
say() { echo "python-test: $*"; }
t0=$(date +%s)
phase_start=$t0
phase() {
  local now
  now=$(date +%s)
  say "$1 took $((now - phase_start)) s"
  phase_start=$now
}

py=${PYTHON:-python3}
"$py" -c 'import sys; assert sys.version_info >= (3, 9), sys.version' \
  || { say "FAILED: $py is older than 3.9"; exit 1; }
venv=${PYTHON_TEST_VENV:-$repo/target/python-test/venv}
rm -rf "$venv"
mkdir -p "$(dirname "$venv")"
"$py" -m venv "$venv"
vpy="$venv/bin/python"
"$vpy" -m pip install --quiet --upgrade pip
phase "venv ($("$vpy" --version))"

if [ ! -x target/release/phaseswarm ]; then
  cargo build --release --quiet -p phaseswarm
  phase "cargo build --release -p phaseswarm (the CLI the tests compare with)"
fi
export PHASESWARM_BIN="$repo/target/release/phaseswarm"

# The package with its [env] extra (pettingzoo, gymnasium: the environments' tests run their
# API checks); without it when the extra cannot be installed (those tests then skip).
if "$vpy" -m pip install --quiet "./python[env]" pytest numpy; then
  phase "pip install ./python[env] pytest numpy (wheel build)"
else
  say "the [env] extra (pettingzoo, gymnasium) could not be installed: the environment tests are skipped"
  "$vpy" -m pip install --quiet ./python pytest numpy
  phase "pip install ./python pytest numpy (wheel build)"
fi
# Readers of the MCAP exports (test_mcap_export.py): the mcap reader and rosbags.
if "$vpy" -m pip install --quiet mcap rosbags; then
  phase "pip install mcap rosbags"
else
  say "mcap or rosbags could not be installed: the MCAP read-back tests are skipped"
fi

# From the repository root, so that `import phaseswarm` is the installed package.
"$venv/bin/pytest" -q python/tests -p no:cacheprovider
phase "pytest without pandas"

if [ "${PYTHON_TEST_PANDAS:-1}" != 0 ]; then
  if "$vpy" -m pip install --quiet pandas; then
    "$venv/bin/pytest" -q python/tests -p no:cacheprovider
    phase "pytest with pandas"
  else
    say "pandas could not be installed: the DataFrame pass is skipped"
  fi
fi
say "all passed in $(( $(date +%s) - t0 )) s"
