"""`make capability` (orchestration.capability): the upward scan's bookkeeping (monotone and non-monotone fake
survival), adaptation modes, the targets
evaluation on synthetic tables, the polar map, the experiments' margin report; and one tiny real capability
run through a Dask LocalCluster, the FMU and the simulator node (LCM ports 21000-21099, in the sweep's way:
base port + run index)."""

import csv
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from orchestration import capability as cap
from orchestration import experiments, plots, report_html

from .conftest import fmu_or_skip, simulator

ROOT = Path(__file__).resolve().parents[2]
E2E_PORT = 21000  # this file's LCM ports: 21000-21099


def small_spec(**kw) -> cap.CapabilitySpec:
    base = dict(paths=cap.default_paths(), scan=(("straight", (90.0, 0.0), (0.35,), ("off", "position+timing")),),
                check=(("circle", (90.0,), (0.35,)),), max_impulse=25.0, scan_step=2.0, fine_step=0.5,
                above_falls=2, confirm="lateral")
    base.update(kw)
    return cap.CapabilitySpec(**base)


def fake_runner(threshold, errors=None, survives=None):
    """A stand-in for sweep_task: fell = impulse > threshold(task), or not survives(task, impulse) when given;
    `errors` {key: count} of runs without result. Tests the scheduling and bookkeeping only, never the
    controller."""
    errors = dict(errors or {})
    seen = []

    def fn(task):
        seen.append(task)
        tags = task["tags"]
        row = {"index": task["index"], "direction_deg": task["direction_deg"], "phase": task["phase"],
               "adaptation": task["adaptation"], "port": task["port"], **tags, "run_dir": task["run_dir"],
               "push": {"start_s": 4.0}, "time_offset_s": 0.0, "steps_after_push": 3, "swing_foot_at_push": 1}
        key = (tags["path"], task["direction_deg"], task["phase"], tags["mode"], tags["purpose"])
        if errors.get(key, 0) > 0:
            errors[key] -= 1
            row.update(fell=None, error="simulated failure")
            return row
        fell = (not survives(task, tags["impulse_Ns"])) if survives else tags["impulse_Ns"] > threshold(task)
        row.update(fell=fell, fall_time_s=5.0 if fell else None, completed=not fell, error="")
        return row
    fn.seen = seen
    return fn


def thresholds(task):
    t = task["tags"]
    base = {"off": 4.4, "position": 6.0, "position+timing": 9.7}[t["mode"]]
    return base + (10.0 if task["direction_deg"] == 0.0 else 0.0)


def test_mode_settings_change_only_the_adaptation_parameters():
    assert cap.mode_settings("off") == (False, {"adaptation.enabled": False})
    assert cap.mode_settings("position") == (True, {"adaptation.timing_tolerance": 0.0})
    assert cap.mode_settings("position+timing") == (True, {})
    with pytest.raises(ValueError, match="adaptation mode must be one of off, position, position"):
        cap.mode_settings("timing")
    spec = small_spec(parameters={"gains.k_dcm": 1.7})
    scs = {m: cap.scenario_for(spec, cap.Cell("straight", 90.0, 0.35, m, "scan"), cap.Probe(5.0, "coarse", 1),
                               "x", 0.8).to_json() for m in cap.MODES}
    for m, sc in scs.items():
        assert sc["parameters"]["gains.k_dcm"] == 1.7  # the one parameter set, in every mode
        assert sc["push"]["force"] == pytest.approx(50.0) and sc["push"]["duration"] == 0.1
        assert sc["run_after_push"] == pytest.approx(4 * 0.8)
        rest = {k: v for k, v in sc.items() if k not in ("parameters", "adaptation")}
        assert rest == {k: v for k, v in scs["position+timing"].items() if k not in ("parameters", "adaptation")}, m
    assert scs["off"]["adaptation"] is False and scs["position"]["adaptation"] is True
    confirm = cap.scenario_for(spec, cap.Cell("straight", 90.0, 0.35, "off", "scan"), cap.Probe(5.0, "confirm", 1),
                               "x", 0.8)
    assert confirm.run_after_push is None  # the whole walk


