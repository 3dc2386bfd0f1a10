"""The bundled simulator node (parameter simulator.launch): the FMU starts
resources/icub-dynamics itself, on its own free port and prefix, and stops it at Terminate /
FreeInstance and when the importer dies. No node is started by hand here and no fixed udpm port
is used (the bundled node picks a free one), except 7766 for the `auto` check."""
import os
import signal
import subprocess
import time
import zipfile
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from fmu_helpers import FMU2, FMU3, ROOT, VENV_PY, Simulator, url

EXTERNAL, BUNDLED, AUTO = 1, 2, 3
# Hidden in a mount namespace: what the node needs from Debian besides the base system, the
# repository's build tree and the URDF the repository's tools would find.
HIDDEN_LIBS = ["libmujoco.so.2.2.2", "libccd.so.2", "liblodepng.so.0", "libqhull_r.so.8.0",
               "libtinyxml2.so.9", "liblcm.so.1", "libglib-2.0.so.0"]
HIDDEN_DIRS = [ROOT / "target", ROOT / ".venv/share/iCub"]


def extract(fmu: Path, into: Path) -> Path:
    """Like fmpy's extract: Python's zipfile, which drops the execute bits."""
    assert fmu.is_file(), "make fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(into)
    return into


def system_path(soname: str) -> Path:
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split(" => ")
        if len(parts) == 2 and parts[0].strip().startswith(soname + " ") and "x86-64" in parts[0]:
            return Path(parts[1].strip()).resolve()
    pytest.fail(f"{soname} is not installed on this system: nothing to hide")


def children(pid: int, name: str = "icub-dynamics") -> list[int]:
    """Live child processes of `pid` called `name`."""
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for c in (task / "children").read_text().split():
            try:
                if Path(f"/proc/{c}/comm").read_text().strip() == name[:15]:
                    out.append(int(c))
            except OSError:
                pass
    return out


def alive(pid: int) -> bool:
    """The process exists and is not a zombie (a dead child not yet reaped by init)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def wait_gone(pids, timeout=5.0) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if not any(alive(p) for p in pids):
            return []
        time.sleep(0.05)
    return [p for p in pids if alive(p)]


def hidden_shell(script: str) -> list[str]:
    """`python -c script` in a mount namespace with HIDDEN_LIBS and HIDDEN_DIRS hidden."""
    mounts = [f"mount --bind /dev/null {system_path(lib)}" for lib in HIDDEN_LIBS]
    mounts += [f"mount -t tmpfs none {d}" for d in HIDDEN_DIRS if d.is_dir()]
    return ["unshare", "-m", "sh", "-c", " && ".join(mounts) + ' && exec "$0" -c "$1"', str(VENV_PY), script]


RUN_TWO_SECONDS = """
import ctypes, os, sys
from fmpy import simulate_fmu
for lib in {hidden!r}:
    try:
        ctypes.CDLL(lib)
    except OSError:
        continue
    sys.exit(f"{{lib}} is still loadable: the system library is not hidden")
log = []
r = simulate_fmu({fmu!r}, stop_time=2.0, step_size=0.01, output=["sim_time", "com.measured.z", "fallen"],
                 start_values={{"simulator.launch": {launch}, "simulator.push1.duration": 0.0}},
                 debug_logging=True, logger=lambda *a: log.append(a[-1].decode()))
