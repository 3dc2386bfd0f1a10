"""The robot description (sole and contact geometry, joints, frames) from the Rust crate
`robot_description`: its `robot-description` binary prints it as JSON, derived from the same URDF
the controller and the simulator use (no numbers are copied here)."""

from __future__ import annotations

import functools
import json
import os
import subprocess
from pathlib import Path
from typing import Any

from .components import ROOT, MissingComponent, urdf_path

BINARY = ROOT / "target" / "release" / "robot-description"
BUILD = ["cargo", "build", "--release", "-p", "robot_description", "--bin", "robot-description"]


def _binary() -> Path:
    env = os.environ.get("ROBOT_DESCRIPTION")
    return Path(env) if env else BINARY


@functools.lru_cache(maxsize=4)
def _load(exe: str, urdf: str) -> dict[str, Any]:
    try:
        out = subprocess.run([exe, "--urdf", urdf], capture_output=True, text=True, timeout=60, check=True)
    except subprocess.CalledProcessError as e:
        raise MissingComponent(f"{exe} --urdf {urdf} failed: {e.stderr.strip()}") from e
    except (OSError, subprocess.TimeoutExpired) as e:
        raise MissingComponent(f"{exe}: {e}") from e
    return json.loads(out.stdout)


def description(build: bool = True) -> dict[str, Any]:
    """The `robot-description` JSON for the URDF of `components.urdf_path()`: lengths [m], mass [kg].

    Keys: `urdf`, `robot`, `total_mass`, `walking_joints`, `frames`, `contact` (`contact_z`: the contact
    plane in the sole frames; `soles`: [left, right] each with `support` {`x`, `y`: [min, max]};
    `common_support`). Builds the binary (`BUILD`) when it is missing and `build` is true."""
    exe = _binary()
    if not exe.is_file() and build:
        print(f"orchestration: {exe} missing, building: {' '.join(BUILD)}", flush=True)
        try:
            subprocess.run(BUILD, cwd=ROOT, check=True)
        except (OSError, subprocess.CalledProcessError) as e:
            raise MissingComponent(f"robot-description: `{' '.join(BUILD)}` (in {ROOT}) failed: {e}") from e
    if not exe.is_file():
        raise MissingComponent(f"{exe} not found: run `{' '.join(BUILD)}` in {ROOT} (or set ROBOT_DESCRIPTION)")
    return _load(str(exe), str(urdf_path()))


def sole_support(foot: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Support rectangle ((x_min, x_max), (y_min, y_max)) [m] of a sole (0 left, 1 right) in its sole frame."""
    s = description()["contact"]["soles"][foot]["support"]
    return (s["x"][0], s["x"][1]), (s["y"][0], s["y"][1])