def test_spec_validation_names_the_option():
    with pytest.raises(ValueError, match="--param adaptation.enabled: set by the adaptation mode"):
        small_spec(parameters={"adaptation.enabled": True}).validate()
    with pytest.raises(ValueError, match=r"--scan-step must be in \(0, --max-impulse 25\]"):
        small_spec(scan_step=30.0).validate()
    with pytest.raises(ValueError, match=r"--fine-step must be in \(0, --scan-step 2\]"):
        small_spec(fine_step=0.0).validate()
    with pytest.raises(ValueError, match="--scan-step 2 must be an integer multiple of --fine-step 0.3"):
        small_spec(fine_step=0.3).validate()
    with pytest.raises(ValueError, match="--above-falls must be in 0..20"):
        small_spec(above_falls=-1).validate()
    with pytest.raises(ValueError, match="--max-impulse must be > 0"):
        small_spec(max_impulse=-1.0).validate()
    with pytest.raises(ValueError, match="--phases: a gait phase must be in"):
        small_spec(scan=(("straight", (90.0,), (1.2,), ("off",)),)).validate()
    with pytest.raises(ValueError, match="unknown path 'moon'"):
        small_spec(scan=(("moon", (90.0,), (0.1,), ("off",)),)).validate()
    with pytest.raises(ValueError, match="--confirm must be one of"):
        small_spec(confirm="some").validate()


def run_scan(spec, fn):
    jobs = [cap.ScanJob(c, spec) for c in spec.cells()]
    rows = cap.run_jobs(jobs, lambda j, p, i: cap.make_task(spec, i, j.cell, p, Path("/nonexistent"), 0.8, None),
                        fn, client=None, progress=False)
    return jobs, rows


def probes_of(rows, d=90.0, mode="off"):
    return [(r["purpose"], r["impulse_Ns"]) for r in rows
            if r["direction_deg"] == d and r["mode"] == mode and r["kind"] == "scan"]


def test_the_scan_finds_each_cells_threshold_on_the_grid_and_confirms_lateral_cells():
    spec = small_spec()
    fn = fake_runner(thresholds)
    _, rows = run_scan(spec, fn)
    cells = {(c["direction_deg"], c["mode"]): c for c in cap.cell_results(rows)}
    assert len(cells) == 4
    for (d, mode), c in cells.items():
        thr = {"off": 4.4, "position+timing": 9.7}[mode] + (10.0 if d == 0.0 else 0.0)
        assert c["survived_to_Ns"] == pytest.approx(math.floor(thr / 0.5) * 0.5), (d, mode, c)  # on the 0.5 grid
        assert c["first_fall_Ns"] - c["survived_to_Ns"] == pytest.approx(0.5)  # the resolution = fine step
        assert c["max_survived_any_Ns"] == c["survived_to_Ns"] and c["islands_Ns"] == "" and not c["no_fall_seen"]
        assert c["confirmed_full_walk"] is (True if d == 90.0 else None)
        assert c["swing_foot"] == "right" and c["min_steps_after_push"] == 3
    # coarse 2 N s upwards to the first fall, fine 0.5 N s above the last coarse survival, then coarse above the
    # first fall until 2 consecutive falls, then the whole-walk confirmation of survived_to
    assert probes_of(rows) == [("coarse", 2.0), ("coarse", 4.0), ("coarse", 6.0), ("fine", 4.5), ("above", 8.0),
                               ("above", 10.0), ("confirm", 4.0)]
    assert probes_of(rows, 90.0, "position+timing") == [
        ("coarse", 2.0), ("coarse", 4.0), ("coarse", 6.0), ("coarse", 8.0), ("coarse", 10.0), ("fine", 8.5),
        ("fine", 9.0), ("fine", 9.5), ("above", 12.0), ("above", 14.0), ("confirm", 9.5)]
    assert probes_of(rows, 0.0, "position+timing")[-3:] == [("fine", 19.5), ("above", 22.0), ("above", 24.0)]
    checks = cap.check_results(rows)
    assert [(c["path"], c["impulse_Ns"], c["passed"]) for c in checks] == [("circle", 5.0, True)]  # 5 < 9.7
    # ports are base + run index, every run its own
    assert len({r["port"] for r in rows}) == len(rows)
    assert [r["index"] for r in rows] == sorted(r["index"] for r in rows) == list(range(len(rows)))


def islands(task, impulse):
    """Survival as measured in-process (straight, -90 deg, phase 0.35, position+timing, before the balance
    work of commit c8bff5c): 5-8 N s survive, 9-11 fall, 12 and 14 survive, 16 falls, 18 survives, above falls."""
    return impulse <= 8.7 or 12.0 <= impulse <= 14.2 or 17.9 <= impulse <= 18.6


