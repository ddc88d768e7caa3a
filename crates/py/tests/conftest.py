"""Shared fixtures: the repository, the `pmsm` binary the results are compared against."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def pmsm():
    """Runs the built `pmsm` command (PMSM_BIN, else target/release/pmsm) and returns the
    CompletedProcess; never raises on a non-zero exit status."""
    exe = pathlib.Path(os.environ.get("PMSM_BIN", REPO / "target" / "release" / "pmsm"))
    if not exe.is_file():
        pytest.fail(f"the pmsm binary {exe} does not exist: build it (cargo build --release -p pmsm) or set PMSM_BIN")

    def run(*args, cwd=None):
        return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, cwd=cwd)

    return run
