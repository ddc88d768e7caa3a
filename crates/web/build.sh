#!/usr/bin/env bash
# Builds the browser page into OUT_DIR/index.html: one self-contained file (the wasm module
# and its wasm-bindgen glue are embedded), working from file:// and from any static server.
#
#   crates/web/build.sh OUT_DIR
#
# Needs the rustup target wasm32-unknown-unknown and wasm-bindgen-cli at the version of the
# `wasm-bindgen` crate in Cargo.lock (.ci/web.sh installs both), and python3.
set -euo pipefail
OUT=${1:?usage: crates/web/build.sh OUT_DIR}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
cd "$(dirname "$0")/../.."
TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
cargo build --release -p pmsm-web --target wasm32-unknown-unknown
GLUE=$(mktemp -d)
trap 'rm -rf "$GLUE"' EXIT
wasm-bindgen --target no-modules --no-typescript --out-dir "$GLUE" \
  "$TARGET_DIR/wasm32-unknown-unknown/release/pmsm_web.wasm"
python3 - crates/web/www/index.html "$GLUE/pmsm_web.js" "$GLUE/pmsm_web_bg.wasm" "$OUT/index.html" <<'EOF'
import base64, sys
page, glue, wasm, out = sys.argv[1:]
html = open(page, encoding="utf-8").read()
js = open(glue, encoding="utf-8").read()
b64 = base64.b64encode(open(wasm, "rb").read()).decode("ascii")
assert "</script" not in js
html = html.replace("/*WASM_BINDGEN_GLUE*/", js).replace("__WASM_BASE64__", b64)
open(out, "w", encoding="utf-8").write(html)
print(f"{out}: {len(html) // 1024} KiB (wasm {len(b64) * 3 // 4 // 1024} KiB)")
EOF
