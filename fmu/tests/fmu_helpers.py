"""Shared helpers of the FMU's Python tests: paths, LCM URLs, a simulator node per test."""
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FMU2 = ROOT / "target/fmu/WalkingController.fmu"
FMU3 = ROOT / "target/fmu/WalkingController3.fmu"
SIM = ROOT / "target/release/icub-dynamics"
VENV_PY = ROOT / ".venv/bin/python"


def url(port: int) -> str:
    return f"udpm://239.255.76.67:{port}?ttl=0"


class Simulator:
    """An icub-dynamics node (lockstep) on `port`/`prefix`, stopped on exit."""

    def __init__(self, port: int, prefix: str, *extra: str):
        assert SIM.is_file(), "cargo build --release -p icub_dynamics"
        self.proc = subprocess.Popen([str(SIM), "--url", url(port), "--prefix", prefix, *extra],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    def __enter__(self):
        assert "joints" in self.proc.stderr.readline()  # banner: the node is up
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()
