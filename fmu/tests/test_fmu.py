"""fmpy-side checks of target/fmu/WalkingController.fmu (built by `make fmu`). Ports 7780-7789."""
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


def test_packaged_model_description_is_the_generated_one(fmu):
    generated = subprocess.run([str(GEN), "-"], check=True, capture_output=True, text=True).stdout
    with zipfile.ZipFile(fmu) as z:
        assert z.read("modelDescription.xml").decode() == generated
        names = set(z.namelist())
    assert {"binaries/linux64/WalkingController.so", "resources/model.urdf"} <= names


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
                     start_values={"lcm.url": url(7780), "lcm.prefix": "none/", "simulator_timeout": 0.3})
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
