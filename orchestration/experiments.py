"""The paper's experiments (Sec. IV): a straight walk with a 50 N, 0.1 s lateral push on the
pelvis and a circular walk with a 50 N, 0.1 s push on the pelvis, each with and without step
adaptation; then a short text report."""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import ports
from .run import RunError, run_scenario
from .scenario import Gait, Push, Scenario

REPORT_FIELDS = ["scenario", "adaptation", "push_force_N", "push_duration_s", "fell", "fall_time_s",
                 "adapted_steps", "max_dcm_error_m", "completed", "error"]


def paper_scenarios(push: Push, circle_radius: float = 1.0, circle_direction_deg: float | None = None,
                    gait_overrides: dict[str, Any] | None = None, **scenario_kw) -> list[Scenario]:
    """Four scenarios: (straight, circle) x (adaptation on, off)."""
    g = gait_overrides or {}
    straight = Gait(path="straight", **g)
    circle = Gait(path="circle", circle_radius=circle_radius, turn_left=True, **g)
    circle_push = push if circle_direction_deg is None else dataclasses.replace(push, direction_deg=circle_direction_deg)
    out = []
    for base, gait, p in (("straight_lateral_push", straight, push), ("circle_push", circle, circle_push)):
        for on in (True, False):
            out.append(Scenario(name=f"{base}_{'adaptation' if on else 'no_adaptation'}", gait=gait, push=p,
                                adaptation=on, **scenario_kw))
    return out


