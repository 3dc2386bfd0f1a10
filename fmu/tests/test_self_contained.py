"""The FMU is self-contained: it loads and runs with the system's liblcm and GLib hidden (a
mount namespace with /dev/null bind-mounted over them), its binary needs only libraries of a
base Debian system besides the bundled ones, and contains no path of the build machine.
Ports 7710-7711."""
import os
import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmu_helpers import FMU2, FMU3, ROOT, VENV_PY, Simulator, url

# Libraries of every Debian system (packages libc6, libgcc-s1: priority required).
BASE = {"linux-vdso.so.1", "libc.so.6", "libm.so.6", "libgcc_s.so.1", "ld-linux-x86-64.so.2",
        "libpthread.so.0", "libdl.so.2", "librt.so.1"}
HIDDEN = ["liblcm.so.1", "libglib-2.0.so.0"]
PLATFORM = {FMU2: "linux64", FMU3: "x86_64-linux"}


def extract(fmu: Path, into: Path) -> Path:
    assert fmu.is_file(), "make fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(into)
    for so in (into / "binaries").rglob("*.so*"):
        so.chmod(0o755)
    return into


def system_path(soname: str) -> Path:
    """The file the dynamic loader's cache resolves for soname (the one to hide)."""
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        m = re.match(rf"\s*{re.escape(soname)} \(.*x86-64.*\) => (\S+)", line)
        if m:
            return Path(m.group(1)).resolve()
    pytest.fail(f"{soname} is not installed on this system: nothing to hide")


@pytest.mark.parametrize("fmu", [FMU2, FMU3], ids=["fmi2", "fmi3"])
def test_only_base_debian_libraries_besides_the_bundled_ones(fmu, tmp_path):
    d = extract(fmu, tmp_path)
    binary = d / "binaries" / PLATFORM[fmu] / "WalkingController.so"
    out = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, check=True).stdout
    assert "not found" not in out, out
    bundled, system = set(), set()
    for line in out.splitlines():
        name = line.split()[0]
        m = re.search(r"=>\s+(\S+)", line)
        where = Path(m.group(1)).resolve() if m else None
        if where is not None and where.parent == binary.parent.resolve():
            bundled.add(name)
        else:
            system.add(Path(name).name)
    assert set(HIDDEN) <= bundled, out
    assert system <= BASE, f"not in a base Debian system: {system - BASE}\n{out}"


@pytest.mark.parametrize("fmu", [FMU2, FMU3], ids=["fmi2", "fmi3"])
def test_no_build_path_in_the_binary(fmu, tmp_path):
    d = extract(fmu, tmp_path)
    data = (d / "binaries" / PLATFORM[fmu] / "WalkingController.so").read_bytes()
    cargo_home = Path(os.environ.get("CARGO_HOME", Path.home() / ".cargo"))
    for path in {str(ROOT), str(ROOT.resolve()), str(cargo_home), str(Path.home()), "site-packages"}:
        assert path.encode() not in data, f"{path} is in the FMU binary"


RUN_ONE_SECOND = """
import ctypes, sys
from fmpy import simulate_fmu
for lib in {hidden!r}:
    try:
        ctypes.CDLL(lib)
    except OSError:
        continue
    sys.exit(f"{{lib}} is still loadable: the system library is not hidden")
r = simulate_fmu({fmu!r}, stop_time=1.0, step_size=0.01, output=["sim_time", "com.measured.z", "fallen"],
                 start_values={{"lcm.url": {url!r}, "lcm.prefix": {prefix!r}, "simulator_timeout": 5.0}})
print(len(r), float(r["time"][-1]), float(r["com.measured.z"][-1]), bool(r["fallen"][-1]))
"""


@pytest.mark.parametrize("fmu,port", [(FMU2, 7710), (FMU3, 7711)], ids=["fmi2", "fmi3"])
def test_extracted_fmu_runs_one_second_with_the_system_liblcm_hidden(fmu, port, tmp_path):
    d = extract(fmu, tmp_path / "fmu")
    hide = " && ".join(f"mount --bind /dev/null {system_path(lib)}" for lib in HIDDEN)
    script = RUN_ONE_SECOND.format(hidden=HIDDEN, fmu=str(d), url=url(port), prefix=f"hide{port}/")
    prefix = f"hide{port}/"
    with Simulator(port, prefix):
        out = subprocess.run(["unshare", "-m", "sh", "-c", f'{hide} && exec "$0" -c "$1"', str(VENV_PY), script],
                             capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, f"{out.stdout}\n{out.stderr[-3000:]}"
    rows, t_end, com_z, fallen = out.stdout.split()[-4:]
    assert int(rows) == 101 and float(t_end) == pytest.approx(1.0), out.stdout
    assert float(com_z) > 0.4 and fallen == "False", out.stdout
