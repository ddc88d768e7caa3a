#!/usr/bin/env bash
# Wall-clock benchmark of the whole `pmsm paper` (all figures, with and without friction,
# fig3-drive, CSV traces, PNG/SVG plots, metrics, summary and report).
# Goal (issue 4): <= 2 s wall on 2 cores. Uses hyperfine when installed
# (`apt-get install hyperfine`), else a plain loop of timed runs.
# Usage: bench/paper_wall.sh [RUNS]   (default 5)
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
cargo build --release -p pmsm --quiet
bin=target/release/pmsm
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
echo "machine: $(nproc) cores; binary: $bin"
if command -v hyperfine >/dev/null 2>&1; then
  hyperfine --warmup 1 --runs "$runs" --export-markdown "$out/bench.md" \
    "$bin paper --out $out/paper > /dev/null"
  cat "$out/bench.md"
else
  echo "hyperfine not found; timing $runs runs with date"
  "$bin" paper --out "$out/paper" >/dev/null # warm-up
  best=""
  for _ in $(seq "$runs"); do
    t0=$(date +%s.%N)
    "$bin" paper --out "$out/paper" >/dev/null
    t1=$(date +%s.%N)
    dt=$(echo "$t1 - $t0" | bc -l)
    echo "run: ${dt} s"
    if [ -z "$best" ] || [ "$(echo "$dt < $best" | bc -l)" = 1 ]; then best=$dt; fi
  done
  echo "best of $runs: ${best} s"
fi