def test_non_monotone_survival_reports_the_first_fall_bounded_figure_and_the_islands_above_it():
    spec = small_spec(scan=(("straight", (-90.0,), (0.35,), ("position+timing",)),), check=())
    jobs, rows = run_scan(spec, fake_runner(None, survives=islands))
    [c] = cap.cell_results(rows)
    assert c["survived_to_Ns"] == 8.5 and c["first_fall_Ns"] == 9.0  # not 14 or 18: 9 N s fell
    assert c["max_survived_any_Ns"] == 18.0 and c["islands_Ns"] == "12;14;18"
    assert cap.cell_text(c) == "8.50 (18.00)"
    assert probes_of(rows, -90.0, "position+timing") == [
        ("coarse", 2.0), ("coarse", 4.0), ("coarse", 6.0), ("coarse", 8.0), ("coarse", 10.0), ("fine", 8.5),
        ("fine", 9.0), ("above", 12.0), ("above", 14.0), ("above", 16.0), ("above", 18.0), ("above", 20.0),
        ("above", 22.0), ("confirm", 8.5)]
    # every probe up to survived_to survived, the next grid point fell
    assert all(not r["fell"] for r in rows if r["impulse_Ns"] <= 8.5)
    assert any(r["fell"] and r["impulse_Ns"] == 8.5 + 0.5 for r in rows)
    # the targets read survived_to, never the islands
    assert cap._value(c) == 8.5
    # a bisection of the same survival reports the top of an island above the fall at 9 N s
    bis = cap.CellJob(cap.Cell("straight", -90.0, 0.35, "position+timing", "bisect"),
                      small_spec(rounds=6, confirm="none"))
    brows = cap.run_jobs([bis], lambda j, p, i: cap.make_task(spec, i, j.cell, p, Path("/x"), 0.8, None),
                         fake_runner(None, survives=islands), progress=False)
    [b] = cap.cell_results(brows)
    assert b["survived_to_Ns"] == pytest.approx(14.0625) and b["first_fall_Ns"] > 14.0625 > c["survived_to_Ns"]


def test_scan_edge_cases_nothing_survives_the_first_coarse_point_and_no_fall_up_to_the_top():
    one = small_spec(scan=(("straight", (90.0,), (0.1,), ("off",)),), check=())
    # 2 N s falls: the fine scan 0.5, 1.0, 1.5 below it
    _, rows = run_scan(one, fake_runner(lambda t: 1.2))
    assert probes_of(rows, 90.0, "off") == [("coarse", 2.0), ("fine", 0.5), ("fine", 1.0), ("fine", 1.5),
                                            ("above", 4.0), ("above", 6.0), ("confirm", 1.0)]
    # even 0.5 N s falls: nothing survived, no confirmation run
    _, rows = run_scan(one, fake_runner(lambda t: 0.3))
    [c] = cap.cell_results(rows)
    assert c["survived_to_Ns"] is None and c["first_fall_Ns"] == 0.5 and cap.cell_text(c) == "<0.50"
    assert cap._value(c) == 0.0 and all(r["purpose"] != "confirm" for r in rows)
    # no fall up to the top of the grid (12 coarse points <= 25 N s): a lower bound, no fine or above probes
    _, rows = run_scan(one, fake_runner(lambda t: 100.0))
    [c] = cap.cell_results(rows)
    assert [p for p, _ in probes_of(rows, 90.0, "off")] == ["coarse"] * 12 + ["confirm"]
    assert c["survived_to_Ns"] == 24.0 and c["no_fall_seen"] and cap.cell_text(c) == "≥24.00"
    # the probes above the first fall stop at the top of the grid; above_falls 0: none
    _, rows = run_scan(dataclasses.replace(one, above_falls=0), fake_runner(lambda t: 9.7))
    assert [p for p, _ in probes_of(rows, 90.0, "off")] == ["coarse"] * 5 + ["fine"] * 3 + ["confirm"]
    _, rows = run_scan(one, fake_runner(None, survives=lambda t, i: i <= 4.2 or i >= 8.0))
    assert probes_of(rows, 90.0, "off")[4:] == [("above", v) for v in (8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0,
                                                                      22.0, 24.0)] + [("confirm", 4.0)]
    [c] = cap.cell_results(rows)
    assert c["survived_to_Ns"] == 4.0 and c["first_fall_Ns"] == 4.5 and c["max_survived_any_Ns"] == 24.0
    assert c["islands_Ns"] == "8;10;12;14;16;18;20;22;24" and cap.cell_text(c) == "4.00 (24.00)"
    # a fall between coarse points below S is not seen: the measure is exact on the probed grid only
    _, rows = run_scan(one, fake_runner(None, survives=lambda t, i: not 2.6 < i < 3.4 and i <= 9.7))
    [c] = cap.cell_results(rows)
    assert c["survived_to_Ns"] == 9.5
    # the upper bound of a job's runs (the progress bar, the port range) holds
    for thr in (0.3, 1.2, 9.7, 100.0):
        job = cap.ScanJob(one.cells()[0], one)
        rows = cap.run_jobs([job], lambda j, p, i: cap.make_task(one, i, j.cell, p, Path("/x"), 0.8, None),
                            fake_runner(lambda t, v=thr: v), progress=False)
        assert len(rows) <= job.max_probes() == 12 + 3 + 1


