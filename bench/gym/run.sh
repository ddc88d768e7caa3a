#!/usr/bin/env bash
# Speed of the pmsm_servo Gymnasium environments against gym-electric-motor's env.step
# (issue 12): reuses bench/.venv of bench/gem (gym-electric-motor 3.0.3, pinned), adds the
# pinned maturin, builds and installs the pmsm_servo wheel (release), runs bench.py, which
# times GEM and ours in the same process and prints the ratios (also out/gym/results.json).
# Usage: bench/gym/run.sh     (env: PYTHON=python3, BENCH_SECONDS=2 per measurement,
#        PMSM_SERVO_WHEEL=path: install that wheel, e.g. the one .ci/py.sh built, instead of
#        building one here)
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${PYTHON:-python3}"
venv=bench/.venv
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$(pwd)/target}"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r bench/gem/requirements.txt \
  "$(grep '^maturin==' crates/py/requirements-ci.txt)"
wheel="${PMSM_SERVO_WHEEL:-}"
if [ -z "$wheel" ]; then
  wheels="$CARGO_TARGET_DIR/wheels"
  rm -f "$wheels"/pmsm_servo-*.whl crates/py/python/pmsm_servo/_native*.so
  "$venv/bin/maturin" build --release --locked --quiet -m crates/py/Cargo.toml --out "$wheels"
  wheel="$(ls "$wheels"/pmsm_servo-*.whl)"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheel"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
cd "$(mktemp -d)"
"$OLDPWD/$venv/bin/python" "$OLDPWD/bench/gym/bench.py" --out "$OLDPWD/out/gym"