print([m for m in log if "bundled simulator node" in m][-1])
sys.path.insert(0, {tests!r})
from test_bundled import children
assert children(os.getpid()) == [], "the bundled node outlived Terminate + FreeInstance"
print(len(r), float(r["time"][-1]), float(r["com.measured.z"][-1]), bool(r["fallen"][-1]))
"""


@pytest.mark.parametrize("fmu,launch", [(FMU2, BUNDLED), (FMU3, AUTO)], ids=["fmi2-bundled", "fmi3-auto"])
def test_extracted_fmu_runs_two_seconds_on_its_own_node_with_the_system_libraries_hidden(fmu, launch, tmp_path):
    """No node started by hand; `auto` (nobody answers on the default URL) starts the bundled
    node too. The system's MuJoCo, LCM, GLib, the repository's target/ and URDF are hidden."""
    d = extract(fmu, tmp_path / "fmu")
    script = RUN_TWO_SECONDS.format(hidden=HIDDEN_LIBS, fmu=str(d), launch=launch, tests=str(Path(__file__).parent))
    out = subprocess.run(hidden_shell(script), capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, f"{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    *_, banner, result = out.stdout.strip().splitlines()
    assert "initialised; in lockstep with the bundled simulator node" in banner, banner
    rows, t_end, com_z, fallen = result.split()
    assert int(rows) == 201 and float(t_end) == pytest.approx(2.0), out.stdout
    assert float(com_z) > 0.4 and fallen == "False", out.stdout


_SINKS: dict[str, list] = {}
_CALLBACKS = []


def _callbacks():
    """One set of fmi2 callbacks for every slave of these tests, alive for the whole process:
    fmpy's logger proxy keeps a process-wide pointer to the last callbacks it was given (a later
    FMU would call freed ones). Messages go to the sink of their instance name and to stdout
    (as fmpy's default logger, which other tests read)."""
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
    if not _CALLBACKS:
        def logger(env, name, status, category, message):
            text = message.decode()
            print(f"[{status}] {text}")
            _SINKS.setdefault(name.decode(), []).append((status, text))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


def _slave(d: Path, name: str, log: list, launch=BUNDLED, fmu=FMU2, extra=None, mode=1, strings=None):
    """An instantiated, initialised fmpy FMU2Slave of the extracted FMU `d` (stopTime 10 s);
    its log messages are appended to `log` as (status, message)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(d), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    callbacks = _callbacks()
    _SINKS[name] = log
    s.instantiate(callbacks=callbacks, loggingOn=True)
    s.setupExperiment(startTime=0.0, stopTime=10.0)
    s.enterInitializationMode()
    s.setInteger([vr["simulator.launch"], vr["simulator.mode"]], [launch, mode])
    for k, v in (extra or {}).items():
        s.setReal([vr[k]], [v])
    for k, v in (strings or {}).items():
        s.setString([vr[k]], [v])
    try:
        s.exitInitializationMode()
    except FMICallException:
        s.freeInstance()
        raise
    return s, vr


def test_two_bundled_instances_in_one_process_never_meet(tmp_path):
    """Two instances of one FMU in one process, each with its own node (own port and prefix),
    stepped alternately: both follow the same closed loop (identical outputs, each node answers
    only its own controller); Terminate and FreeInstance stop both nodes."""
    d = extract(FMU2, tmp_path / "fmu")
    logs = ([], [])
    a, vr = _slave(d, "a", logs[0])
    node_a = children(os.getpid())
    b, _ = _slave(d, "b", logs[1])
    node_b = [p for p in children(os.getpid()) if p not in node_a]
    assert len(node_a) == len(node_b) == 1, (node_a, node_b)
    outs = [vr["tick"], vr["com.measured.z"], vr["dcm.measured.y"]]
    for k in range(50):  # 0.5 s
        t = k * 0.01
        a.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        b.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        ya = a.getInteger(outs[:1]) + a.getReal(outs[1:])
        yb = b.getInteger(outs[:1]) + b.getReal(outs[1:])
        assert ya == yb, (t, ya, yb)
    assert ya[0] == 499 and ya[1] > 0.4
    banners = [m for log in logs for _, m in log if "in lockstep with the bundled simulator node" in m]
    assert len(banners) == 2 and banners[0].split("prefix")[1] != banners[1].split("prefix")[1], banners
    a.terminate()
    assert wait_gone(node_a, 3.0) == [], "a's node alive after a's Terminate"
    assert alive(node_b[0]), "b's node stopped by a's Terminate"
    b.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.01)
    b.terminate()
    assert wait_gone(node_b, 3.0) == [], "b's node alive after b's Terminate"
    a.freeInstance()
    b.freeInstance()


def test_free_instance_without_terminate_stops_the_node(tmp_path):
    d = extract(FMU2, tmp_path / "fmu")
    s, vr = _slave(d, "f", [])
    nodes = children(os.getpid())
    assert len(nodes) == 1
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    s.freeInstance()
    assert wait_gone(nodes, 3.0) == []


IMPORTER = """
import sys, time
sys.path.insert(0, {tests!r})
from pathlib import Path
from test_bundled import _slave
s, vr = _slave(Path({d!r}), "orphan", [], fmu=Path({fmu!r}))
for k in range(20):
    s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
print("stepping", flush=True)
while True:  # stepping on until killed
    k += 1
    s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
"""


@pytest.mark.parametrize("fmu", [FMU2], ids=["fmi2"])
def test_sigkill_of_the_importer_leaves_no_orphan(fmu, tmp_path):
    """The importer is SIGKILLed mid-run (no Terminate, no FreeInstance, no atexit): the kernel
    kills the bundled node (PR_SET_PDEATHSIG)."""
    d = extract(fmu, tmp_path / "fmu")
    p = subprocess.Popen([str(VENV_PY), "-c", IMPORTER.format(tests=str(Path(__file__).parent), d=str(d),
                                                              fmu=str(fmu))],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        for line in p.stdout:  # the FMU's log, then "stepping" (or EOF if the importer failed)
            lines.append(line)
            if line.strip() == "stepping":
                break
        assert lines and lines[-1].strip() == "stepping", ("".join(lines[-20:]), p.poll())
        nodes = children(p.pid)
        assert len(nodes) == 1, nodes
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=10)
        assert wait_gone(nodes, 5.0) == [], f"orphaned bundled node(s) {nodes}"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_a_missing_library_is_named(tmp_path):
    """The node cannot start (its libmujoco removed from resources/, the system's hidden): the
    error names the library and the exit status, within a bounded time."""
    d = extract(FMU2, tmp_path / "fmu")
    (d / "resources" / "libmujoco.so.2.2.2").unlink()
    script = f"""
from fmpy import simulate_fmu
try:
    simulate_fmu({str(d)!r}, stop_time=0.1, step_size=0.01, start_values={{"simulator.launch": {BUNDLED}}},
                 debug_logging=True, logger=lambda *a: print(a[-1].decode()))
except Exception as e:
    print("raised", e)
"""
    t0 = time.monotonic()
    out = subprocess.run(hidden_shell(script), capture_output=True, text=True, timeout=60)
    assert time.monotonic() - t0 < 30
    assert "raised" in out.stdout, out.stdout[-3000:]
    err = [m for m in out.stdout.splitlines() if "exited with" in m]
    assert err and "libmujoco.so.2.2.2" in err[0] and "exit status: 127" in err[0], out.stdout[-3000:]


def test_a_node_dying_mid_run_is_reported_with_its_status_and_log(tmp_path):
    d = extract(FMU2, tmp_path / "fmu")
    log = []
    s, vr = _slave(d, "dies", log, extra={"simulator_timeout": 1.0})
    nodes = children(os.getpid())
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    os.kill(nodes[0], signal.SIGKILL)
    t0 = time.monotonic()
    with pytest.raises(FMICallException):
        for k in range(1, 100):
            s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
    assert time.monotonic() - t0 < 5.0
    errors = [m for st, m in log if st >= 3]
    assert errors and "exited with signal: 9" in errors[0] and "icub-dynamics:" in errors[0], log[-5:]
    s.freeInstance()


def test_realtime_mode_runs_on_the_wall_clock(tmp_path):
    """simulator.mode = realtime: the bundled node keeps stepping while the importer pauses (in
    lockstep the next state would be one control period later)."""
    d = extract(FMU2, tmp_path / "fmu")
    s, vr = _slave(d, "rt", [], extra={"simulator.push1.duration": 0.0}, mode=2)
    t = 0.0
    for _ in range(30):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        t += 0.01
    before = s.getReal([vr["sim_time"], vr["com.measured.z"]])
    time.sleep(0.5)
    s.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
    after = s.getReal([vr["sim_time"]])
    assert before[1] > 0.4, before
    assert after[0] - before[0] > 0.3, (before, after)
    s.terminate()
    s.freeInstance()


def test_auto_uses_a_node_that_answers(tmp_path):
    """`auto` with a node on lcm.url / lcm.prefix: that node, no bundled one."""
    d = extract(FMU2, tmp_path / "fmu")
    with Simulator(7766, "auto/") as sim:
        from fmpy import read_model_description
        md = read_model_description(FMU2)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        from fmpy.fmi2 import FMU2Slave
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(d), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="auto")
        s.instantiate(loggingOn=False)
        s.setupExperiment(startTime=0.0, stopTime=1.0)
        s.enterInitializationMode()
        s.setString([vr["lcm.url"], vr["lcm.prefix"]], [url(7766), "auto/"])
        s.exitInitializationMode()
        assert children(os.getpid()) == [sim.proc.pid]  # no bundled node
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        assert s.getInteger([vr["tick"]]) == [9]
        s.terminate()
        s.freeInstance()


@pytest.mark.skipif(os.environ.get("FMU_EXPERIMENT1") != "1", reason="10 s run: `make test-fmu-experiment1`")
def test_fmpy_simulate_with_the_start_values_is_experiment_1(tmp_path):
    """`fmpy simulate WalkingController.fmu` and nothing else: the paper's experiment 1 on the
    bundled node (no node on the default URL here). With adaptation: no fall and an adapted step;
    without (adaptation.enabled = false): a fall."""
    import numpy as np
    env = {k: v for k, v in os.environ.items() if k != "FMU_EXPERIMENT1"}
    results = {}
    for name, extra in (("adaptation", []), ("no_adaptation", ["--start-values", "adaptation.enabled", "false"])):
        csv_path = tmp_path / f"{name}.csv"
        out = subprocess.run([str(VENV_PY.parent / "fmpy"), "simulate", str(FMU2), *extra,
                              "--output-file", str(csv_path)], capture_output=True, text=True, timeout=300, env=env)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
        import csv
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
        value = lambda x: {"True": 1.0, "False": 0.0}[x] if x in ("True", "False") else float(x)  # noqa: E731
        results[name] = {k: np.array([value(row[k]) for row in rows]) for k in rows[0]}
    r = results["adaptation"]
    assert r["time"][-1] == pytest.approx(10.0)
    assert not r["fallen"].any()
    active = r["adaptation_active"] > 0.5
    dist = np.hypot(r["footstep.next_adapted.x"] - r["footstep.next_nominal.x"],
                    r["footstep.next_adapted.y"] - r["footstep.next_nominal.y"])
    assert active.any() and dist[active].max() > 0.02, dist.max()
    assert results["no_adaptation"]["fallen"].any()  # falls (at 5.93 s, measured)


def test_a_bad_push_link_is_named_with_the_nodes_error(tmp_path):
    """The node refuses the configuration (a push on a link the URDF lacks): its own error line
    and exit status reach the FMU log, within a bounded time."""
    d = extract(FMU2, tmp_path / "fmu")
    log = []
    t0 = time.monotonic()
    with pytest.raises(FMICallException):
        _slave(d, "badlink", log, strings={"simulator.push1.link": "nolink"})
    assert time.monotonic() - t0 < 30
    err = [m for _, m in log if "exited with" in m]
    assert err and "unknown link 'nolink'" in err[0] and "exit status: 1" in err[0], log[-5:]