def test_the_scan_on_a_dask_cluster_gives_the_local_result():
    pytest.importorskip("dask.distributed")
    from dask.distributed import Client, LocalCluster
    spec = small_spec(scan=(("straight", (90.0, -90.0), (0.35,), ("off", "position+timing")),), check=())
    _, local = run_scan(spec, fake_runner(None, survives=islands))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as lc, \
            Client(lc) as client:
        jobs = [cap.ScanJob(c, spec) for c in spec.cells()]
        rows = cap.run_jobs(jobs, lambda j, p, i: cap.make_task(spec, i, j.cell, p, Path("/x"), 0.8, None),
                            fake_runner(None, survives=islands), client=client, progress=True)
    def key(c):
        return {k: c[k] for k in ("direction_deg", "mode", "survived_to_Ns", "first_fall_Ns", "islands_Ns")}
    assert [key(c) for c in cap.cell_results(rows)] == [key(c) for c in cap.cell_results(local)]
    assert len({r["port"] for r in rows}) == len(rows) == len(local)


def test_a_failed_run_is_repeated_once_then_the_cell_gives_up():
    spec = small_spec(scan=(("straight", (90.0,), (0.35,), ("off",)),), check=())
    fn = fake_runner(thresholds, errors={("straight", 90.0, 0.35, "off", "coarse"): 1})
    job = cap.ScanJob(spec.cells()[0], spec)
    rows = cap.run_jobs([job], lambda j, p, i: cap.make_task(spec, i, j.cell, p, Path("/x"), 0.8, None), fn,
                        progress=False)
    assert [r["fell"] for r in rows][:2] == [None, False]  # the first probe again
    assert rows[1]["impulse_Ns"] == 2.0 and job.failed == 1 and not job.gave_up
    fn2 = fake_runner(thresholds, errors={("straight", 90.0, 0.35, "off", "coarse"): 2})
    job2 = cap.ScanJob(spec.cells()[0], spec)
    rows2 = cap.run_jobs([job2], lambda j, p, i: cap.make_task(spec, i, j.cell, p, Path("/x"), 0.8, None), fn2,
                         progress=False)
    assert len(rows2) == 2 and job2.gave_up
    [c] = cap.cell_results(rows2)
    assert c["survived_to_Ns"] is None and c["first_fall_Ns"] is None and c["failed_runs"] == 2


def test_survived_to_is_below_the_smallest_fall_from_any_probes():
    rows = [{"path": "straight", "kind": "scan", "purpose": p, "direction_deg": 90.0, "phase": 0.1,
             "mode": "off", "impulse_Ns": v, "fell": f}
            for p, v, f in (("coarse", 4.0, False), ("above", 8.0, False), ("coarse", 6.0, True))]
    [c] = cap.cell_results(rows)
    assert c["survived_to_Ns"] == 4.0 and c["first_fall_Ns"] == 6.0 and not c["no_fall_seen"]
    assert c["max_survived_any_Ns"] == 8.0 and c["islands_Ns"] == "8" and c["bracket_Ns"] == 2.0
    [c] = cap.cell_results(rows[:2])
    assert c["survived_to_Ns"] == 8.0 and c["no_fall_seen"] and cap.cell_text(c) == "≥8.00"
    [c] = cap.cell_results(rows[2:])
    assert c["survived_to_Ns"] is None and cap.cell_text(c) == "<6.00"


