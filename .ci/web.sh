#!/usr/bin/env bash
# The browser page (crates/web, issue 15): installs the wasm32 target, Chromium (Debian) and
# playwright-core (npm, the driver only: it uses the system Chromium), builds the page with
# crates/web/build.sh (no wasm-bindgen CLI: the module has its own few lines of glue) and
# drives it headlessly (.ci/web-test.mjs): it loads from file:// and over HTTP, a gain change
# changes the plot and the metrics and they equal `pmsm run`'s, the claim verdicts of Figs. 3
# and 6 equal `pmsm paper`'s, the exported TOML validates and reproduces the CLI run, bad
# input shows the CLI's located message and keeps the plot, hostile requests and a panic
# become messages (on the main thread and in a worker), the canvas is drawn, it simulates in
# Web Workers from file:// and over HTTP and says so (and on the main thread without them).
# Prints the input → redrawn-plot timing with the runs in Web Workers and on the main thread,
# interleaved edit by edit (A/B), beside the native time of the same engine calls (a
# benchmark, not an assertion).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
fail() { echo "==================== web.sh FAILED: $* ====================" >&2; exit 1; }
t0=$(date +%s)
uptime

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown || fail "cannot install the rustup target wasm32-unknown-unknown"
fi
if ! command -v chromium > /dev/null; then
  (apt-get install -y chromium || (apt-get update && apt-get install -y chromium)) \
    || fail "cannot install chromium from Debian"
fi
NODE_DIR="$TARGET_DIR/web-ci"
mkdir -p "$NODE_DIR"
if [ ! -d "$NODE_DIR/node_modules/playwright-core" ]; then
  command -v npm > /dev/null || (apt-get install -y npm || (apt-get update && apt-get install -y npm)) \
    || fail "cannot install npm from Debian"
  (cd "$NODE_DIR" && npm install --no-save --no-audit --no-fund playwright-core@1) \
    || fail "cannot install playwright-core from npm"
fi
echo "web.sh: tools ready after $(( $(date +%s) - t0 )) s"

cargo build --release --locked -p pmsm || fail "cannot build pmsm"
cargo build --release --locked -p pmsm-web --example native_timing || fail "cannot build the native timing baseline"
PAGE="$TARGET_DIR/web-ci/page"
crates/web/build.sh "$PAGE" || fail "crates/web/build.sh"
echo "web.sh: built after $(( $(date +%s) - t0 )) s"
NODE_DIR="$NODE_DIR" PMSM="$TARGET_DIR/release/pmsm" PAGE="$PAGE" \
  NATIVE="$TARGET_DIR/release/examples/native_timing" \
  node .ci/web-test.mjs || fail "the page's headless test"
uptime
echo "web.sh: passed in $(( $(date +%s) - t0 )) s"
