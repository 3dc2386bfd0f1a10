"""The lcm-gen Python classes of lcm_types/lcm/*.lcm (package `walking`).

Imported from PYTHONPATH (``make lcm-python`` writes them to build/lcm_python); when absent they
are generated with ``lcm-gen -p`` into a temp cache keyed by the .lcm contents (never written by hand)."""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile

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
