"""Builds the orchestration's test-double FMU (double.c + lcm-gen C bindings + liblcm) into a .fmu.
TEST ONLY: the double holds the posture, it does not walk."""

import subprocess
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]


def build_double(out_dir: Path) -> Path:
    import fmpy
    out_dir = Path(out_dir)
    gen = out_dir / "lcmgen"
    gen.mkdir(parents=True, exist_ok=True)
    lcm_files = sorted(str(p) for p in (ROOT / "lcm_types" / "lcm").glob("*.lcm"))
    subprocess.run(["lcm-gen", "-c", "--c-cpath", str(gen), "--c-hpath", str(gen), *lcm_files], check=True,
                   capture_output=True)
    so = out_dir / "OrchestrationTestDouble.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", str(so), str(HERE / "double.c"),
                    *sorted(str(p) for p in gen.glob("*.c")), f"-I{headers}", f"-I{gen}", "-llcm", "-lm"],
                   check=True, capture_output=True, text=True)
    fmu = out_dir / "OrchestrationTestDouble.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(HERE / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/OrchestrationTestDouble.so")
    return fmu


if __name__ == "__main__":
    import sys
    print(build_double(Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/orch-double")))
