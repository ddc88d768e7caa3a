#!/usr/bin/env bash
# FMI 2.0 co-simulation FMUs (issue 13), checked with FMPy 0.3.x: builds the pmsm command and
# the FMU binary (`cargo build --release`), writes the fig3 and fig3-drive FMUs of both parts
# and their `pmsm run` traces under out/fmu/, installs FMPy + pytest into .ci/fmu/.venv
# (git-ignored) and runs .ci/fmu/test_fmu.py. Fails loudly if FMPy cannot be installed.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
py="${PYTHON:-python3}"
venv=.ci/fmu/.venv
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
if ! "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "fmpy>=0.3,<0.4" "pytest>=7"; then
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! CANNOT INSTALL FMPy 0.3.x from PyPI: the FMUs are NOT checked  !!!" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
fi
t1=$(date +%s)
echo "venv + pip install: $((t1 - t0)) s ($("$venv/bin/python" -c 'import fmpy; print("FMPy", fmpy.__version__)'))"
cargo build --release --quiet --locked -p pmsm -p pmsm-fmu
t2=$(date +%s)
echo "cargo build: $((t2 - t1)) s"
out=out/fmu
rm -rf "$out"
mkdir -p "$out"
for s in fig3 fig3-drive; do
  for part in controller closed-loop; do
    target/release/pmsm fmu "$s" --controller adaptive --part "$part" --out "$out/$s-$part.fmu"
  done
  target/release/pmsm run "scenarios/$s.toml" --out "$out/run-$s" > /dev/null
  mkdir -p "$out/$s"
  cp "$out/run-$s/$s/adaptive.csv" "$out/$s/adaptive.csv"
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
FMU_DIR="$out" "$venv/bin/python" -m pytest -q -s -p no:cacheprovider .ci/fmu/test_fmu.py
echo "FMU checks: $(($(date +%s) - t2)) s (total $(($(date +%s) - t0)) s)"
