"""Scenarios: the trace and metrics of `Scenario.run()` are those `pmsm run` writes for the
same scenario and overrides; bad input raises with the key path, line and column exactly as
the command prints them; divergence raises SimulationError with its time."""

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

import pmsm_servo as ps


def cli_run(pmsm, tmp_path, scenario_file, sets):
    out = tmp_path / "cli"
    args = ["run", scenario_file, "--out", out]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    p = pmsm(*args)
    assert p.returncode == 0, p.stderr
    return out


def assert_frame_equals_csv(df, csv_path):
    """The CSV holds values rounded to f32 (shortest repr) except t, and empty cells where
    the simulator has NaN (README "Output contract")."""
    csv = pd.read_csv(csv_path)
    assert list(df.columns) == list(csv.columns)
    assert len(df) == len(csv)
    np.testing.assert_array_equal(df["t"].to_numpy(), csv["t"].to_numpy())
    for c in csv.columns[1:]:
        ours, theirs = df[c].to_numpy(), csv[c].to_numpy(dtype=float)
        np.testing.assert_array_equal(np.isnan(ours), np.isnan(theirs), err_msg=c)
        # The CSV text is the shortest decimal that reads back to the f32 of the value.
        np.testing.assert_array_equal(ours.astype(np.float32)[~np.isnan(ours)],
                                      theirs.astype(np.float32)[~np.isnan(theirs)], err_msg=c)


@pytest.mark.parametrize("name,seconds", [("fig3", 1.0), ("fig3-drive", 0.6)])
def test_trace_and_metrics_equal_the_cli_outputs(pmsm, repo, tmp_path, name, seconds):
    sets = {"timing.duration": seconds}
    s = ps.scenario(repo / "scenarios" / f"{name}.toml", set=sets)
    out = cli_run(pmsm, tmp_path, repo / "scenarios" / f"{name}.toml", sets)
    metrics = json.loads((out / "metrics.json").read_text())[name]
    results = s.run()
    assert [r.controller for r in results] == s.controllers
    assert sorted(s.controllers) == sorted(metrics)
    for r in results:
        df = pd.DataFrame(r.trace)
        assert len(df) == round(seconds / s.ts)
        assert all(v.dtype == np.float64 and v.ndim == 1 for v in r.trace.values())
        slug = re.sub(r"[^a-z0-9_-]+", "-", r.controller.lower()).strip("-")
        assert_frame_equals_csv(df, out / name / f"{slug}.csv")
        assert r.metrics == metrics[r.controller]
    if s.drive:
        assert {"id", "ud", "uq", "theta_meas", "omega_meas"} <= set(results[0].trace)


def test_builtin_names_and_one_controller(repo):
    assert ps.builtins() == [
        "fig3", "fig4", "fig5", "fig6", "fig3-drive", "scurve-cogging", "fig3-drive-stale",
    ]
    assert "fig3-robust" in ps.builtins("sweep")
    s = ps.scenario("fig3", set={"timing.duration": 0.2})
    # A built-in is named as the user knows it (the CLI's messages say the same).
    assert s.file == "built-in fig3"
    by_name = s.run("adaptive")
    by_index = s.run(3)
    np.testing.assert_array_equal(by_name.trace["theta"], by_index.trace["theta"])
    with pytest.raises(KeyError, match="no controller `nope`"):
        s.run("nope")
    with pytest.raises(IndexError):
        s.run(9)


def test_with_set_and_to_toml(tmp_path):
    base = ps.scenario("fig3", set={"timing.duration": 0.3})
    slower = base.with_set({"motor.j": 2.64e-3})
    assert base.overrides == ["timing.duration=0.3"]
    assert slower.overrides == ["timing.duration=0.3", "motor.j=0.00264"]
    assert "j = 0.00264" in slower.to_toml() and "j = 1.32e-3" in base.to_toml()
    # The comments of the file are kept, and the text loads back to the same scenario.
    assert "# conventional VSC" in slower.to_toml()
    f = tmp_path / "slower.toml"
    f.write_text(slower.to_toml())
    again = ps.scenario(f)
    a, b = slower.run("adaptive"), again.run("adaptive")
    np.testing.assert_array_equal(a.trace["theta"], b.trace["theta"])
    # Doubling J changes the response (the override reached the plant).
    assert not np.array_equal(a.trace["theta"], base.run("adaptive").trace["theta"])


