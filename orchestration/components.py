"""Locations of the components a run needs, and what to run when one is missing."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


def _root() -> Path:
    """The repository: $ORCHESTRATION_ROOT, else the folder above this package when it is the repository
    (run from the source tree), else the current directory (package installed in a venv)."""
    env = os.environ.get("ORCHESTRATION_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parents[1]
    return here if (here / "Cargo.toml").is_file() else Path.cwd()


ROOT = _root()
SIMULATOR = ROOT / "target" / "release" / "icub-dynamics"
FMU = ROOT / "target" / "fmu" / "WalkingController.fmu"
_URDF_REL = Path("share") / "iCub" / "robots" / "iCubGazeboV2_5" / "model.urdf"
# icub-models installs the URDF under the environment's prefix (the project's .venv)
DEFAULT_URDF = Path(sys.prefix) / _URDF_REL if (Path(sys.prefix) / _URDF_REL).is_file() else ROOT / ".venv" / _URDF_REL

SIMULATOR_BUILD = ["cargo", "build", "--release", "-p", "icub_dynamics", "--bin", "icub-dynamics"]
FMU_BUILD = ["make", "fmu"]


class MissingComponent(RuntimeError):
    """A component of the run is missing; the message says what to run."""


@dataclass(frozen=True)
class Components:
    simulator: Path
    fmu: Path
    urdf: Path
    lcm_logger: Path | None


def urdf_path() -> Path:
    """$ICUB_URDF, else the icub-models URDF of the project venv (same rule as icub-dynamics)."""
    env = os.environ.get("ICUB_URDF")
    return Path(env) if env else DEFAULT_URDF


def _fmu_path() -> Path:
    env = os.environ.get("WALKING_FMU")
    return Path(env) if env else FMU


def _simulator_path() -> Path:
    env = os.environ.get("ICUB_DYNAMICS")
    return Path(env) if env else SIMULATOR


def _build(cmd: list[str], what: str) -> None:
    print(f"orchestration: {what} missing, building: {' '.join(cmd)}", flush=True)
    try:
        subprocess.run(cmd, cwd=ROOT, check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        raise MissingComponent(f"{what}: `{' '.join(cmd)}` (in {ROOT}) failed: {e}") from e


def check_simulator(build: bool = False) -> Path:
    exe = _simulator_path()
    if not exe.is_file() and build:
        _build(SIMULATOR_BUILD, f"simulator node {exe}")
    if not exe.is_file():
        raise MissingComponent(
            f"simulator node not found at {exe}: run `{' '.join(SIMULATOR_BUILD)}` in {ROOT} "
            "(or set ICUB_DYNAMICS to the binary)")
    return exe


def check_fmu(build: bool = False) -> Path:
    fmu = _fmu_path()
    if not fmu.is_file() and build:
        _build(FMU_BUILD, f"walking-controller FMU {fmu}")
    if not fmu.is_file():
        raise MissingComponent(
            f"walking-controller FMU not found at {fmu}: run `make fmu` in {ROOT} "
            "(or set WALKING_FMU to the .fmu file)")
    return fmu


def check_urdf() -> Path:
    p = urdf_path()
    if not p.is_file():
        raise MissingComponent(
            f"iCub URDF not found at {p}: run `make venv` in {ROOT} (installs icub-models) "
            "or set ICUB_URDF to iCubGazeboV2_5/model.urdf")
    return p


def check_lcm_logger() -> Path:
    exe = shutil.which("lcm-logger")
    if exe is None:
        raise MissingComponent("lcm-logger not found on PATH: run `make deps` (Debian package liblcm-bin)")
    return Path(exe)


def check_all(build: bool = False, lcm_log: bool = True, need_fmu: bool = True) -> Components:
    """Every component of a run; builds the simulator and the FMU first when `build` is true.

    Raises MissingComponent listing every missing piece (not just the first)."""
    problems: list[str] = []
    found: dict[str, Path | None] = {}
    checks = [("simulator", lambda: check_simulator(build)), ("urdf", check_urdf)]
    if need_fmu:
        checks.append(("fmu", lambda: check_fmu(build)))
    if lcm_log:
        checks.append(("lcm_logger", check_lcm_logger))
    for name, check in checks:
        try:
            found[name] = check()
        except MissingComponent as e:
            problems.append(str(e))
    if problems:
        raise MissingComponent("missing component(s):\n  - " + "\n  - ".join(problems))
    return Components(simulator=found["simulator"], fmu=found.get("fmu") or _fmu_path(),  # type: ignore[arg-type]
                      urdf=found["urdf"], lcm_logger=found.get("lcm_logger"))  # type: ignore[arg-type]
