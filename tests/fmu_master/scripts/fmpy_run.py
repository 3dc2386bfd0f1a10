#!/usr/bin/env python3
"""Runs an FMU with fmpy.simulate_fmu and writes the recorded outputs as CSV (time first).

    fmpy_run.py FMU --stop T --step H --outputs a,b,c --csv OUT [--set NAME=VALUE]...

Values of --set are parsed by the variable's type in the model description.
"""
import argparse
import sys

from fmpy import read_model_description, simulate_fmu


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("fmu")
    p.add_argument("--stop", type=float, required=True)
    p.add_argument("--step", type=float, required=True)
    p.add_argument("--outputs", required=True)
    p.add_argument("--csv", required=True)
    p.add_argument("--set", action="append", default=[])
    a = p.parse_args()
    md = read_model_description(a.fmu)
    types = {v.name: v.type for v in md.modelVariables}
    start = {}
    for s in a.set:
        name, text = s.split("=", 1)
        t = types[name]
        start[name] = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": lambda x: x in ("true", "1"),
                       "String": str}[t](text)
    outputs = a.outputs.split(",")
    r = simulate_fmu(a.fmu, stop_time=a.stop, step_size=a.step, output_interval=a.step, start_values=start,
                     output=outputs)
    with open(a.csv, "w") as f:
        f.write(",".join(["time"] + outputs) + "\n")
        for row in r:
            f.write(",".join(repr(float(row[n])) for n in ["time"] + outputs) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
