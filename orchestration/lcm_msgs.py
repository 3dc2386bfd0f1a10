"""The lcm-gen Python classes of lcm_types/lcm/*.lcm (package `walking`).

Imported as installed with this package (setup.py generates them into the wheel) or from PYTHONPATH
(``make lcm-python`` writes them to build/lcm_python); when absent they
are generated with ``lcm-gen -p`` into a temp cache keyed by the .lcm contents (never written by
hand). A cluster worker, which has no repository, gets the .lcm texts from its task
(:func:`walking` with `definitions`)."""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .components import ROOT, MissingComponent

LCM_DIR = ROOT / "lcm_types" / "lcm"


def _local_definitions() -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(LCM_DIR.glob("*.lcm"))}


def _cache_dir(definitions: dict[str, str]) -> Path:
    h = hashlib.sha256()
    for name in sorted(definitions):
        h.update(name.encode())
        h.update(definitions[name].encode())
    return Path(tempfile.gettempdir()) / f"orchestration-lcm-python-{h.hexdigest()[:12]}"


def walking(definitions: dict[str, str] | None = None):
    """The `walking` package of lcm-gen classes; from `definitions` ({file name: .lcm text}) when given."""
    if definitions is None:
        try:
            return importlib.import_module("walking")
        except ImportError:
            pass
        definitions = _local_definitions()
        if not definitions:
            raise MissingComponent(f"no LCM message definitions in {LCM_DIR} and no `walking` package on PYTHONPATH "
                                   "(run `make lcm-python`)")
    generated = _cache_dir(definitions)
    if not (generated / "walking" / "__init__.py").exists():
        gen = shutil.which("lcm-gen")
        if gen is None:
            raise MissingComponent("lcm-gen not found: run `make deps` (Debian package liblcm-bin), then `make lcm-python`")
        generated.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=generated.name + ".", dir=generated.parent))
        src = tmp / "src"
        src.mkdir()
        for name, text in definitions.items():
            if Path(name).name != name or not name.endswith(".lcm"):
                raise ValueError(f"bad LCM definition file name {name!r}")
            (src / name).write_text(text)
        subprocess.run([gen, "-p", "--ppath", str(tmp), *sorted(str(p) for p in src.iterdir())], check=True,
                       capture_output=True)
        shutil.rmtree(src)
        try:
            os.rename(tmp, generated)  # atomic: parallel workers never see a half-written package
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)  # another process won the race
    mod = sys.modules.get("walking")
    if mod is not None:
        return mod
    if str(generated) not in sys.path:
        sys.path.insert(0, str(generated))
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
