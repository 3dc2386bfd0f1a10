"""Python <-> Rust across processes: every walking.* type, published by Python (PyPI lcm and
lcm-gen bindings), goes through the Rust `lcm-echo` (lcm_transport over Debian's liblcm 1.3.1)
and comes back byte-identical and decoding to the same values. udpm loopback, ttl=0, port 7605.

Needs target/release/lcm-echo (built by `cargo test --release -p lcm_transport`, hence by
`make test`) and lcm-gen's Python bindings on PYTHONPATH (`make lcm-python`).
"""
import os
import pathlib
import subprocess
import sys
import time

import lcm

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "lcm_types" / "transport" / "tests"))
import python_peer  # noqa: E402  (the samples shared with the Rust tests)

URL = "udpm://239.255.76.67:7605?ttl=0"
ECHO = ROOT / "target" / "release" / "lcm-echo"


def test_every_type_round_trips_through_the_rust_echo():
    assert ECHO.exists(), f"{ECHO} missing: run `cargo test --release -p lcm_transport` first"
    pid = os.getpid()
    ping, pong = f"PYX_PING_{pid}", f"PYX_PONG_{pid}"
    lc = lcm.LCM(URL)
    echoed = []
    lc.subscribe(pong, lambda channel, data: echoed.append(data))
    echo = subprocess.Popen([str(ECHO), URL, ping, pong, "10"], stdin=subprocess.DEVNULL)
    try:
        # Handshake: publish the first sample until the echo answers.
        first = python_peer.SAMPLES[0][2]().encode()
        deadline = time.monotonic() + 10.0
        while not echoed:
            assert time.monotonic() < deadline, "lcm-echo did not answer within 10 s"
            assert echo.poll() is None, f"lcm-echo exited with {echo.returncode}"
            lc.publish(ping, first)
            lc.handle_timeout(50)
        while lc.handle_timeout(50) > 0:
            pass
        for name, cls, make in python_peer.SAMPLES:
            want = make()
            payload = want.encode()
            echoed.clear()
            deadline = time.monotonic() + 2.0
            while not echoed:
                assert time.monotonic() < deadline, f"{name}: no echo within 2 s"
                lc.publish(ping, payload)
                lc.handle_timeout(100)
            assert echoed[0] == payload, f"{name}: bytes changed in transit"
            assert python_peer.diff(name, cls.decode(echoed[0]), want) is None
            while lc.handle_timeout(20) > 0:
                pass
    finally:
        echo.kill()
        echo.wait(timeout=5)
