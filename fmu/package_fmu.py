#!/usr/bin/env python3
"""Packages WalkingController.fmu (FMI 2.0 or 3.0 Co-Simulation) with Python's zipfile.

    package_fmu.py --model-description XML --binary SO --urdf URDF --out FMU [--fmi3]
                   [--bundle SONAME]... [--platform-file SRC[=NAME]]... [--resource SRC[=NAME]]...
                   [--node EXE [--node-bundle SONAME]...]

Layout: modelDescription.xml; binaries/linux64/WalkingController.so (FMI 3.0:
binaries/x86_64-linux/) with the shared libraries it needs that a base Debian system lacks
(--bundle SONAME: the file ldd resolves for that soname, copied next to the binary, found
through the binary's RPATH $ORIGIN); resources/model.urdf. --platform-file adds any other file
to the platform folder (e.g. a helper executable), --resource any file to resources/.
--node adds the simulator node executable as resources/icub-dynamics (mode 0755) and
--node-bundle SONAME the library ldd resolves for it next to it (the node's RPATH is $ORIGIN).
"""
import argparse
import re
import subprocess
import sys
import zipfile
from pathlib import Path


def ldd_paths(binary: Path) -> dict[str, Path]:
    """soname -> resolved path, as the dynamic loader resolves the binary's dependencies."""
    out = subprocess.run(["ldd", str(binary)], check=True, capture_output=True, text=True).stdout
    paths = {}
    for line in out.splitlines():
        m = re.match(r"\s*(\S+)\s+=>\s+(\S+)\s+\(", line)
        if m:
            paths[m.group(1)] = Path(m.group(2))
    return paths


def pair(text: str) -> tuple[Path, str]:
    src, _, name = text.partition("=")
    return Path(src), name or Path(src).name


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model-description", required=True, type=Path)
    p.add_argument("--binary", required=True, type=Path, help="the cdylib (libwalking_controller_fmu.so)")
    p.add_argument("--urdf", required=True, type=Path, help="iCub URDF shipped as resources/model.urdf")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--fmi3", action="store_true", help="FMI 3.0 platform folder (x86_64-linux)")
    p.add_argument("--bundle", action="append", default=[], metavar="SONAME",
                   help="bundle the library ldd resolves for SONAME next to the binary")
    p.add_argument("--platform-file", action="append", default=[], metavar="SRC[=NAME]")
    p.add_argument("--resource", action="append", default=[], metavar="SRC[=NAME]")
    p.add_argument("--node", type=Path, help="simulator node executable, shipped as resources/icub-dynamics")
    p.add_argument("--node-bundle", action="append", default=[], metavar="SONAME",
                   help="bundle the library ldd resolves for SONAME of --node into resources/")
    args = p.parse_args()
    platform_files = [pair(f) for f in args.platform_file]
    resources = [(args.urdf, "model.urdf")] + [pair(r) for r in args.resource]
    for f in [args.model_description, args.binary] + [s for s, _ in platform_files + resources]:
        if not f.is_file():
            print(f"package_fmu.py: missing input {f}", file=sys.stderr)
            return 1
    if args.bundle:
        resolved = ldd_paths(args.binary)
        for soname in args.bundle:
            path = resolved.get(soname)
            if path is None or not path.is_file():
                print(f"package_fmu.py: {args.binary} does not load {soname} (ldd: {path})", file=sys.stderr)
                return 1
            platform_files.append((path.resolve(), soname))
    if args.node is not None:
        if not args.node.is_file():
            print(f"package_fmu.py: missing input {args.node}", file=sys.stderr)
            return 1
        resources.append((args.node, "icub-dynamics"))
        resolved = ldd_paths(args.node)
        for soname in args.node_bundle:
            path = resolved.get(soname)
            if path is None or not path.is_file():
                print(f"package_fmu.py: {args.node} does not load {soname} (ldd: {path})", file=sys.stderr)
                return 1
            resources.append((path.resolve(), soname))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".fmu.tmp")
    platform = "x86_64-linux" if args.fmi3 else "linux64"
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.write(args.model_description, "modelDescription.xml")
        z.write(args.binary, f"binaries/{platform}/WalkingController.so")
        for src, name in platform_files:
            z.write(src, f"binaries/{platform}/{name}")
        for src, name in resources:
            info = zipfile.ZipInfo.from_file(src, f"resources/{name}")
            info.compress_type = zipfile.ZIP_DEFLATED
            # Executables keep their mode (importers that honour it); the FMU sets it if lost.
            info.external_attr = (0o100755 if name == "icub-dynamics" else 0o100644) << 16
            z.writestr(info, src.read_bytes())
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
