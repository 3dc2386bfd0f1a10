#!/usr/bin/env python3
"""Runs the FMU in one co-simulation importer and writes the outputs after every step as JSON
(a file: libcosim logs to stdout).

    run_importer.py fmpy|libcosimpy|ecospy FMU --url URL --prefix P --stop T --step H --outputs a,b,c --json OUT

Every importer: parameters lcm.url, lcm.prefix (and simulator_timeout 5 s), fixed step H from 0
to T, the listed outputs read after each step (rows at H, 2H, ..., T). ecospy needs TBB:
`LD_LIBRARY_PATH=.venv/lib` (pip package tbb). Used by fmu/tests/test_importers.py.
"""
import argparse
import json
import sys


def run_fmpy(fmu, start, outputs, stop, step):
    from fmpy import simulate_fmu
    r = simulate_fmu(fmu, stop_time=stop, step_size=step, output_interval=step, start_values=start, output=outputs)
    rows = [[float(row[n]) for n in outputs] for row in r]
    return rows[1:]  # row 0 is t = 0 (after initialisation)


def run_libcosimpy(fmu, start, outputs, stop, step):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ns = round(step * 1e9)
    execution = CosimExecution.from_step_size(step_size=ns)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="wc"))
    variables = {v.name.decode(): v for v in execution.slave_variables(index)}
    for name, value in start.items():
        ref = variables[name].reference
        if isinstance(value, str):
            execution.string_initial_value(index, ref, value)
        else:
            execution.real_initial_value(index, ref, float(value))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    kinds = {}
    for name in outputs:
        v = variables[name]
        kinds[name] = (v.type, v.reference)
    rows = []
    for _ in range(round(stop / step)):
        if not execution.step():
            raise RuntimeError(f"libcosim step failed: {execution.status()}")
        row = []
        for name in outputs:
            t, ref = kinds[name]
            if t == CosimVariableType.REAL.value:
                row.append(float(observer.last_real_values(index, [ref])[0]))
            elif t == CosimVariableType.INTEGER.value:
                row.append(float(observer.last_integer_values(index, [ref])[0]))
            else:
                row.append(float(observer.last_boolean_values(index, [ref])[0]))
        rows.append(row)
    return rows


def run_ecospy(fmu, start, outputs, stop, step):
    from ecospy import EcosSimulation, EcosSimulationStructure
    from fmpy import read_model_description
    types = {v.name: v.type for v in read_model_description(fmu).modelVariables}
    structure = EcosSimulationStructure()
    structure.add_model("wc", fmu)
    structure.add_parameter_set("init", {f"wc::{k}": v for k, v in start.items()})
    sim = EcosSimulation(structure=structure, step_size=step)
    sim.init(parameter_set="init")
    rows = []
    for _ in range(round(stop / step)):
        sim.step()
        row = []
        for name in outputs:
            ident = f"wc::{name}"
            t = types[name]
            if t in ("Real", "Float64"):
                row.append(sim.get_real(ident))
            elif t in ("Integer", "Int32"):
                row.append(float(sim.get_integer(ident)))
            else:
                row.append(float(sim.get_bool(ident)))
        rows.append(row)
    sim.terminate()
    sim.free()
    return rows


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("importer", choices=["fmpy", "libcosimpy", "ecospy"])
    p.add_argument("fmu")
    p.add_argument("--url", required=True)
    p.add_argument("--prefix", required=True)
    p.add_argument("--stop", type=float, required=True)
    p.add_argument("--step", type=float, required=True)
    p.add_argument("--outputs", required=True)
    p.add_argument("--json", required=True)
    a = p.parse_args()
    start = {"lcm.url": a.url, "lcm.prefix": a.prefix, "simulator_timeout": 5.0}
    outputs = a.outputs.split(",")
    run = {"fmpy": run_fmpy, "libcosimpy": run_libcosimpy, "ecospy": run_ecospy}[a.importer]
    rows = run(a.fmu, start, outputs, a.stop, a.step)
    with open(a.json, "w") as f:
        json.dump({"outputs": outputs, "rows": rows}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
