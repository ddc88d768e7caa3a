#!/usr/bin/env bash
# Builds the browser page into OUT_DIR/index.html: one self-contained file (the wasm module
# embedded, base64), working from file:// and from any static server.
#
#   crates/web/build.sh OUT_DIR
#
# Needs the rustup target wasm32-unknown-unknown and python3 (.ci/web.sh installs the
# target). The module has no imports and the page has its own few lines of glue
# (crates/web/src/boundary.rs), so no wasm-bindgen CLI is needed. Cargo profile `web`
# (Cargo.toml: release with LTO and one codegen unit); PMSM_WEB_PROFILE=release overrides it.
set -euo pipefail
OUT=${1:?usage: crates/web/build.sh OUT_DIR}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
cd "$(dirname "$0")/../.."
TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
PROFILE=${PMSM_WEB_PROFILE:-web}
cargo build --locked --profile "$PROFILE" -p pmsm-web --target wasm32-unknown-unknown
python3 - crates/web/www/index.html "$TARGET_DIR/wasm32-unknown-unknown/$PROFILE/pmsm_web.wasm" "$OUT/index.html" <<'PY'
import base64, sys
page, wasm, out = sys.argv[1:]
html = open(page, encoding="utf-8").read()
b64 = base64.b64encode(open(wasm, "rb").read()).decode("ascii")
assert html.count("__WASM_BASE64__") == 1
html = html.replace("__WASM_BASE64__", b64)
open(out, "w", encoding="utf-8").write(html)
print(f"{out}: {len(html) // 1024} KiB (wasm {len(b64) * 3 // 4 // 1024} KiB)")
PY
