"""Compares two `make experiments` result folders (a baseline and a new run), for refactors that
must not change behaviour: the same runs, fall verdicts and fall times, adapted steps (count, and
largest footstep and timing change within the tolerance), and the
measured CoM trace within a tolerance (default 1e-6 m; lockstep runs are deterministic, so only
reordered floating-point sums may differ).

    python tests/compare_experiments.py BASELINE_RESULTS NEW_RESULTS [--com-tol 1e-6] [--skip-rows N]

`--skip-rows N` leaves the first N trace samples out of the CoM comparison (e.g. 1 when one side's
FMU reported no outputs before its first state, at t = 0).

Prints one line per run; exit status 0 when every run agrees, 1 otherwise."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

COM = ("com.measured.x", "com.measured.y", "com.measured.z")
VERDICT = ("fell", "fall_time_s", "adapted_steps", "adaptation_active_steps", "planned_steps_seen", "samples")


def load_trace(path: Path) -> dict[str, list[float]]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in ("time", *COM)}


def compare_run(base: Path, new: Path, com_tol: float, skip_rows: int = 0) -> tuple[bool, str]:
    sb = json.loads((base / "summary.json").read_text())
    sn = json.loads((new / "summary.json").read_text())
    problems = [f"{k}: {sb.get(k)!r} -> {sn.get(k)!r}" for k in VERDICT if sb.get(k) != sn.get(k)]
    for k in ("max_footstep_change_m", "max_timing_change_s"):
        a, b = sb.get(k), sn.get(k)
        if (a is None) != (b is None) or (a is not None and not abs(a - b) <= com_tol):
            problems.append(f"{k}: {a!r} -> {b!r}")
    tb, tn = load_trace(base / "trace.csv"), load_trace(new / "trace.csv")
    if tb["time"] != tn["time"]:
        problems.append(f"sample times differ ({len(tb['time'])} vs {len(tn['time'])} samples)")
        worst = math.inf
    else:
        worst = max(
            (abs(a - b) for k in COM for a, b in zip(tb[k][skip_rows:], tn[k][skip_rows:], strict=True)),
            default=0.0,
        )
        if not worst <= com_tol:
            problems.append(f"CoM differs by {worst:.3e} m > {com_tol:.1e} m")
    line = (f"{base.name}: fell={sn.get('fell')} fall_time={sn.get('fall_time_s')} "
            f"adapted_steps={sn.get('adapted_steps')} max |dCoM| = {worst:.3e} m over {len(tn['time'])} samples")
    if problems:
        line += "  DIFFERS: " + "; ".join(problems)
    return not problems, line


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("baseline", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--com-tol", type=float, default=1e-6, help="largest CoM difference [m] (default 1e-6)")
    p.add_argument("--skip-rows", type=int, default=0, help="trace samples left out at the start (default 0)")
    a = p.parse_args(argv)
    runs = sorted(d.name for d in a.baseline.iterdir() if (d / "summary.json").is_file())
    if not runs:
        print(f"no runs (folders with summary.json) in {a.baseline}", file=sys.stderr)
        return 1
    ok = True
    for name in runs:
        if not (a.new / name / "summary.json").is_file():
            print(f"{name}: missing in {a.new}")
            ok = False
            continue
        same, line = compare_run(a.baseline / name, a.new / name, a.com_tol, a.skip_rows)
        ok &= same
        print(line)
    print("all runs agree" if ok else "runs DIFFER")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