def synthetic_cells(pt: float, off: float, circle: float, best: float, swing: str = "right") -> list[dict]:
    cells = []
    for path in ("straight", "circle"):
        for d in (90.0, -90.0):
            for ph in cap.PHASES:
                for mode, v in (("off", off), ("position", (off + pt) / 2), ("position+timing", pt)):
                    if path == "circle":
                        v = circle if mode == "position+timing" else off
                    if path == "straight" and mode == "position+timing" and d == -90.0 and ph == 0.6:
                        v = best
                    cells.append({"path": path, "direction_deg": d, "phase": ph, "mode": mode, "survived_to_Ns": v,
                                  "first_fall_Ns": v + 0.5, "no_fall_seen": False, "max_survived_any_Ns": v,
                                  "islands_Ns": "", "swing_foot": swing})
    return cells


def synthetic_checks(fails: int = 0) -> list[dict]:
    out = []
    for p in ("straight", "circle", "fast"):
        for i, (d, ph) in enumerate((d, ph) for d in cap.EIGHT for ph in cap.PHASES):
            passed = not (p == "circle" and i < fails)
            out.append({"path": p, "direction_deg": d, "phase": ph, "mode": "position+timing", "impulse_Ns": 5.0,
                        "fell": not passed, "passed": passed})
    return out


def test_targets_are_evaluated_from_the_table():
    t = {x["id"]: x for x in cap.evaluate_targets(synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0),
                                                  synthetic_checks())}
    assert all(x["met"] is True for x in t.values()), t
    assert "min 11.00 N s" in t["lateral_10"]["measured"]
    assert "best 16.00 N s (-90 right @ 0.6)" in t["stepping_side_15"]["measured"]
    assert t["check_circle"]["measured"] == "32/32 survived"
    # each target fails on its own
    t = {x["id"]: x for x in cap.evaluate_targets(synthetic_cells(pt=9.9, off=5.0, circle=8.5, best=16.0),
                                                  synthetic_checks())}
    assert t["lateral_10"]["met"] is False and t["ratio_2x"]["met"] is False and t["stepping_side_15"]["met"] is True
    t = {x["id"]: x for x in cap.evaluate_targets(synthetic_cells(pt=11.0, off=5.0, circle=7.9, best=14.9),
                                                  synthetic_checks(fails=1))}
    assert t["circle_8"]["met"] is False and t["stepping_side_15"]["met"] is False
    assert t["check_circle"]["met"] is False and "31/32 survived; falls: 0° @ 0.1" in t["check_circle"]["measured"]
    assert t["check_straight"]["met"] is True
    # the stepping side comes from the swing foot: left swing -> only +90 counts
    t = {x["id"]: x for x in cap.evaluate_targets(synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0,
                                                                  swing="left"), synthetic_checks())}
    assert t["stepping_side_15"]["met"] is False and "-90" not in t["stepping_side_15"]["measured"]
    # nothing survived without adaptation: the ratio is infinite, met
    t = {x["id"]: x for x in cap.evaluate_targets(synthetic_cells(pt=11.0, off=0.0, circle=8.5, best=16.0),
                                                  synthetic_checks())}
    assert t["ratio_2x"]["met"] is True
    # a missing cell: not measured (None), never met
    cells = [c for c in synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0) if c["path"] != "circle"]
    t = {x["id"]: x for x in cap.evaluate_targets(cells, synthetic_checks()[:10])}
    assert t["circle_8"]["met"] is None and t["check_straight"]["met"] is None


