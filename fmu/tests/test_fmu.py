"""fmpy-side checks of target/fmu/WalkingController.fmu (built by `make fmu`). Ports 7780-7789."""
import re
import subprocess
import time
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
FMU = ROOT / "target/fmu/WalkingController.fmu"
SIM = ROOT / "target/release/icub-dynamics"
GEN = ROOT / "target/release/fmu-model-description"


@pytest.fixture(scope="module")
def fmu():
    assert FMU.is_file(), f"{FMU} is missing: run `make fmu`"
    return str(FMU)


def url(port):
    return f"udpm://239.255.76.67:{port}?ttl=0"


def test_fmpy_validate_reports_no_problem(fmu):
    assert validate_fmu(fmu) == []


def undated(xml: str) -> str:
    return re.sub(r' generationDateAndTime="[^"]*"', "", xml)


def test_packaged_model_description_is_the_generated_one(fmu):
    generated = subprocess.run([str(GEN), "-"], check=True, capture_output=True, text=True).stdout
    with zipfile.ZipFile(fmu) as z:
        packaged = z.read("modelDescription.xml").decode()
        names = set(z.namelist())
    assert undated(packaged) == undated(generated)
    assert re.search(r' generationDateAndTime="\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ"', packaged), packaged[:600]
    assert {"binaries/linux64/WalkingController.so", "binaries/linux64/liblcm.so.1", "resources/model.urdf"} <= names
    md = read_model_description(fmu)
    assert md.author and md.version and md.generationDateAndTime


def test_every_variable_has_a_description_and_reals_a_unit(fmu):
    md = read_model_description(fmu)
    assert md.coSimulation.modelIdentifier == "WalkingController"
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit is not None, v.name
    outputs = {o.variable.name for o in md.outputs}
    assert {"dcm.measured.x", "footstep.next_adapted.x", "step_duration.adapted", "adaptation_active", "fallen",
            "qp_solve_time"} <= outputs


def test_no_simulator_node_fails_fast_and_says_what_to_start(fmu, capsys):
    t0 = time.monotonic()
    with pytest.raises(FMICallException):
        simulate_fmu(fmu, stop_time=0.1, step_size=0.01,
                     start_values={"lcm.url": url(7780), "lcm.prefix": "none/", "simulator_timeout": 0.3,
                                   "simulator.launch": 1})  # external
    assert time.monotonic() - t0 < 10.0
    out = capsys.readouterr().out
    assert "icub-dynamics" in out and url(7780) in out, out


