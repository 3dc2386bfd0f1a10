"""Where a result came from: package version, git commit of the repository, content hashes.

Used by summary.json, ``--version``, report.html and the cluster tasks (a worker checks that it
runs the client's code by :func:`code_sha256`)."""

from __future__ import annotations

import hashlib
import subprocess
from functools import cache
from pathlib import Path

__version__ = "0.2.0"

PACKAGE_DIR = Path(__file__).resolve().parent


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@cache
def code_sha256() -> str:
    """sha256 over this package's own modules (names + bytes, tests excluded): equal on client and worker
    exactly when both run the same orchestration code."""
    h = hashlib.sha256()
    for p in sorted(PACKAGE_DIR.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def git_commit(root: Path) -> dict[str, object]:
    """{"git_commit": HEAD or None, "git_dirty": bool or None} of the repository at `root` (2 s limit per call)."""
    def git(*args: str) -> str | None:
        try:
            r = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=2)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return r.stdout.strip() if r.returncode == 0 else None

    head = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if head else None
    return {"git_commit": head, "git_dirty": None if status is None else bool(status)}


def versions() -> dict[str, str]:
    """Versions of this package and of the Python libraries a run or a report depends on."""
    import platform
    from importlib import metadata
    out = {"orchestration": __version__, "python": platform.python_version()}
    for dist in ("fmpy", "lcm", "numpy", "matplotlib", "dask", "distributed", "mujoco", "rerun-sdk",
                 "imageio-ffmpeg", "tqdm", "icub-models"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
