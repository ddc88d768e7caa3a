#!/usr/bin/env bash
# Gain and phase margins of `pmsm analyze` (issue 17) checked against python-control: builds
# the pmsm command, runs `pmsm analyze --what margins` for the P-PI cascade of fig3 and the
# PID of fig6 (frictionless: at rest the stick-slip friction holds the rotor against a small
# injection), installs python-control into .ci/analyze/.venv (git-ignored), loads each
# margins/freqresp.csv (the loop at the plant input) as an FRD (`control.frd`) and checks that
# `control.stability_margins` agrees with margins.json. Fails loudly if python-control
# cannot be installed.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
py="${PYTHON:-python3}"
venv=.ci/analyze/.venv
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
if ! "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "control>=0.10,<0.11"; then
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! CANNOT INSTALL python-control from PyPI: the margins are NOT checked !!!" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
fi
t1=$(date +%s)
echo "venv + pip install: $((t1 - t0)) s ($("$venv/bin/python" -c 'import control; print("python-control", control.__version__)'))"
cargo build --release --quiet --locked -p pmsm
t2=$(date +%s)
echo "cargo build: $((t2 - t1)) s"
out=out/ci-analyze
rm -rf "$out"
echo "machine: $(nproc) cores; load: $(cut -d' ' -f1-3 /proc/loadavg)"
for case in fig3:P-PI fig6:PID; do
  s=${case%%:*}
  c=${case#*:}
  target/release/pmsm analyze "$s" --controller "$c" --what margins --points 120 \
    --set 'friction={kind="none"}' --out "$out/$s-$c" > /dev/null
done
t3=$(date +%s)
echo "pmsm analyze: $((t3 - t2)) s"
"$venv/bin/python" .ci/analyze/check_margins.py "$out/fig3-P-PI/margins" "$out/fig6-PID/margins"
echo "analyze checks: total $(($(date +%s) - t0)) s"
