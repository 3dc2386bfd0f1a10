"""Child processes never outlive the orchestration: stop, Ctrl-C, SIGTERM, SIGKILL, failures.
Ports 7860-7864."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from orchestration import processes

from .conftest import simulator

ROOT = Path(__file__).resolve().parents[2]


def gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in state


def wait_gone(pid: int, timeout: float = 10.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if gone(pid):
            return True
        time.sleep(0.05)
    return False


def test_stop_ends_the_whole_process_group(tmp_path):
    pidfile = tmp_path / "grandchild"
    c = processes.Child("shell", ["bash", "-c", f"sleep 300 & echo $! > {pidfile}; wait"], tmp_path / "log")
    t0 = time.monotonic()
    while not pidfile.exists() or not pidfile.read_text().strip():
        assert time.monotonic() - t0 < 10
        time.sleep(0.02)
    grandchild = int(pidfile.read_text())
    assert os.getpgid(c.pid) == c.pid != os.getpgid(0)  # own process group
    assert c.pid in [x.pid for x in processes.live_children()]
    c.stop(grace=2.0)
    assert wait_gone(c.pid) and wait_gone(grandchild)
    assert c.pid not in [x.pid for x in processes.live_children()]


def test_stop_escalates_to_sigkill(tmp_path):
    c = processes.Child("stubborn", [sys.executable, "-c",
                                     "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(300)"],
                        tmp_path / "log")
    time.sleep(0.3)
    t0 = time.monotonic()
    assert c.stop(grace=0.5) == -signal.SIGKILL
    assert time.monotonic() - t0 < 5


SCRIPT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from orchestration import components, ports, processes
    processes.install_signal_handlers()
    port, pidfile, mode = int(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
    exe = components.check_simulator()
    sim = processes.Child("icub-dynamics", [str(exe), "--url", ports.lcm_url(port), "--prefix", "proc/",
                          "--mode", "realtime", "--urdf", str(components.check_urdf())], pidfile.with_suffix(".log"))
    pidfile.write_text(str(sim.pid))
    try:
        if mode == "fail":
            time.sleep(0.5)
            raise RuntimeError("a failure in the orchestration")
        time.sleep(300)
    finally:
        if mode != "fail":
            pass  # the signal handler / atexit hook stops the simulator
""")


@pytest.mark.parametrize("how, port", [("sigint", 7860), ("sigterm", 7861), ("sigkill", 7862), ("fail", 7863)])
def test_no_orphan_simulator(tmp_path, how, port):
    simulator()
    pidfile = tmp_path / "sim.pid"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    p = subprocess.Popen([sys.executable, str(script), str(port), str(pidfile), "fail" if how == "fail" else "wait"],
                         cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not (pidfile.exists() and pidfile.read_text()):
            assert p.poll() is None, p.stderr.read()
            assert time.monotonic() - t0 < 20
            time.sleep(0.05)
        sim_pid = int(pidfile.read_text())
        time.sleep(0.3)
        assert not gone(sim_pid), "the simulator runs"
        if how != "fail":
            p.send_signal({"sigint": signal.SIGINT, "sigterm": signal.SIGTERM, "sigkill": signal.SIGKILL}[how])
        rc = p.wait(timeout=20)
        assert wait_gone(sim_pid), f"simulator {sim_pid} outlived the orchestration ({how})"
        assert rc != 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
