#!/usr/bin/env bash
# The Python package (issue 12): builds the pmsm_servo wheel with maturin (pinned, from PyPI)
# in release, installs it into a fresh venv (crates/py/.venv, git-ignored) with the pinned
# test requirements, builds the `pmsm` binary the tests compare against, and runs the pytest
# suite crates/py/tests. Fails loudly if a tool cannot be installed or no test ran.
# Usage: .ci/py.sh        (env: PYTHON=python3)
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"
py="${PYTHON:-python3}"
venv=crates/py/.venv
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"

banner() {
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! $*" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
}

t0=$(date +%s)
rm -rf "$venv"
"$py" -m venv "$venv" || banner "CANNOT CREATE A VENV with $py: the Python package is NOT tested"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r crates/py/requirements-ci.txt \
  || banner "CANNOT INSTALL crates/py/requirements-ci.txt from PyPI: the Python package is NOT tested"
t1=$(date +%s)
echo "venv + pip install: $((t1 - t0)) s"

wheels="$CARGO_TARGET_DIR/wheels"
# A `maturin develop` leaves the extension in the source tree; it must not ride into the wheel.
rm -f crates/py/python/pmsm_servo/_native*.so
rm -f "$wheels"/pmsm_servo-*.whl
"$venv/bin/maturin" build --release --locked -m crates/py/Cargo.toml --out "$wheels" --quiet
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps "$wheels"/pmsm_servo-*.whl
t2=$(date +%s)
echo "wheel build + install: $((t2 - t1)) s ($(du -h "$wheels"/pmsm_servo-*.whl | cut -f1))"

cargo build --release --locked --quiet -p pmsm
export PMSM_BIN="$CARGO_TARGET_DIR/release/pmsm"
t3=$(date +%s)
echo "pmsm binary: $((t3 - t2)) s"

# Run from outside the source tree, so that `import pmsm_servo` is the installed wheel.
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
"$root/$venv/bin/python" -c 'import pmsm_servo, sys; print("testing", pmsm_servo.__file__, "on Python", sys.version.split()[0])'
set +e
"$root/$venv/bin/python" -m pytest "$root/crates/py/tests" -q -p no:cacheprovider
status=$?
set -e
echo "pytest: $(($(date +%s) - t3)) s"
case $status in
  0) ;;
  5) banner "pytest collected NO TEST in crates/py/tests" ;;
  *) banner "pytest FAILED (exit status $status)" ;;
esac
echo "Python package: built, installed, tested in $(($(date +%s) - t0)) s"
