#!/usr/bin/env bash
# The browser page (crates/web, issue 15): installs the wasm32 target, wasm-bindgen-cli at the
# version in Cargo.lock, Chromium (Debian) and playwright-core (npm, driver only: it uses the
# system Chromium), builds the page with crates/web/build.sh and drives it headlessly
# (.ci/web-test.mjs): it loads from file:// and over HTTP, a gain change changes the plot and
# the metrics and they equal `pmsm run`'s, the exported TOML validates and reproduces the CLI
# run, bad input shows the CLI's located message and keeps the plot, the canvas is drawn.
# Prints the input → redrawn-plot timing (a benchmark, not an assertion).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
fail() { echo "==================== web.sh FAILED: $* ====================" >&2; exit 1; }
t0=$(date +%s)

rustup target add wasm32-unknown-unknown || fail "cannot install the rustup target wasm32-unknown-unknown"
WBG=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/"/, "", $3); print $3 }' Cargo.lock)
[ -n "$WBG" ] || fail "no wasm-bindgen in Cargo.lock"
if [ "$(wasm-bindgen --version 2>/dev/null | awk '{print $2}')" != "$WBG" ]; then
  ti=$(date +%s)
  if ! cargo install wasm-bindgen-cli --version "$WBG" --locked; then
    echo "NOTICE: 'cargo install wasm-bindgen-cli --version $WBG --locked' failed (its lock file" \
         "names a crate version this registry does not have); installing it unlocked" >&2
    cargo install wasm-bindgen-cli --version "$WBG" || fail "cannot install wasm-bindgen-cli $WBG"
  fi
  echo "wasm-bindgen-cli $WBG installed in $(( $(date +%s) - ti )) s"
fi
if ! command -v chromium > /dev/null; then
  (apt-get install -y chromium || (apt-get update && apt-get install -y chromium)) \
    || fail "cannot install chromium from Debian"
fi
NODE_DIR="$TARGET_DIR/web-ci"
mkdir -p "$NODE_DIR"
if [ ! -d "$NODE_DIR/node_modules/playwright-core" ]; then
  (cd "$NODE_DIR" && npm install --no-save --no-audit --no-fund playwright-core@1) \
    || fail "cannot install playwright-core from npm"
fi

cargo build --release -p pmsm || fail "cannot build pmsm"
PAGE="$TARGET_DIR/web-ci/page"
crates/web/build.sh "$PAGE" || fail "crates/web/build.sh"
NODE_DIR="$NODE_DIR" PMSM="$TARGET_DIR/release/pmsm" PAGE="$PAGE" \
  node .ci/web-test.mjs || fail "the page's headless test"
echo "web.sh: passed in $(( $(date +%s) - t0 )) s"