def test_summary_markdown_states_targets_and_tables():
    cells = synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0)
    checks = synthetic_checks(fails=2)
    targets = cap.evaluate_targets(cells, checks)
    info = {"date": "2026-12-15T06:00:00+00:00", "git_commit": "abc", "git_dirty": False, "fmu_sha256": "f" * 64,
            "command": "make capability", "wall_time_s": 900.0, "runs": 10, "failed_runs": 0, "workers": 2,
            "push_duration_s": 0.1, "push_link": "root_link", "push_step": 4, "double_support_share": 0.3,
            "max_impulse_Ns": 25.0, "scan_step_Ns": 2.0, "fine_step_Ns": 0.5, "above_falls": 2,
            "resolution_Ns": 0.5, "scan_cells": 48, "cells_with_islands": 1, "window_steps": 3.0, "window_s": 2.4,
            "min_steps_after_push": 3, "parameters": {}, "confirm": {"runs": 2, "survived": 1, "cells": "lateral",
                                                                       "fell": ["x"]}, "confirm_stop_s": 12.6}
    cells[0].update(max_survived_any_Ns=18.0, islands_Ns="12;18")
    md = cap.summary_markdown(info, cells, checks, targets, cap.timing_gain(cells))
    assert "| straight, ±90°, position+timing: ≥ 10 N s at every phase and side | min 11.00 N s" in md
    assert "**no**" in md and "30/32 survived" in md
    assert "| straight | −90° right | 0.6 | 5.00 | 8.00 | 16.00 | 8.00 |" in md
    assert "resolution 0.5 N s" in md and "1/2 still survive" in md and "1 of 48 cells have one" in md
    assert "every point of the 2 N s grid up to S and of the 0.5 N s grid from S to X survived" in md
    assert "| 5.00 (18.00) |" in md  # the island beside the measure


@pytest.mark.parametrize("panels", ["mode", "phase"])
def test_polar_map_renders(tmp_path, panels):
    cells = [{"path": "straight", "direction_deg": d, "phase": ph, "mode": m, "survived_to_Ns": 3.0 + i % 7,
              "first_fall_Ns": 3.5 + i % 7, "no_fall_seen": i % 11 == 0,
              "max_survived_any_Ns": 3.0 + i % 7 + (6.0 if i % 5 == 0 else 0.0)}
             for i, (d, ph, m) in enumerate((d, ph, m) for d in cap.EIGHT for ph in cap.PHASES for m in cap.MODES)]
    p = tmp_path / "polar.png"
    plots.capability_polar_modes(cells, p, title="t", subtitle="s", panels=panels, max_impulse=25.0)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 50_000
    two = [c for c in cells if abs(c["direction_deg"]) == 90.0]  # the circle's spokes
    plots.capability_polar_modes(two, tmp_path / "two.png", title="t", subtitle="s", panels=panels)
    assert (tmp_path / "two.png").stat().st_size > 30_000
    with pytest.raises(ValueError, match="no cells"):
        plots.capability_polar_modes([], p, title="t", subtitle="s")
    with pytest.raises(ValueError, match="panels must be"):
        plots.capability_polar_modes(cells, p, title="t", subtitle="s", panels="x")


def test_margin_report_and_page(tmp_path):
    ms = [{"experiment": "straight_lateral_push_adaptation", "adaptation": True, "push_force_N": 50.0,
           "experiment_fell": False, "max_survived_N": 71.9, "smallest_fall_N": 75.0, "resolution_N": 3.1,
           "no_fall_seen": False, "runs": 6, "failed_runs": 0},
          {"experiment": "straight_lateral_push_no_adaptation", "adaptation": False, "push_force_N": 50.0,
           "experiment_fell": True, "max_survived_N": None, "smallest_fall_N": 0.8, "resolution_N": 0.8,
           "no_fall_seen": False, "runs": 6, "failed_runs": 0}]
    text = experiments.margin_report(ms)
    assert "straight_lateral_push_adaptation: 71.9 N (smallest fall 75.0 N); experiment push 50 N (survived)" in text
    assert "nothing survived (fell at 0.8 N)" in text
    assert "not measured" in experiments.margin_report([])
    page = report_html.write_report(tmp_path, [], commands=["x"], margins=ms).read_text()
    assert "<h2>Margins</h2>" in page and "71.9" in page
    assert "Margins not measured" in report_html.write_report(tmp_path, [], commands=["x"]).read_text()


def test_cli_names_the_bad_argument():
    def run(*args):
        return subprocess.run([sys.executable, "-m", "orchestration", "capability", *args], capture_output=True,
                              text=True, cwd=ROOT, timeout=60)
    r = run("--modes", "off,timing")
    assert r.returncode == 2 and "argument --modes: expected one of off, position, position+timing, got 'timing'" in r.stderr
    r = run("--fine-step", "0.3")
    assert r.returncode == 2 and "--scan-step 2 must be an integer multiple of --fine-step 0.3" in r.stderr
    r = run("--above-falls", "-1")
    assert r.returncode == 2 and "argument --above-falls: must be >= 0" in r.stderr
    r = run("--paths", "moon")
    assert r.returncode == 2 and "argument --paths" in r.stderr
    r = run("--param", "adaptation.enabled=false")
    assert r.returncode == 2 and "--param adaptation.enabled: set by the adaptation mode" in r.stderr


