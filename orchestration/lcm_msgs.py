"""The lcm-gen Python classes of lcm_types/lcm/*.lcm (package `walking`).

Imported from PYTHONPATH (``make lcm-python`` writes them to build/lcm_python); when absent they
are generated with ``lcm-gen -p`` into a temp cache keyed by the .lcm contents (never written by hand)."""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import tempfile
import subprocess
import sys

from .components import ROOT, MissingComponent

LCM_DIR = ROOT / "lcm_types" / "lcm"


def _cache_dir():
    h = hashlib.sha256()
    for p in sorted(LCM_DIR.glob("*.lcm")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    from pathlib import Path
    return Path(tempfile.gettempdir()) / f"orchestration-lcm-python-{h.hexdigest()[:12]}"


def walking():
    """The `walking` package of lcm-gen classes."""
    try:
        return importlib.import_module("walking")
    except ImportError:
        pass
    GENERATED = _cache_dir()
    if not (GENERATED / "walking" / "__init__.py").exists():
        gen = shutil.which("lcm-gen")
        if gen is None:
            raise MissingComponent("lcm-gen not found: run `make deps` (Debian package liblcm-bin), then `make lcm-python`")
        files = sorted(str(p) for p in LCM_DIR.glob("*.lcm"))
        tmp = tempfile.mkdtemp(prefix=GENERATED.name + ".", dir=GENERATED.parent)
        subprocess.run([gen, "-p", "--ppath", tmp, *files], check=True)
        try:
            os.rename(tmp, GENERATED)  # atomic: parallel workers never see a half-written package
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)  # another process won the race
    if str(GENERATED) not in sys.path:
        sys.path.insert(0, str(GENERATED))
    return importlib.import_module("walking")


def current_session(lc, prefix: str, timeout: float = 1.0) -> int:
    """Session id of the simulator on `lc` + `prefix`, from its next SIM_STATUS (0 if none within
    `timeout` s). DISTURBANCE and SIM_CONTROL other than RESET must carry it (dynamics/README.md)."""
    import select
    import time
    w = walking()
    seen: list[int] = []
    sub = lc.subscribe(prefix + "SIM_STATUS", lambda ch, data: seen.append(w.sim_status_t.decode(data).session))
    try:
        deadline = time.monotonic() + timeout
        while not seen and time.monotonic() < deadline:
            if select.select([lc.fileno()], [], [], 0.02)[0]:
                lc.handle()
    finally:
        lc.unsubscribe(sub)
    return seen[-1] if seen else 0
