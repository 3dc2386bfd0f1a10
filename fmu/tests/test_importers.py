"""The FMU in three independent importers (fmpy, libcosimpy = DNV's libcosim / Open Simulation
Platform, ecospy = Vico's ecos), each running 2 s of walking against its own simulator node:
the outputs after every step equal fmpy's to 1e-12 (the lockstep runs are deterministic).
libcosim reads FMI 2.0 only; ecos FMI 2.0 and 3.0. Ports 7700-7709."""
import json
import os
import subprocess

import pytest
from fmu_helpers import FMU2, FMU3, ROOT, VENV_PY, Simulator, url

STOP, STEP = 2.0, 0.01
# Enumerations are left out: neither libcosim nor ecos reads FMI Enumeration variables.
OUTPUTS = ["sim_time", "tick", "dcm.measured.x", "dcm.measured.y", "dcm.desired.x", "dcm.desired.y",
           "zmp.desired.x", "zmp.desired.y", "zmp.measured.y", "com.measured.x", "com.measured.y",
           "com.measured.z", "com.desired.z", "footstep.current.x", "footstep.current.y",
           "footstep.next_nominal.x", "footstep.next_adapted.x", "footstep.next_adapted.y",
           "step_duration.adapted", "adaptation_active", "walking", "fallen", "fault_count"]


def run(importer: str, fmu, port: int, tmp_path) -> list[list[float]]:
    prefix = f"imp{port}/"
    result = tmp_path / f"{importer}-{port}.json"
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = ":".join(filter(None, [str(ROOT / ".venv/lib"), env.get("LD_LIBRARY_PATH")]))  # ecos: TBB
    with Simulator(port, prefix):
        out = subprocess.run([str(VENV_PY), str(ROOT / "fmu/tests/run_importer.py"), importer, str(fmu),
                              "--url", url(port), "--prefix", prefix, "--stop", str(STOP), "--step", str(STEP),
                              "--outputs", ",".join(OUTPUTS), "--json", str(result)],
                             capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, f"{importer}: {out.stdout[-2000:]}\n{out.stderr[-4000:]}"
    rows = json.loads(result.read_text())["rows"]
    assert len(rows) == round(STOP / STEP), (importer, len(rows))
    return rows


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    assert FMU2.is_file(), "make fmu"
    rows = run("fmpy", FMU2, 7700, tmp_path_factory.mktemp("fmpy"))
    last = dict(zip(OUTPUTS, rows[-1], strict=True))
    assert last["walking"] == 1.0 and last["fallen"] == 0.0, last
    assert last["com.measured.x"] > 0.05, f"2 s of walking: the CoM advanced, {last}"
    return rows


@pytest.mark.parametrize("importer,fmu,port", [
    ("libcosimpy", FMU2, 7701),
    ("ecospy", FMU2, 7702),
    ("ecospy", FMU3, 7703),
    ("fmpy", FMU3, 7704),
])
def test_importer_outputs_equal_fmpys(reference, importer, fmu, port, tmp_path):
    rows = run(importer, fmu, port, tmp_path)
    worst = 0.0
    for k, (a, b) in enumerate(zip(reference, rows, strict=True)):
        for name, x, y in zip(OUTPUTS, a, b, strict=True):
            assert abs(x - y) <= 1e-12, f"{importer} {fmu.name}: step {k + 1} ({(k + 1) * STEP:.2f} s), {name}: {x} vs {y}"
            worst = max(worst, abs(x - y))
    print(f"{importer} {fmu.name}: {len(rows)} steps, largest difference {worst:g}")
