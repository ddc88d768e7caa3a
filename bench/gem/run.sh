#!/usr/bin/env bash
# Peer cross-check of the pmsm-sim dq plant against gym-electric-motor (issue 3):
# creates bench/.venv (gitignored) with the pinned requirements, builds the openloop example,
# runs bench/gem/compare.py (accuracy vs a DOP853 rtol 1e-10 reference, agreement GEM vs
# ours, speed of both) and prints the tables. Outputs (CSV, results.json, overlay.png) go to
# out/gem/. Exits non-zero if GEM's default solver and ours differ by more than
# GEM_TOL_CURRENT amperes (default 1e-5) in i_d or i_q, or GEM_TOL_OMEGA rad/s (default
# 1e-4) in omega, or if anything fails.
# Usage: bench/gem/run.sh        (env: PYTHON=python3, GEM_TOL_CURRENT, GEM_TOL_OMEGA)
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${PYTHON:-python3}"
venv=bench/.venv
t0=$(date +%s)
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r bench/gem/requirements.txt
t1=$(date +%s)
echo "venv + pip install: $((t1 - t0)) s"
cargo build --release --quiet --locked -p pmsm-sim --example openloop
t2=$(date +%s)
echo "cargo build: $((t2 - t1)) s"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
"$venv/bin/python" bench/gem/compare.py --openloop target/release/examples/openloop --out out/gem \
  --tol-current "${GEM_TOL_CURRENT:-1e-5}" --tol-omega "${GEM_TOL_OMEGA:-1e-4}"
echo "comparison: $(($(date +%s) - t2)) s"