def test_bad_value_in_a_file_is_located_like_the_cli(pmsm, repo, tmp_path):
    text = (repo / "scenarios" / "fig3.toml").read_text().replace("j = 1.32e-3\n", "j = -1.0\n", 1)
    f = tmp_path / "bad.toml"
    f.write_text(text)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.startswith("j = -1.0"))
    with pytest.raises(ps.ScenarioError) as info:
        ps.scenario(str(f))
    e = info.value
    assert isinstance(e, ValueError)
    assert (e.path, e.line, e.file) == ("motor.j", line, str(f))
    assert e.column == 1 and e.snippet.splitlines()[1].endswith("j = -1.0")
    assert "must be > 0" in e.reason
    p = pmsm("validate", f)
    assert p.returncode == 2
    assert p.stderr == f"error: {e}\n"


def test_bad_override_and_unknown_key_name_the_path(pmsm, repo):
    with pytest.raises(ps.ScenarioError) as info:
        ps.scenario("fig3", set={"motor.r": -1.0})
    assert info.value.path == "motor.r"
    assert "(value from --set motor.r=-1.0)" in str(info.value)
    # The CLI is given the repository's file, Python the built-in: same message but the name.
    p = pmsm("validate", repo / "scenarios" / "fig3.toml", "--set", "motor.r=-1.0")
    assert p.returncode == 2
    assert p.stderr.replace(str(repo / "scenarios" / "fig3.toml"), "built-in fig3") == f"error: {info.value}\n"
    with pytest.raises(ps.ScenarioError, match="unknown field `jj`") as info:
        ps.scenario("fig3", set={"motor.jj": 1.0})
    assert info.value.path == "motor.jj"
    with pytest.raises(ps.ScenarioError, match="no built-in scenario `fig9`"):
        ps.scenario("fig9")
    with pytest.raises(ps.ScenarioError, match="cannot read"):
        ps.scenario("missing/none.toml")
    with pytest.raises(TypeError):
        ps.scenario("fig3", set={"motor.j": object()})


def test_syntax_error_has_line_and_column(tmp_path):
    f = tmp_path / "syntax.toml"
    f.write_text("name = \"x\"\n[timing\nts = 1e-4\n")
    with pytest.raises(ps.ScenarioError) as info:
        ps.scenario(f)
    assert info.value.line == 2 and info.value.column is not None


def test_divergence_raises_with_its_time(pmsm, repo, tmp_path):
    sets = {"timing.duration": 0.5, "limits.omega": 1.0}
    with pytest.raises(ps.SimulationError) as info:
        ps.scenario("fig3", set=sets).run("CVSC")
    e = info.value
    assert e.kind == "diverged" and e.controller == "CVSC"
    # Released from rest, |ω| reaches 1 rad/s only after some samples, well before 0.5 s.
    assert 0 < e.time < 0.5
    assert math.isclose(e.time / 1e-4, round(e.time / 1e-4), abs_tol=1e-6), "a sample boundary"
    assert str(e).startswith("built-in fig3: simulation diverged at t = ")
    assert f"t = {e.time:.6f} s" in str(e) and "(controller `CVSC`)" in str(e)
    # `pmsm run` fails the same way (exit 1), naming the divergence.
    p = pmsm("run", repo / "scenarios" / "fig3.toml", "--out", tmp_path / "div",
             *[a for k, v in sets.items() for a in ("--set", f"{k}={v}")])
    assert p.returncode == 1 and "simulation diverged at t = " in p.stderr
