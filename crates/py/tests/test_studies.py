"""Sweeps and tuning: the same rows and summary as `pmsm sweep` / `pmsm tune`, spec errors
located, Ctrl-C stopping a sweep or a tuning cleanly."""

import json
import os
import signal
import threading

import numpy as np
import pandas as pd
import pytest

import pmsm_servo as ps


@pytest.fixture
def ctrl_c_soon():
    """SIGINT to this process 0.5 s into the test, while the work runs in Rust (the main
    thread waits there), raising KeyboardInterrupt however the process was started: a process
    started in the background by a non-interactive shell (`cmd &`, e.g. a CI script run with
    nohup) inherits SIGINT ignored and Python keeps it ignored, so the handler is installed
    for the test's duration (without it the hours-long work below would run to its end)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    yield
    timer.cancel()
    signal.signal(signal.SIGINT, old)


def test_sweep_equals_the_cli_runs_csv(pmsm, tmp_path):
    out = tmp_path / "cli"
    p = pmsm("sweep", "fig3-robust", "--runs", 3, "--seed", 5, "--jobs", 2, "--no-plots", "--out", out)
    assert p.returncode == 0, p.stderr
    r = ps.sweep("fig3-robust", runs=3, seed=5, jobs=1)
    ours = pd.DataFrame(r.runs)
    theirs = pd.read_csv(out / "runs.csv")
    assert list(ours.columns) == list(theirs.columns)
    assert r.rows == len(theirs) == 3 * 4
    pd.testing.assert_frame_equal(ours.fillna(-1), theirs.fillna(-1), check_dtype=False)
    assert r.summary == json.loads((out / "summary.json").read_text())
    assert r.summary_markdown == (out / "summary.md").read_text()
    assert r.out is None and r.files == []


def test_sweep_writes_its_files_when_asked_and_shards(tmp_path):
    r = ps.sweep("fig3-robust", runs=4, seed=5, jobs=2, out=tmp_path / "s")
    assert (tmp_path / "s" / "runs.csv").is_file() and (tmp_path / "s" / "summary.json").is_file()
    assert {f.name for f in r.files} >= {"runs.csv", "summary.json", "summary.md", "sweep.json"}
    shard = ps.sweep("fig3-robust", runs=4, seed=5, shard=(2, 2))
    assert shard.summary is None and list(np.unique(shard.runs["run"])) == [1, 3]
    rows = pd.DataFrame(r.runs)
    np.testing.assert_array_equal(rows[rows["run"] % 2 == 1]["iae"].to_numpy(), shard.runs["iae"])
    with pytest.raises(ValueError, match="bad --shard `3/2`"):
        ps.sweep("fig3-robust", shard="3/2")
    with pytest.raises(ValueError, match="`jobs` must be >= 1"):
        ps.sweep("fig3-robust", jobs=0)


def test_sweep_spec_error_names_the_key_path(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('name = "bad"\nbase = "fig3"\nruns = 2\nseed = 1\n\n[[vary]]\npath = "motor.j"\nmode = "relative"\n'
                    'dist = "uniform"\nlow = 0.5\nhigh = -0.5\n')
    with pytest.raises(ps.ScenarioError) as info:
        ps.sweep(spec)
    assert info.value.path.startswith("vary[0]") and info.value.file == str(spec)
    assert info.value.line is not None


def test_ctrl_c_stops_a_sweep_cleanly(tmp_path, ctrl_c_soon):
    out = tmp_path / "long"
    with pytest.raises(KeyboardInterrupt):
        ps.sweep("fig3-robust", runs=100000, seed=1, jobs=2, out=out)
    assert not (out / "runs.csv").exists(), "an interrupted sweep writes no runs.csv"
    # The interpreter is usable afterwards and the next sweep runs normally.
    assert ps.sweep("fig3-robust", runs=1, seed=1).rows == 4


def test_ctrl_c_stops_a_tune_cleanly(tmp_path, ctrl_c_soon):
    out = tmp_path / "long"
    # A budget of hours: 10^6 evaluations of a 4 s drive run.
    with pytest.raises(KeyboardInterrupt):
        ps.tune("fig3-drive-adaptive", max_evals=1_000_000, seed=1, jobs=2, out=out)
    assert not out.exists(), "an interrupted tuning writes nothing"
    # The interpreter is usable afterwards and the next tuning runs normally.
    assert len(ps.tune("fig3-drive-adaptive", max_evals=4, seed=1).history["eval"]) == 4


def test_tune_equals_the_cli_and_does_not_depend_on_jobs(pmsm, tmp_path):
    out = tmp_path / "cli"
    p = pmsm("tune", "fig3-drive-adaptive", "--max-evals", 6, "--seed", 3, "--jobs", 2, "--out", out)
    assert p.returncode == 0, p.stderr
    a = ps.tune("fig3-drive-adaptive", max_evals=6, seed=3, jobs=1)
    b = ps.tune("fig3-drive-adaptive", max_evals=6, seed=3, jobs=2)
    assert a.best == b.best and a.best_objective == b.best_objective
    assert a.tuned_toml == (out / "tuned.toml").read_text()
    assert a.comparison["tuned"] == json.loads((out / "comparison.json").read_text())["tuned"]
    hist = pd.read_csv(out / "history.csv")
    assert list(hist.columns) == list(a.history)
    for col in hist.columns:
        # history.csv writes shortest round-trip numbers (pmsm_tune::output::num).
        np.testing.assert_array_equal(a.history[col], hist[col].to_numpy(), err_msg=col)
    assert a.best_objective <= a.start_objective
    assert list(a.best) == a.paths