def test_tiny_capability_run_through_dask_the_fmu_and_the_simulator(tmp_path):
    """1 scan cell x 2 coarse probes (8, 16 N s; no fine step, nothing above) + 1 check run, a 1-step window, 2 LocalCluster workers, the real FMU and
    simulator node (shipped to the workers by hash): the files, rows and targets are consistent."""
    fmu_or_skip()
    simulator()
    out = tmp_path / "cap"
    r = subprocess.run([sys.executable, "-m", "orchestration", "capability", "--out", str(out), "--paths", "straight",
                        "--directions", "-90", "--phases", "0.6", "--modes", "position+timing", "--scan-step", "8",
                        "--fine-step", "8", "--above-falls", "0", "--max-impulse", "16", "--check-paths", "straight", "--check-directions", "0",
                        "--window-steps", "1", "--push-step", "2", "--confirm", "none", "--base-port", str(E2E_PORT)],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = list(csv.DictReader(open(out / "runs.csv")))
    scan = [x for x in rows if x["kind"] == "scan"]
    assert all(x["fell"] in ("True", "False") for x in rows), rows
    assert [(x["purpose"], float(x["impulse_Ns"])) for x in scan] == \
        [("coarse", 8.0), ("coarse", 16.0)][:2 if scan[0]["fell"] == "False" else 1]  # 8 fell: no fine step
    assert len(rows) == len(scan) + 1 and {int(x["port"]) for x in rows} == {E2E_PORT + i for i in range(len(rows))}
    for x in rows:
        s = json.loads((Path(x["run_dir"]) / "summary.json").read_text())
        assert s["push"]["start_s"] == pytest.approx(float(x["push_start_s"]))
        assert s["push_force_N"] == pytest.approx(float(x["impulse_Ns"]) / 0.1)
        assert not (Path(x["run_dir"]) / "trace.csv").exists()  # not returned by default
        if x["fell"] == "False":
            assert x["end_reason"] == "push_window" and int(x["steps_after_push"]) >= 1
    [c] = list(csv.DictReader(open(out / "capability.csv")))
    ok = [float(x["impulse_Ns"]) for x in scan if x["fell"] == "False"]
    assert (float(c["survived_to_Ns"]) if c["survived_to_Ns"] else None) == (max(ok) if ok else None)
    s = json.loads((out / "summary.json").read_text())
    t = {x["id"]: x for x in s["targets"]}
    assert t["circle_8"]["met"] is None  # not measured here
    assert t["check_straight"]["met"] is None and t["check_straight"]["measured"].startswith(
        ("1/1 survived", "0/1 survived"))
    assert s["resolution_Ns"] == pytest.approx(8.0) and s["runs"] == len(rows) and math.isfinite(s["wall_time_s"])
    for f in ("capability_polar_straight.png", "capability_ablation_straight.png", "summary.md", "check.csv"):
        assert (out / f).stat().st_size > 100, f


def test_steps_after_push_and_swing_foot_from_a_trace():
    from orchestration import analysis
    from orchestration.analysis import AppliedPush

    from .conftest import synthetic_trace
    tr = synthetic_trace(adapt_at_step=None)  # steps of 1 s; stance left in [2, 3), the last step never lands
    s = analysis.summarise(tr, scenario="x", adaptation=True, push=AppliedPush("root_link", (0, 50, 0), 2.5, 0.1))
    assert s["swing_foot_at_push"] == 1 and s["steps_after_push"] == 1
    s = analysis.summarise(tr, scenario="x", adaptation=True, push=AppliedPush("root_link", (0, 50, 0), 0.5, 0.1))
    assert s["swing_foot_at_push"] == 1 and s["steps_after_push"] == 3
    s = analysis.summarise(tr, scenario="x", adaptation=True, push=AppliedPush("root_link", (0, 50, 0), 1.5, 0.1),
                           time_offset=1.0)  # trace time = simulation time + 1 s
    assert s["swing_foot_at_push"] == 1 and s["steps_after_push"] == 1
