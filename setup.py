"""setuptools hook of pyproject.toml: the wheel also carries the lcm-gen Python classes of
lcm_types/lcm/*.lcm (package `walking`, so `import walking` works wherever the orchestration
package is installed). They are generated at build time by the standard lcm-gen (Debian
liblcm-bin, or the one of the `lcm` Python package next to this interpreter), never by hand."""

import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def lcm_gen() -> str:
    found = shutil.which("lcm-gen") or shutil.which("lcm-gen", path=str(Path(sys.executable).parent))
    if found is None:
        raise SystemExit("lcm-gen not found: install Debian liblcm-bin (`make deps`) or the `lcm` Python package")
    return found


class BuildPyWithLcmTypes(build_py):
    def run(self):
        super().run()
        files = sorted(str(p) for p in (HERE / "lcm_types" / "lcm").glob("*.lcm"))
        if not files:
            raise SystemExit(f"no LCM definitions in {HERE / 'lcm_types' / 'lcm'}")
        subprocess.run([lcm_gen(), "-p", "--ppath", self.build_lib, *files], check=True)


setup(cmdclass={"build_py": BuildPyWithLcmTypes})