def test_fmpy_stops_cleanly_when_the_simulator_stops(fmu):
    assert SIM.is_file(), "cargo build --release -p icub_dynamics"
    sim = subprocess.Popen([str(SIM), "--url", url(7781), "--prefix", "stop/", "--max-ticks", "150"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert "joints" in sim.stderr.readline()  # banner: the node is up
        r = simulate_fmu(fmu, stop_time=1.0, step_size=0.01, output=["tick"],
                         start_values={"lcm.url": url(7781), "lcm.prefix": "stop/", "simulator_timeout": 1.0})
    finally:
        sim.kill()
        sim.wait()
    # fmi2Discard + fmi2Terminated: fmpy keeps the results up to fmi2LastSuccessfulTime.
    assert 0.14 <= r["time"][-1] <= 0.16, r["time"][-3:]


FMU3 = ROOT / "target/fmu/WalkingController3.fmu"


def test_fmi3_fmu_validates_and_gives_the_fmi2_outputs():
    assert FMU3.is_file(), f"{FMU3} is missing: run `make fmu`"
    assert validate_fmu(str(FMU3)) == []
    out = ["tick", "dcm.measured.y", "com.measured.z", "footstep.current.foot", "walking"]
    results = []
    for port, path in ((7782, FMU), (7783, FMU3)):
        sim = subprocess.Popen([str(SIM), "--url", url(port), "--prefix", "v/"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
        try:
            assert "joints" in sim.stderr.readline()
            results.append(simulate_fmu(str(path), stop_time=0.3, step_size=0.01, output=out,
                                        start_values={"lcm.url": url(port), "lcm.prefix": "v/"}))
        finally:
            sim.kill()
            sim.wait()
    r2, r3 = results
    assert len(r2) == len(r3) == 31
    for name in out:
        assert list(r2[name]) == list(r3[name]), name


def _slave(fmu, port, prefix, tmp_path, log):
    """An instantiated, initialised fmpy FMU2Slave of the extracted FMU (stopTime 5 s)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(fmu, unzipdir=tmp_path / "x")
    from ctypes import byref

    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )
    from fmpy.logging import addLoggerProxy
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="t")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: log.append((status, message.decode())))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    s.instantiate(callbacks=callbacks, loggingOn=False)
    s.setString([vr["lcm.url"], vr["lcm.prefix"]], [url(port), prefix])
    s.setupExperiment(startTime=0.0, stopTime=5.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, md, vr


def test_outputs_after_initialisation_are_those_of_the_first_state(fmu, tmp_path):
    """exitInitializationMode already computed every output from the first
    state; the first DoStep (one control tick) answers that same state: the same values."""
    from fmu_helpers import Simulator
    with Simulator(7714, "first/"):
        s, md, vr = _slave(fmu, 7714, "first/", tmp_path, [])
        reals = [v for v in md.outputs if v.variable.type == "Real" and v.variable.name != "qp_solve_time"]
        ints = [v for v in md.outputs if v.variable.type in ("Integer", "Enumeration")
                and v.variable.variability != "constant"]
        bools = [v for v in md.outputs if v.variable.type == "Boolean"]
        refs = lambda vs: [v.variable.valueReference for v in vs]  # noqa: E731
        at_init = (s.getReal(refs(reals)), s.getInteger(refs(ints)), s.getBoolean(refs(bools)))
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)  # one tick
        after = (s.getReal(refs(reals)), s.getInteger(refs(ints)), s.getBoolean(refs(bools)))
        s.terminate()
        s.freeInstance()
    names = [v.variable.name for v in reals]
    init_reals = dict(zip(names, at_init[0], strict=True))
    assert init_reals["com.measured.z"] > 0.4 and init_reals["footstep.current.y"] != 0.0, init_reals
    for kind, a, b, vs in zip(("Real", "Integer", "Boolean"), at_init, after, (reals, ints, bools), strict=True):
        for v, x, y in zip(vs, a, b, strict=True):
            assert x == y, f"{kind} {v.variable.name}: {x} after initialisation, {y} after the first tick"


def test_a_simulator_reset_ends_the_step_with_discard_naming_the_reset(fmu, tmp_path):
    """When the simulator node resets itself (here: a RESET from another client, as
    after MuJoCo diverges) the FMU says so and stops with fmi2Discard + fmi2Terminated."""
    import lcm
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
    from fmu_helpers import Simulator

    from orchestration.lcm_msgs import walking
    w = walking()
    messages = []
    with Simulator(7715, "reset/"):
        s, md, vr = _slave(fmu, 7715, "reset/", tmp_path, messages)
        for k in range(20):
            s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        msg = w.sim_control_t()
        msg.command, msg.mode = w.sim_control_t.RESET, w.sim_control_t.MODE_LOCKSTEP
        msg.num_joints, msg.initial_joint_positions = 0, []
        msg.session, msg.sender = 4242, "another client"  # a RESET starts a new session
        lcm.LCM(url(7715)).publish("reset/SIM_CONTROL", msg.encode())
        status = None
        t = 0.2
        while t < 1.0 and status is None:
            try:
                s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
                t += 0.01
            except Exception as e:  # noqa: BLE001 - fmpy raises on statuses above fmi2Warning
                status = getattr(e, "status", None)
        assert status == 2, f"fmi2Discard expected, got {status}"
        assert s.getBooleanStatus(fmi2Terminated) is True or s.getBooleanStatus(fmi2Terminated) == 1
        last = s.getRealStatus(fmi2LastSuccessfulTime)
        assert 0.2 - 1e-9 <= last <= t + 0.01, (last, t)
        discards = [m for st, m in messages if st == 2]
        assert len(discards) == 1 and "reset itself" in discards[0] and "fmi2Discard" in discards[0], messages
        assert "another timestep" not in discards[0], discards
        s.terminate()
        s.freeInstance()
