"""FMI 2.0 co-simulation FMUs of `pmsm fmu`, checked with FMPy (run by .ci/fmu.sh).

Environment: FMU_DIR holds <scenario>-<part>.fmu for fig3 and fig3-drive (both parts) and
<scenario>/adaptive.csv, the `pmsm run` trace of the same scenario.
"""

import csv
import ctypes
import os
import pathlib
import struct
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
)
from fmpy import calloc, free
from fmpy.validation import validate_fmu

DIR = pathlib.Path(os.environ["FMU_DIR"])
SCENARIOS = ["fig3", "fig3-drive"]
PARTS = ["controller", "closed-loop"]
TS = 1e-4
OK, DISCARD, ERROR = 0, 2, 3


def fmu_path(scenario, part):
    return str(DIR / f"{scenario}-{part}.fmu")


def trace(scenario):
    """The `pmsm run --precision f64` trace of the adaptive controller as arrays (empty
    cell: NaN)."""
    with open(DIR / scenario / "adaptive.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) if r[k] else np.nan for r in rows]) for k in rows[0]}


def same(a, b):
    """Bit-for-bit equal values (NaN equals NaN): the CSV holds shortest round-trip f64."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


class Logged:
    """FMI callbacks whose logger records (status, category, message)."""

    def __init__(self):
        self.messages = []

        def log(_env, _name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def last(self):
        return self.messages[-1] if self.messages else None


def open_slave(scenario, part, logged=None, init=True, params=None):
    path = fmu_path(scenario, part)
    md = read_model_description(path)
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(path),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="test",
    )
    slave.instantiate(callbacks=logged.callbacks if logged else None)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if init:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        for name, value in (params or {}).items():
            if isinstance(value, bool):
                slave.setBoolean([vr[name]], [value])
            elif isinstance(value, int):
                slave.setInteger([vr[name]], [value])
            else:
                slave.setReal([vr[name]], [value])
        slave.exitInitializationMode()
    return slave, vr, md


def status_of(call, *args):
    """The status an FMPy-wrapped call returns (FMPy raises above fmi2Warning)."""
    try:
        call(*args)
        return OK
    except FMICallException as e:
        return e.status


# ---- modelDescription.xml ----


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("part", PARTS)
def test_fmpy_validation_finds_no_problem(scenario, part):
    assert validate_fmu(fmu_path(scenario, part)) == []


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("part", PARTS)
def test_the_archive_carries_the_linux64_and_the_win64_binary(scenario, part):
    # .ci/fmu.sh builds the DLL with mingw-w64 (and checks its exports); it cannot run here.
    md = read_model_description(fmu_path(scenario, part))
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu_path(scenario, part)) as z:
        names = z.namelist()
        dll = z.read(f"binaries/win64/{ident}.dll")
        so = z.read(f"binaries/linux64/{ident}.so")
    assert f"binaries/win64/{ident}.dll" in names and f"binaries/linux64/{ident}.so" in names
    pe = int.from_bytes(dll[0x3C:0x40], "little")  # PE header offset (PE/COFF spec)
    assert dll[:2] == b"MZ" and dll[pe : pe + 4] == b"PE\0\0"
    assert int.from_bytes(dll[pe + 4 : pe + 6], "little") == 0x8664  # IMAGE_FILE_MACHINE_AMD64
    assert so[:4] == b"\x7fELF"


def test_the_controller_exposes_its_gains_and_nominal_model_as_parameters():
    md = read_model_description(fmu_path("fig3", "controller"))
    p = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    for name, unit, start in [
        ("c", "1/s", 100.0),
        ("k", "A.s/rad", 5.0),
        ("switching.gamma", "rad/(A2.s2)", 2000.0),
        ("model.j", "kg.m2", 1.32e-3),
        ("model.b", "N.m.s/rad", 0.093e-3),
        ("model.kt", "N.m/A", 0.6732),
    ]:
        assert p[name].unit == unit and float(p[name].start) == start, name
        assert p[name].variability == "fixed" and p[name].description
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert ins == ["theta_ref", "omega_ref", "alpha_ref", "theta", "omega"]
    assert outs == ["iq_ref", "s", "e_hat", "saturated", "fault"]


# ---- the closed loop against `pmsm run` ----


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_simulate_fmu_of_the_closed_loop_reproduces_pmsm_run(scenario):
    tr = trace(scenario)
    n = len(tr["t"])
    res = simulate_fmu(fmu_path(scenario, "closed-loop"), output_interval=TS, step_size=TS)
    assert np.allclose(res["time"][:n], tr["t"], rtol=0, atol=1e-12)
    ideal = np.all(np.isnan(res["u_d"][1:]))  # paper mode: no voltages
    assert ideal == (scenario == "fig3")
    # The plant state at t_k is row k (the CSV is written with --precision f64, so it holds
    # the exact f64 values: the 1e-9 rad is checked, and in fact 0 is found).
    err = np.max(np.abs(res["theta"][:n] - tr["theta"]))
    print(f"{scenario}: max |theta_FMU - theta_run| = {err:.3g} rad over {n} samples")
    assert err <= 1e-9
    for col in ["theta", "omega"]:
        assert same(res[col][:n], tr[col]), col
    # i_q: a state in drive mode; with the ideal source, the command of the last sample.
    assert same(res["i_q"][1 : n + 1] if ideal else res["i_q"][:n], tr["iq"])
    # Outputs of a sample (held over the step that follows it) appear one point later.
    for col in ["iq_ref", "s", "e_hat"] + ([] if ideal else ["u_d", "u_q"]):
        assert same(res[col][1 : n + 1], tr[col if col[0] != "u" else col.replace("_", "")]), col
    # What the controller gets at sample k, read at point k before the step (the trace has
    # the measurement columns in drive mode only; fig3's sensors are ideal: measured = true).
    meas = ("theta_meas", "omega_meas") if not ideal else ("theta", "omega")
    for out, col in [("theta_meas", meas[0]), ("omega_meas", meas[1]),
                     ("theta_d", "theta_ref"), ("omega_d", "omega_ref")]:
        assert same(res[out][:n], tr[col]), out


def test_the_drive_measurements_are_the_encoder_and_noise_not_the_true_state():
    # fig3-drive: 4096-count encoder after theta noise sigma = 2e-4 rad, PLL speed estimate.
    d = trace("fig3-drive")
    quantum = 2 * np.pi / 4096
    dev = np.abs(d["theta_meas"] - d["theta"])
    assert np.all(dev < quantum + 6 * 2e-4)
    assert np.max(dev) > quantum / 4


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_the_controller_fmu_stepped_against_the_closed_loop_plant_reproduces_the_adaptive_run(scenario):
    # The closed-loop FMU's plant with its controller's output replaced (command_mode = 1)
    # by the controller FMU's i_q*, Gauss-Seidel: read at t_k what the plant's sensors and
    # reference give the controller (theta_meas, omega_meas; theta_d, omega_d, alpha_d),
    # step the controller FMU on them, hand its i_q* to the plant, step the plant.
    # fig3-drive: encoder + PLL + noise, planned moves, dq current loops, supervisor, 11.1 A.
    tr = trace(scenario)
    n = len(tr["t"])
    ctl, cv, _ = open_slave(scenario, "controller")
    plant, pv, _ = open_slave(scenario, "closed-loop", params={"command_mode": 1})
    reads = [pv[x] for x in ["theta", "theta_d", "omega_d", "alpha_d", "theta_meas", "omega_meas"]]
    writes = [cv[x] for x in ["theta_ref", "omega_ref", "alpha_ref", "theta", "omega"]]
    outs = [cv[x] for x in ["iq_ref", "s", "e_hat"]]
    theta = np.empty(n)
    got = np.empty((n, 3))
    sent = np.empty(n)
    for k in range(n):
        t = k * TS
        th, *seen = plant.getReal(reads)
        theta[k] = th
        ctl.setReal(writes, seen)
        ctl.doStep(currentCommunicationPoint=t, communicationStepSize=TS)
        got[k] = ctl.getReal(outs)
        plant.setReal([pv["iq_in"]], [got[k, 0]])
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=TS)
        sent[k] = plant.getReal([pv["iq_ref"]])[0]
    dtheta = np.max(np.abs(theta - tr["theta"]))
    print(f"{scenario}: controller FMU + closed-loop plant vs pmsm run: max |dtheta| = {dtheta:.3g} rad, "
          f"max |d iq*| = {np.max(np.abs(got[:, 0] - tr['iq_ref'])):.3g} A")
    assert dtheta <= 1e-9
    assert same(theta, tr["theta"])
    # The controller's i_q* (its own 11.1 A limit in fig3-drive), s and Ê: the run's, bit for
    # bit; the plant sent exactly that command (the drive's limit equals the controller's).
    assert same(got[:, 0], tr["iq_ref"])
    assert same(got[:, 1], tr["s"])
    assert same(got[:, 2], tr["e_hat"])
    assert same(sent, tr["iq_ref"])
    if scenario == "fig3-drive":
        assert np.max(np.abs(tr["iq_ref"])) == 11.1  # the limit is reached: the test sees it
    for s in (ctl, plant):
        s.terminate()
        s.freeInstance()


def test_controller_parameters_are_tunable_before_initialisation():
    # Eq. 42 at t = 0 (theta = omega = 0, theta_d = 4, Ê(0) = 0): s = C·4,
    # u_eq = (Ĵ/K̂t)(C·0 + 0 + (B̂/Ĵ)·0) = 0, i_q* = u_eq + Ê sgn(s) + K s = K·C·4.
    for c, k in [(100.0, 5.0), (50.0, 2.0)]:
        ctl, cv, _ = open_slave("fig3", "controller", params={"c": c, "k": k})
        ctl.setReal([cv["theta_ref"]], [4.0])
        ctl.doStep(currentCommunicationPoint=0.0, communicationStepSize=TS)
        assert ctl.getReal([cv["iq_ref"], cv["s"]]) == [k * c * 4.0, c * 4.0]
        ctl.freeInstance()


# ---- FMU states ----


def outputs(slave, md):
    out = [v for v in md.modelVariables if v.causality == "output"]
    reals = slave.getReal([v.valueReference for v in out if v.type == "Real"])
    ints = slave.getInteger([v.valueReference for v in out if v.type == "Integer"])
    bools = slave.getBoolean([v.valueReference for v in out if v.type == "Boolean"])
    return np.array(reals).tobytes() + bytes(str(ints) + str(bools), "ascii")


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("part", PARTS)
def test_get_state_step_set_state_step_gives_identical_outputs(scenario, part):
    slave, vr, md = open_slave(scenario, part)
    rng = np.random.default_rng(1)
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    t = 0.0

    def run(steps, s=slave):
        nonlocal t
        seen = []
        for j in range(steps):
            # controller part: inputs that excite it; closed loop: a small extra load
            if part == "controller":
                s.setReal(inputs, [0.01 * j + 0.02, 0.0, 0.0, 0.01 * j, rng.normal()])
            else:
                s.setReal([vr["load_torque"]], [0.1 * rng.normal()])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=2 * TS)
            t += 2 * TS
            seen.append(outputs(s, md))
        return seen

    at_start = len(slave.serializeFMUstate(slave.getFMUstate()))
    run(300)
    state = slave.getFMUstate()
    t0, seed = t, rng.bit_generator.state
    first = run(200)
    slave.setFMUstate(state)
    t, rng.bit_generator.state = t0, seed
    again = run(200)
    assert first == again
    # Serialised (the state itself, not a log: the same size after 0 and 300 steps),
    # deserialised into the same instance and into a fresh one (only instantiated): the same.
    blob = slave.serializeFMUstate(state)
    assert len(blob) == at_start, (len(blob), at_start)
    restored = slave.deSerializeFMUstate(blob)
    slave.setFMUstate(restored)
    t, rng.bit_generator.state = t0, seed
    assert run(200) == first
    fresh, _, _ = open_slave(scenario, part, init=False)
    into = fresh.deSerializeFMUstate(blob)
    fresh.setFMUstate(into)
    t, rng.bit_generator.state = t0, seed
    assert run(200, fresh) == first
    print(f"{scenario} {part}: serialised state {len(blob)} bytes at every step count")
    for s, st in ((slave, state), (slave, restored), (fresh, into)):
        s.freeFMUstate(st)
    for s in (slave, fresh):
        s.terminate()
        s.freeInstance()


# ---- misuse: documented status, a logged reason, and the process survives ----


@pytest.mark.parametrize("part", PARTS)
def test_misuse_is_refused_with_the_documented_status_and_a_logged_reason(part):
    log = Logged()
    slave, vr, md = open_slave("fig3", part, logged=log, init=False)
    dll, c = slave.dll, slave.component
    first_input = next(v for v in md.modelVariables if v.causality == "input")
    first_output = next(v for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    param = next(v for v in md.modelVariables if v.causality == "parameter")

    def expect(status, words, call, *args):
        n = len(log.messages)
        assert status_of(call, *args) == status, words
        assert len(log.messages) > n, f"nothing logged for {words}"
        assert words in log.last()[2], log.last()

    # Calls in the wrong state.
    expect(ERROR, "not allowed in state Instantiated", slave.doStep, 0.0, TS)
    expect(ERROR, "not allowed in state Instantiated", slave.exitInitializationMode)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    if part == "controller":
        slave.setReal([vr["c"]], [-1.0])  # accepted now, refused at initialisation
        expect(ERROR, "c", slave.exitInitializationMode)
        slave.reset()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    slave.exitInitializationMode()
    # Unknown value references, wrong type, outputs, fixed parameters.
    expect(ERROR, "unknown value reference 9999", slave.getReal, [9999])
    expect(ERROR, "unknown value reference 9999", slave.setReal, [9999], [1.0])
    expect(ERROR, "is a Real, not a Integer", slave.getInteger, [first_input.valueReference])
    expect(ERROR, "is an output", slave.setReal, [first_output.valueReference], [1.0])
    expect(ERROR, "fixed after fmi2ExitInitializationMode", slave.setReal if param.type == "Real" else slave.setBoolean,
           [param.valueReference], [1.0] if param.type == "Real" else [True])
    expect(ERROR, "no String variables", slave.getString, [0])
    # NaN and infinite inputs: fmi2Discard, value unchanged.
    for bad in (float("nan"), float("inf"), float("-inf")):
        expect(DISCARD, "not finite", slave.setReal, [first_input.valueReference], [bad])
    assert slave.getReal([first_input.valueReference]) == [0.0]
    # Steps that are not a whole number of T_s, or not at the FMU's time.
    expect(ERROR, "not a whole number of the sample period", slave.doStep, 0.0, 1.5 * TS)
    expect(ERROR, "not a whole number of the sample period", slave.doStep, 0.0, 0.3 * TS)
    expect(ERROR, "need finite values and h > 0", slave.doStep, 0.0, -TS)
    expect(ERROR, "but the FMU is at t = 0", slave.doStep, 1.0, TS)
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=3 * TS)
    # NULL pointers.
    assert dll.fmi2GetReal(c, None, 1, None) == ERROR
    assert "is NULL" in log.last()[2]
    assert dll.fmi2SetFMUstate(c, None) == ERROR
    assert dll.fmi2GetFMUstate(c, None) == ERROR
    assert dll.fmi2DoStep(None, 0.0, TS, 0) == ERROR
    assert dll.fmi2GetReal(None, None, 0, None) == ERROR
    dll.fmi2FreeInstance(None)
    # A foreign FMU state and a garbage serialised state.
    junk = (ctypes.c_uint64 * 4)(1, 2, 3, 4)
    assert dll.fmi2SetFMUstate(c, ctypes.cast(junk, ctypes.c_void_p)) == ERROR
    assert "not made by this FMU" in log.last()[2]
    garbage = (ctypes.c_char * 16)(*b"PMSMFMU1garbage!")
    out = ctypes.c_void_p()
    assert dll.fmi2DeSerializeFMUstate(c, garbage, 16, ctypes.byref(out)) == ERROR and not out.value
    assert "bad magic" in log.last()[2]
    # A real serialised state, corrupted: another layout version, truncated, and a NaN in
    # the first real state variable (closed loop: theta, word 1 after k; controller: E_hat).
    st = slave.getFMUstate()
    good = slave.serializeFMUstate(st)
    slave.freeFMUstate(st)
    v = bytearray(good)
    v[8] = 1
    expect(ERROR, "layout version 1, this FMU reads version 2", slave.deSerializeFMUstate, bytes(v))
    expect(ERROR, "but its header says", slave.deSerializeFMUstate, good[:-8])
    expect(ERROR, "too short", slave.deSerializeFMUstate, good[:10])
    words = 20 + 8 + len(md.guid) + 1 + 24 + 9 * len(md.modelVariables) + 8
    at = words + (8 if part == "closed-loop" else 0)
    v = bytearray(good)
    v[at : at + 8] = struct.pack("<d", float("nan"))
    name = "theta (word 1)" if part == "closed-loop" else "e_hat (word 0)"
    expect(ERROR, f"state variable {name} is NaN", slave.deSerializeFMUstate, bytes(v))
    # Unsupported functions answer instead of crashing.
    assert dll.fmi2CancelStep(c) == ERROR
    assert dll.fmi2SetRealInputDerivatives(c, None, 0, None, None) == ERROR
    status = ctypes.c_int()
    assert dll.fmi2GetStatus(c, 0, ctypes.byref(status)) == DISCARD
    last = ctypes.c_double()
    assert dll.fmi2GetRealStatus(c, 2, ctypes.byref(last)) == OK and last.value == pytest.approx(3 * TS)
    # The instance still works after all of that.
    slave.doStep(currentCommunicationPoint=3 * TS, communicationStepSize=TS)
    slave.terminate()
    expect(ERROR, "not allowed in state Terminated", slave.doStep, 4 * TS, TS)
    slave.freeInstance()


def test_instantiate_refuses_a_wrong_guid_or_type_and_logs_why():
    log = Logged()
    path = fmu_path("fig3", "controller")
    md = read_model_description(path)
    d = extract(path)
    for guid, kind, words in [
        (b"{wrong}", 1, "does not match"),
        (md.guid.encode(), 0, "co-simulation (1) only"),
    ]:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
        c = slave.dll.fmi2Instantiate(b"x", kind, guid, pathlib.Path(d, "resources").as_uri().encode(),
                                      ctypes.byref(log.callbacks), 0, 0)
        assert not c
        assert words in log.last()[2]
    c = slave.dll.fmi2Instantiate(b"x", 1, md.guid.encode(), b"file:///nonexistent", ctypes.byref(log.callbacks), 0, 0)
    assert not c and "cannot read" in log.last()[2]
    assert slave.dll.fmi2Instantiate(b"x", 1, md.guid.encode(), None, None, 0, 0) is None