def run_experiments(scenarios: list[Scenario], out_dir: Path, *, base_port: int = ports.EXPERIMENTS_BASE,
                    build: bool = True, lcm_log: bool = True, wall_timeout: float | None = None,
                    log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Runs each scenario in out_dir/<name> on port base_port + i; writes summary.csv and report.txt."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    alloc = ports.PortAllocator(base_port, ports.EXPERIMENTS_SIZE if base_port == ports.EXPERIMENTS_BASE else 10_000)
    rows = []
    for i, sc in enumerate(scenarios):
        try:
            s = run_scenario(sc, out_dir / sc.name, alloc.port(i), build=build and i == 0, lcm_log=lcm_log,
                             wall_timeout=wall_timeout, log=log)
        except RunError as e:
            log(str(e))
            sp = out_dir / sc.name / "summary.json"
            s = json.loads(sp.read_text()) if sp.exists() else {"scenario": sc.name, "adaptation": sc.adaptation,
                                                                  "error": str(e)}
        rows.append(s)
        log(f"[{sc.name}] {_verdict(s)}")
    with open(out_dir / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=REPORT_FIELDS, extrasaction="ignore")
        w.writeheader()
        for s in rows:
            w.writerow({k: s.get(k) for k in REPORT_FIELDS})
    text = report(rows)
    (out_dir / "report.txt").write_text(text)
    log(text)
    return rows


def _verdict(s: dict[str, Any]) -> str:
    if s.get("fell") is None:
        return f"NO RESULT ({s.get('error')})"
    v = f"fell at t = {s['fall_time_s']:.2f} s" if s["fell"] else "did not fall"
    if s.get("error"):
        v += f" (run ended early: {s['error']})"
    elif s.get("push") is None:
        v += " (push NOT applied)"
    return v


def report(rows: list[dict[str, Any]]) -> str:
    """Per scenario: fell or not, with and without adaptation."""
    by: dict[str, dict[bool, dict]] = {}
    for s in rows:
        base = s["scenario"].replace("_no_adaptation", "").replace("_adaptation", "")
        by.setdefault(base, {})[bool(s.get("adaptation"))] = s
    lines = ["Push-recovery experiments (paper Sec. IV)", ""]
    for base, d in by.items():
        lines.append(f"{base}:")
        for on in (True, False):
            s = d.get(on)
            if s is None:
                continue
            push = f"{s.get('push_force_N', 0):.0f} N for {s.get('push_duration_s', 0):.2f} s"
            dcm = s.get("max_dcm_error_m")
            dcm_s = f", max DCM error {dcm:.3f} m" if isinstance(dcm, (int, float)) else ""
            lines.append(f"  adaptation {'on ' if on else 'off'}: {_verdict(s)}; push {push}; "
                         f"adapted steps {s.get('adapted_steps', '-')}{dcm_s}")
    return "\n".join(lines) + "\n"


MARGIN_FIELDS = ["experiment", "adaptation", "push_force_N", "experiment_fell", "max_survived_N", "smallest_fall_N",
                 "resolution_N", "no_fall_seen", "runs", "failed_runs"]


def margins(scenarios: list[Scenario], rows: list[dict[str, Any]], out_dir: Path, client=None, *,
            base_port: int, rounds: int = 5, max_force: float = 150.0, window_steps: float = 4.0,
            progress: bool = False) -> list[dict[str, Any]]:
    """Each experiment's margin: the largest push force [N] survived with the experiment's own push (same
    link, direction, duration, step and phase), gait and adaptation input, by bisection on Dask (`client`;
    None: one after the other). The experiment's own verdict is the first probe: survived -> bisection in
    [F, max_force], fell -> [0, F]; then `rounds` probes, each a run that survives when it has not fallen
    `window_steps` step durations after the push start (as in ``make capability``). Writes margin.csv and
    runs under out_dir/margin/; returns one row per experiment run."""
    from . import components
    from .capability import CapabilitySpec, Cell, CellJob, PathSpec, Probe, run_jobs
    from .run import _default_of, _fmu_variables
    from .sweep import sweep_task
    out_dir = Path(out_dir)
    _, variables = _fmu_variables(components.check_fmu())
    jobs, scs = [], {}
    for sc, r in zip(scenarios, rows, strict=True):
        if sc.push is None or r.get("fell") is None or r.get("error"):
            continue
        d = sc.push.duration
        spec = CapabilitySpec(paths=(PathSpec(sc.name, sc.gait, sc.name),), scan=(), check=(),
                              max_impulse=max_force * d, rounds=rounds, push_duration=d, confirm="none", retries=0)
        f0 = sc.push.force
        cell = Cell(sc.name, sc.push.direction_deg, sc.push.phase or 0.0, "position+timing" if sc.adaptation else "off",
                    "bisect")
        job = CellJob(cell, spec, lo=0.0 if r["fell"] else f0 * d, hi=f0 * d if r["fell"] else max_force * d)
        jobs.append(job)
        scs[sc.name] = (sc, r)
    if not jobs:
        return []

    def task_of(job, probe: Probe, index: int) -> dict:
        sc, _ = scs[job.cell.path]
        sd = sc.gait.step_duration or _default_of(variables, "gait.step_duration", 1.0)
        name = f"m{index:02d}_{sc.name}_{probe.round}" + (f"r{probe.attempt}" if probe.attempt else "")
        m = dataclasses.replace(sc, name=name, push=dataclasses.replace(sc.push, force=probe.impulse / sc.push.duration),
                                run_after_push=window_steps * sd, stop_after_fall=0.05)
        m.validate()
        port = base_port + index
        ports.lcm_url(port)
        return {"index": index, "force_N": m.push.force, "direction_deg": m.push.direction_deg, "phase": m.push.phase,
                "step": m.push.step, "adaptation": m.adaptation, "port": port, "scenario": m.to_json(),
                "lcm_log": False, "plots": False, "keep_all": False, "wall_timeout": 120.0,
                "returned": ["summary.json", "scenario.json", "fmu.log", "simulator.log"], "run_dir":
                str(out_dir / "margin" / name), "bundle": None,
                "tags": {"experiment": sc.name, "impulse_Ns": probe.impulse, "purpose": "bisect"}}

    runs = run_jobs(jobs, task_of, sweep_task, client, progress=progress)
    out = []
    for job in jobs:
        sc, r = scs[job.cell.path]
        d = sc.push.duration
        mine = [x for x in runs if x.get("experiment") == sc.name]
        falls = [x["force_N"] for x in mine if x.get("fell") is True] + ([sc.push.force] if r["fell"] else [])
        limit = min(falls) if falls else float("inf")
        ok = [x["force_N"] for x in mine if x.get("fell") is False and x["force_N"] < limit] + \
            ([sc.push.force] if not r["fell"] and sc.push.force < limit else [])
        out.append({"experiment": sc.name, "adaptation": sc.adaptation, "push_force_N": sc.push.force,
                    "experiment_fell": r["fell"], "max_survived_N": max(ok) if ok else None,
                    "smallest_fall_N": min(falls) if falls else None, "resolution_N": (job.hi - job.lo) / d,
                    "no_fall_seen": not falls, "runs": len(mine),
                    "failed_runs": sum(1 for x in mine if x.get("fell") is None)})
    with open(out_dir / "margin.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=MARGIN_FIELDS)
        w.writeheader()
        for m in out:
            w.writerow({k: ("" if m.get(k) is None else m.get(k)) for k in MARGIN_FIELDS})
    return out


def margin_report(ms: list[dict[str, Any]], window_steps: float = 4.0) -> str:
    """report.txt's margin section (empty list: says it was not measured)."""
    lines = ["", "Margins (largest push force survived, same push as the experiment; bisection, a run survives when "
             f"not fallen {window_steps:g} step durations after the push start):"]
    if not ms:
        return "\n".join(lines + ["  not measured (make experiments ARGS=... --no-margin, or the experiments failed)"]) + "\n"
    for m in ms:
        if m["max_survived_N"] is None:
            v = f"nothing survived (fell at {m['smallest_fall_N']:.1f} N)"
        elif m["no_fall_seen"]:
            v = f">= {m['max_survived_N']:.1f} N (no fall up to it)"
        else:
            v = f"{m['max_survived_N']:.1f} N (smallest fall {m['smallest_fall_N']:.1f} N)"
        lines.append(f"  {m['experiment']}: {v}; experiment push {m['push_force_N']:.0f} N "
                     f"({'fell' if m['experiment_fell'] else 'survived'}); resolution {m['resolution_N']:.1f} N; "
                     f"{m['runs']} runs" + (f", {m['failed_runs']} without result" if m["failed_runs"] else ""))
    return "\n".join(lines) + "\n"
