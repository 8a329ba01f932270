#!/usr/bin/env bash
# The viewer in a real browser: build the release binary, make the narrow-passage run directory
# (built-in scene, cbf-cos, 200 s), its GIF and its viewer page, and open the page in Debian's
# headless Chromium with tests/browser/viewer.test.mjs (playwright-core driving /usr/bin/chromium;
# no browser is downloaded). Then the same on a down-sampled page (the notice must show).
#
# Installs what is missing: chromium (apt-get; needs root or sudo), node and npm (apt-get), the
# test's npm packages (npm ci, from tests/browser/package-lock.json). Exits non-zero on any
# failure, including a browser or package that cannot be installed.
#
# Screenshots of the checked pages are left in target/browser-test/.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
say() { echo "browser-test: $*"; }

as_root() {
  if [ "$(id -u)" = 0 ]; then "$@"
  elif command -v sudo >/dev/null 2>&1; then sudo "$@"
  else say "FAILED: need root or sudo to run: $*"; exit 1
  fi
}

apt_updated=
apt_install() {
  export DEBIAN_FRONTEND=noninteractive
  if [ -z "$apt_updated" ]; then
    as_root apt-get update -qq
    apt_updated=1
  fi
  as_root apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

# ---- Browser and node.
chromium_bin=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$chromium_bin" ]; then
  say "installing Debian's chromium (apt-get)"
  apt_install chromium
fi
[ -x "$chromium_bin" ] || { say "FAILED: no Chromium at $chromium_bin"; exit 1; }
say "$("$chromium_bin" --version 2>/dev/null | head -n1)"
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  say "installing node and npm (apt-get)"
  apt_install nodejs npm
fi
say "node $(node --version), npm $(npm --version)"
node_major=$(node -p 'process.versions.node.split(".")[0]')
if [ "$node_major" -lt 20 ]; then
  say "FAILED: playwright-core needs node >= 20, this is node $(node --version) (Debian 12's nodejs is 18; install node 20 or later)"
  exit 1
fi

# ---- The test's packages (playwright-core, pngjs), exactly as locked.
(cd tests/browser && npm ci --no-audit --no-fund --loglevel=error)

# ---- The binary, the run directory, the GIF and the pages.
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-$repo/target}/release/phaseswarm"
work=$(mktemp -d "${TMPDIR:-/tmp}/phaseswarm-browser-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
run="$work/narrow-passage"
"$bin" run --out "$run"
"$bin" animate "$run"
"$bin" view "$run"
"$bin" view "$run" --out "$work/downsampled.html" --max-samples 5000
size=$(wc -c <"$run/viewer.html")
[ "$size" -le 5000000 ] || { say "FAILED: the narrow-passage page is $size bytes (> 5 MB)"; exit 1; }

# ---- The browser.
artifacts="$repo/target/browser-test"
rm -rf "$artifacts"
mkdir -p "$artifacts"
cp "$run/animation.gif" "$run/viewer.html" "$artifacts/"
say "narrow-passage viewer ($size bytes)"
node tests/browser/viewer.test.mjs "$run/viewer.html" --chromium "$chromium_bin" --artifacts "$artifacts/full"
say "down-sampled viewer"
node tests/browser/viewer.test.mjs "$work/downsampled.html" --chromium "$chromium_bin" \
  --artifacts "$artifacts/downsampled" --expect-downsampled
say "passed (screenshots in target/browser-test/)"
