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
