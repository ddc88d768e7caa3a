#!/usr/bin/env bash
# Fuzzing (issue 10): installs the nightly toolchain and cargo-fuzz, then runs every target
# of fuzz/ for FUZZ_SECONDS (default 45) from the committed seed corpus (copied, so the
# checkout stays clean). Safe Rust only (unsafe is forbidden in these crates), so no
# sanitizer: --sanitizer none. Fails on any panic or timeout; the crashing input is left in
# fuzz/artifacts/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${FUZZ_SECONDS:-45}"

die() {
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! FUZZ: $*" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
}

rustup toolchain list | grep -q '^nightly' \
  || rustup toolchain install nightly --profile minimal \
  || die "cannot install the nightly toolchain"
cargo +nightly fuzz --version > /dev/null 2>&1 \
  || cargo install cargo-fuzz --locked \
  || die "cannot install cargo-fuzz"

targets=$(cargo +nightly fuzz list --fuzz-dir fuzz)
[ -n "$targets" ] || die "no fuzz targets found"
cargo +nightly fuzz build --fuzz-dir fuzz --sanitizer none || die "the fuzz targets do not build"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export TMPDIR="$work" # the merge target's shard directory goes here and is removed with it
for t in $targets; do
  echo "==== fuzz $t for ${secs}s ===="
  mkdir -p "$work/$t"
  log="$work/$t.log"
  if ! cargo +nightly fuzz run --fuzz-dir fuzz --sanitizer none "$t" "$work/$t" "fuzz/corpus/$t" -- \
      -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    die "target $t failed; the input is in fuzz/artifacts/$t/"
  fi
  grep -aE '^(#[0-9]+[[:space:]]+DONE|stat::number_of_executed_units|stat::new_units_added)' "$log" || tail -n 3 "$log"
done
echo "fuzz: all targets ran ${secs}s without a finding"
