#!/usr/bin/env bash
# C API and processor-in-the-loop checks (issue 14). Installs what it needs, fails loudly:
#   1. tools: rustup target thumbv7em-none-eabihf, Debian's qemu-system-arm and
#      gcc-arm-none-eabi (+ newlib), cbindgen (cargo install, once per machine);
#   2. the host C example test (gcc against libpmsm_ffi.a) and the header freshness check;
#   3. the C example compiled and linked for Cortex-M4F against the thumbv7em static library;
#   4. the PIL firmware, and one image per controller kind for the flash/RAM table;
#   5. `pmsm pil fig3 --controller adaptive` over 0.5 s on QEMU mps2-an386: PIL commands
#      identical to SIL bit for bit, fault injection, instruction counts (goal < 300).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

step() { printf '\n==== %s ====\n' "$*"; }
die() {
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! ffi-pil: $*" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
}

step "ffi-pil: tools"
if ! rustup target list --installed | grep -qx thumbv7em-none-eabihf; then
  rustup target add thumbv7em-none-eabihf || die "cannot install the thumbv7em-none-eabihf target"
fi
if ! command -v qemu-system-arm > /dev/null || ! command -v arm-none-eabi-gcc > /dev/null; then
  apt-get update -qq || die "apt-get update failed"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-system-arm gcc-arm-none-eabi \
    libnewlib-arm-none-eabi > /dev/null || die "cannot install qemu-system-arm / gcc-arm-none-eabi"
fi
# cbindgen as a tool, not a build-dependency: a build-dependency would compile it (syn,
# serde, toml, clap: ~3 min of CPU here) into every workspace build and test; installed
# once per machine, every later run only regenerates the header (< 1 s).
if ! command -v cbindgen > /dev/null; then
  cargo install cbindgen --locked --version 0.29.4 || die "cannot install cbindgen"
fi
qemu-system-arm --version | head -n 1
arm-none-eabi-gcc --version | head -n 1
cbindgen --version

step "ffi-pil: C header is up to date (cbindgen regenerated and compared)"
fresh="$(mktemp)"
(cd crates/ffi && cbindgen --quiet --config cbindgen.toml --output "$fresh")
if ! diff -u crates/ffi/include/pmsm.h "$fresh"; then
  die "crates/ffi/include/pmsm.h is stale: run (cd crates/ffi && cbindgen --config cbindgen.toml --output include/pmsm.h)"
fi
echo "header up to date"

step "ffi-pil: C example on the host (gcc, as a cargo test)"
cargo test -p pmsm-ffi --locked

step "ffi-pil: C example for Cortex-M4F against the thumbv7em static library"
cargo build -p pmsm-ffi --locked --release --target thumbv7em-none-eabihf \
  --no-default-features --features panic-handler
work="$(mktemp -d)"
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c99 -Os \
  -Wall -Wextra -Werror -Icrates/ffi/include --specs=nosys.specs -Wl,--gc-sections \
  -Wl,--no-warn-rwx-segments -Wl,-z,noexecstack \
  examples/c/pmsm_example.c target/thumbv7em-none-eabihf/release/libpmsm_ffi.a -lm \
  -o "$work/pmsm_example.elf" 2> "$work/ld.log" || { cat "$work/ld.log"; die "arm link failed"; }
arm-none-eabi-size "$work/pmsm_example.elf"

step "ffi-pil: firmware images (all controllers; one per kind for flash/RAM)"
fw=firmware/pil-m4
fwt="$fw/target"
elf="$fwt/thumbv7em-none-eabihf/release/pil-m4"
printf '| image | text (B) | data (B) | bss (B) | flash = text + data (B) | RAM = data + bss (B) |\n|---|---|---|---|---|---|\n' > "$work/sizes.md"
for kind in none smc stw pid cascade all; do
  case "$kind" in
    none) feats=(--no-default-features) ;;
    all) feats=() ;;
    *) feats=(--no-default-features --features "$kind") ;;
  esac
  # From the firmware's directory: its .cargo/config.toml (target, link script) applies.
  (cd "$fw" && cargo build --quiet --locked --release --target-dir target "${feats[@]}") \
    > "$work/fw-$kind.log" 2>&1 || { cat "$work/fw-$kind.log"; die "firmware build ($kind) failed"; }
  arm-none-eabi-size "$elf" | awk -v k="$kind" 'NR==2 { printf "| %s | %d | %d | %d | %d | %d |\n", k, $1, $2, $3, $1+$2, $2+$3 }' >> "$work/sizes.md"
done
cat "$work/sizes.md"

step "ffi-pil: PIL run of fig3's adaptive controller over 0.5 s (QEMU mps2-an386)"
out="$work/pil"
cargo build --quiet --locked --release -p pmsm
./target/release/pmsm pil fig3 --controller adaptive --duration 0.5 --out "$out" --firmware "$elf" \
  > "$work/pil.log" || { cat "$work/pil.log"; die "pmsm pil failed (PIL != SIL, or a fault injection failed)"; }
sed -n '/^## PIL vs SIL/,/^## Files/p' "$work/pil.log"
grep -q '"identical": true' "$out/pil.json" || die "PIL and SIL commands differ"
python3 - "$out/pil.json" <<'EOF' || die "a PIL acceptance check failed"
import json, sys
r = json.load(open(sys.argv[1]))
cmp = r["comparison"]
assert cmp["identical"] and cmp["samples_pil"] >= 5000, cmp
assert r["fault_injection"]["pass"], r["fault_injection"]
for s in r["fault_injection"]["samples"][:3]:
    assert s["iq_ref"] == 0.0 and s["fault"] != 0, s
n = r["cost"]["probes"]["adaptive"]["tracking"]["instructions"]
print(f"adaptive two-phase update: {n:.0f} instructions (goal < 300): {'met' if n < 300 else 'NOT met'}")
assert n < 300, n
EOF
for f in fig3/adaptive-pil.csv fig3/adaptive-sil-f32.csv fig3/fig3.png metrics.json summary.md pil.json; do
  [ -s "$out/$f" ] || die "pmsm pil did not write $f"
done
echo "ffi-pil passed."
