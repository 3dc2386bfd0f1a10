#!/usr/bin/env python3
"""Packages WalkingController.fmu (FMI 2.0 Co-Simulation) with Python's zipfile.

    package_fmu.py --model-description XML --binary SO --urdf URDF --out FMU [--fmi3]

Layout: modelDescription.xml, binaries/linux64/WalkingController.so (FMI 3.0:
binaries/x86_64-linux/), resources/model.urdf.
"""
import argparse
import sys
import zipfile
from pathlib import Path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model-description", required=True, type=Path)
    p.add_argument("--binary", required=True, type=Path, help="the cdylib (libwalking_controller_fmu.so)")
    p.add_argument("--urdf", required=True, type=Path, help="iCub URDF shipped as resources/model.urdf")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--fmi3", action="store_true", help="FMI 3.0 platform folder (x86_64-linux)")
    args = p.parse_args()
    for f in (args.model_description, args.binary, args.urdf):
        if not f.is_file():
            print(f"package_fmu.py: missing input {f}", file=sys.stderr)
            return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.write(args.model_description, "modelDescription.xml")
        platform = "x86_64-linux" if args.fmi3 else "linux64"
        z.write(args.binary, f"binaries/{platform}/WalkingController.so")
        z.write(args.urdf, "resources/model.urdf")
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
