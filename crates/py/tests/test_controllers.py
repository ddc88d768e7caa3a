"""The controllers as Python classes: the same arithmetic as in the simulator (replaying a
scenario's trace through the class gives its command sample by sample), the paper's
equations by hand, invalid gains naming the field, NaN never becoming torque."""

import math

import numpy as np
import pytest

import pmsm_servo as ps

TS = 1e-4
# Paper Table 1 nominal model: J (kg m^2), K_t (N m/A).
J, KT = 1.32e-3, 0.6732


def test_first_sample_of_the_adaptive_vsc_by_hand():
    c = ps.SlidingMode.paper_adaptive(TS)
    cmd = c.update(1.0, 0.0, 0.0, 0.0, 0.0)  # theta_d = 1 rad, at rest
    t = cmd.telemetry
    s = 100.0 * 1.0  # eq. 38: s = C e + de/dt
    assert t.s == pytest.approx(s, rel=1e-15)
    # eq. 39 at rest with theta_dd = 0, T_L = 0: u_eq = (J/K_t) C de/dt + (B/K_t) omega = 0.
    assert t.u_eq == pytest.approx(0.0, abs=1e-12)
    assert t.u_ks == pytest.approx(5.0 * s, rel=1e-15)  # K3 s, eq. 42
    # E_hat(0) = 0, so the first command has no switching part.
    assert t.e_hat == 0.0 and t.u_sw == 0.0
    assert cmd.iq_ref == pytest.approx(t.u_eq + t.u_sw + t.u_ks, rel=1e-15)
    assert not cmd.saturated and cmd.fault == 0
    # eq. 35 discretised: E_hat grows by T_s |s CB| / gamma per sample, CB = K_t / J.
    cmd = c.update(1.0, 0.0, 0.0, 0.0, 0.0)
    e_hat = TS * abs(s * KT / J) / 2000.0
    assert cmd.telemetry.e_hat == pytest.approx(e_hat, rel=1e-12) and c.e_hat == cmd.telemetry.e_hat
    assert cmd.telemetry.u_sw == pytest.approx(e_hat, rel=1e-12)  # E_hat sgn(s)
    assert cmd.iq_ref == pytest.approx(5.0 * s + e_hat, rel=1e-15)
    c.reset()
    assert c.update(0.0, 0.0, 0.0, 0.0, 0.0).iq_ref == 0.0


def test_pid_defaults_are_the_papers_gains():
    c = ps.Pid(TS)
    cmd = c.update(0.5, 0.0, 0.0, 0.0, 0.0)
    assert cmd.telemetry.p == pytest.approx(200.0 * 0.5)
    assert c.kind == "pid" and c.config["kp"] == 200.0 and c.config["ki"] == 10.0
    cas = ps.Cascade(TS)
    assert (cas.config["kp_pos"], cas.config["kp_speed"], cas.config["ki_speed"]) == (10.0, 5.0, 50.0)


@pytest.mark.parametrize("name", ["CVSC", "two-phase", "adaptive", "P-PI"])
def test_replaying_a_scenario_trace_gives_its_commands(name):
    """fig3 is paper mode without sensors: the controller saw the true theta, omega; the
    square-step reference has zero velocity and acceleration. Feeding each row to the class
    must give that row's i_q* exactly (same f64 arithmetic)."""
    sc = ps.scenario("fig3", set={"timing.duration": 1.0})
    tr = sc.run(name).trace
    presets = {
        "CVSC": ps.SlidingMode.paper_cvsc,
        "two-phase": ps.SlidingMode.paper_two_phase,
        "adaptive": ps.SlidingMode.paper_adaptive,
        "P-PI": ps.Cascade,
    }
    c = presets[name](sc.ts)
    iq = np.empty_like(tr["t"])
    s = np.empty_like(tr["t"])
    for k in range(len(iq)):
        cmd = c.update(tr["theta_ref"][k], tr["omega_ref"][k], 0.0, tr["theta"][k], tr["omega"][k])
        iq[k] = cmd.iq_ref
        s[k] = math.nan if cmd.telemetry.s is None else cmd.telemetry.s
    np.testing.assert_array_equal(iq, tr["iq_ref"])
    np.testing.assert_array_equal(s, tr["s"])


def test_general_constructor_reads_the_scenario_schema():
    c = ps.SlidingMode(TS, name="mine", c=50.0, k=1.0, switching={"kind": "sign", "q": 3.0},
                       limit={"max": 2.0})
    assert c.name == "mine" and c.ts == TS
    cmd = c.update(10.0, 0.0, 0.0, 0.0, 0.0)
    assert cmd.iq_ref == 2.0 and cmd.saturated
    assert "[[controllers]]" in c.to_toml() and 'kind = "sliding_mode"' in c.to_toml()
    st = ps.SuperTwisting.paper_comparison(TS)
    assert st.update(0.1, 0.0, 0.0, 0.0, 0.0).telemetry.u_sw is not None


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: ps.SlidingMode(TS, c=100.0, switching={"kind": "sign", "q": -1.0}), "switching.q"),
        (lambda: ps.SlidingMode(TS, c=-1.0, switching={"kind": "sign", "q": 1.0}), "c"),
        (lambda: ps.SlidingMode(TS, c=1.0, switching={"kind": "sign", "q": 1.0}, zz=1.0), "zz"),
        (lambda: ps.SlidingMode.paper_adaptive(0.0), "ts"),
        (lambda: ps.Pid(TS, kp=math.nan), "kp"),
        (lambda: ps.Cascade(TS, kp_pos=-2.0), "kp_pos"),
    ],
)
def test_invalid_gains_name_the_field(make, field):
    with pytest.raises(ps.ConfigError) as info:
        make()
    assert isinstance(info.value, ValueError)
    assert info.value.field == field
    assert f"`{field}`" in str(info.value)


def test_nan_never_becomes_torque():
    for c in (ps.SlidingMode.paper_adaptive(TS), ps.Pid(TS), ps.Cascade(TS), ps.SuperTwisting.paper_comparison(TS)):
        cmd = c.update(1.0, 0.0, 0.0, math.nan, 0.0)
        assert cmd.iq_ref == 0.0 and cmd.fault & 1, type(c)
        cmd = c.update(1.0, 0.0, 0.0, 0.0, 1e30)
        assert cmd.iq_ref == 0.0 and cmd.fault & 2, type(c)
