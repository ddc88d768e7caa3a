#!/usr/bin/env bash
# FMI 2.0 co-simulation FMUs (issue 13), checked with FMPy 0.3.x: installs FMPy + pytest into
# .ci/fmu/.venv (git-ignored), Rust's x86_64-pc-windows-gnu target and Debian's mingw-w64
# cross toolchain (when missing); builds the pmsm command and the FMU binary (`cargo build
# --release`) and the win64 DLL (`--target x86_64-pc-windows-gnu`), checks with
# x86_64-w64-mingw32-objdump that the DLL exports every fmi2* function of the FMI 2.0
# co-simulation interface (it cannot be run here); writes the fig3 and fig3-drive FMUs of both
# parts (linux64 + win64) and their `pmsm run --precision f64` traces under out/fmu/ and runs
# .ci/fmu/test_fmu.py. Fails loudly if a tool cannot be installed.
set -euo pipefail
cd "$(dirname "$0")/.."
fail() {
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  echo "!!! $1" >&2
  echo "!!! the FMUs are NOT checked" >&2
  echo "!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!" >&2
  exit 1
}
t0=$(date +%s)
tgt="${CARGO_TARGET_DIR:-target}"
py="${PYTHON:-python3}"
venv=.ci/fmu/.venv
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv" || fail "cannot create the venv $venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "fmpy>=0.3,<0.4" "pytest>=7" \
  || fail "CANNOT INSTALL FMPy 0.3.x from PyPI"
win=x86_64-pc-windows-gnu
if ! rustup target list --installed | grep -qx "$win"; then
  rustup target add "$win" || fail "CANNOT INSTALL the Rust target $win (rustup target add)"
fi
if ! command -v x86_64-w64-mingw32-gcc > /dev/null || ! command -v x86_64-w64-mingw32-objdump > /dev/null; then
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gcc-mingw-w64-x86-64; } \
    || fail "CANNOT INSTALL Debian's mingw-w64 cross toolchain (apt-get install gcc-mingw-w64-x86-64)"
fi
t1=$(date +%s)
echo "tools (venv + pip, rustup target, mingw-w64): $((t1 - t0)) s ($("$venv/bin/python" -c 'import fmpy; print("FMPy", fmpy.__version__)'))"
cargo build --release --quiet --locked -p pmsm -p pmsm-fmu
t2=$(date +%s)
echo "cargo build (linux64): $((t2 - t1)) s"
cargo build --release --quiet --locked -p pmsm-fmu --target "$win"
t3=$(date +%s)
echo "cargo build (win64 DLL, mingw-w64): $((t3 - t2)) s"
# Every function of the FMI 2.0 co-simulation interface (FMI 2.0.x spec, §2.1 and §4.2), in
# the DLL's export table.
dll="$tgt/$win/release/pmsm_fmu.dll"
exports=$(x86_64-w64-mingw32-objdump -p "$dll" | sed -n '/\[Ordinal\/Name Pointer\] Table/,/^$/p')
missing=""
for f in GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment \
  EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean \
  GetString SetReal SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate \
  SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative \
  SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus GetRealStatus \
  GetIntegerStatus GetBooleanStatus GetStringStatus; do
  grep -qw "fmi2$f" <<< "$exports" || missing="$missing fmi2$f"
done
[ -z "$missing" ] || fail "the win64 DLL does not export:$missing"
echo "win64 DLL: $(grep -c 'fmi2' <<< "$exports") fmi2* exports, all 34 of the CS interface ($(du -k "$dll" | cut -f1) KB)"
out=out/fmu
rm -rf "$out"
mkdir -p "$out"
for s in fig3 fig3-drive; do
  for part in controller closed-loop; do
    "$tgt/release/pmsm" fmu "$s" --controller adaptive --part "$part" --out "$out/$s-$part.fmu"
  done
  "$tgt/release/pmsm" run "scenarios/$s.toml" --precision f64 --out "$out/run-$s" > /dev/null
  mkdir -p "$out/$s"
  cp "$out/run-$s/$s/adaptive.csv" "$out/$s/adaptive.csv"
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
FMU_DIR="$out" "$venv/bin/python" -m pytest -q -s -p no:cacheprovider .ci/fmu/test_fmu.py
echo "FMU checks: $(($(date +%s) - t3)) s (total $(($(date +%s) - t0)) s)"
