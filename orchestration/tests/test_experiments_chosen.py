"""The pushes chosen from the margins (orchestration.experiments): the choice from margin rows, the scenarios,
the verdicts, report.txt and report.html, and run_chosen's wiring with the runs replaced by a known fall
threshold per adaptation setting (no simulation)."""

import json

import pytest

from orchestration import experiments, report_html
from orchestration.scenario import Push

PAPER = experiments.paper_scenarios(Push(force=50.0, duration=0.1, direction_deg=90.0, step=4, phase=0.5))


def margin(name, adaptation, survived, fall):
    return {"experiment": name, "adaptation": adaptation, "push_force_N": 50.0, "experiment_fell": False,
            "max_survived_N": survived, "smallest_fall_N": fall, "resolution_N": 3.1, "no_fall_seen": fall is None,
            "runs": 6, "failed_runs": 0}


MS = [margin("straight_lateral_push_adaptation", True, 81.2, 84.4),
      margin("straight_lateral_push_no_adaptation", False, 62.5, 65.6),
      margin("circle_push_adaptation", True, 60.0, 63.1),
      margin("circle_push_no_adaptation", False, 62.5, 65.6)]


def test_the_choice_lies_between_the_margins_or_says_why_not():
    got = {c["path"]: c for c in experiments.chosen_pushes(MS)}
    assert got["straight_lateral_push"]["force_N"] == pytest.approx(0.5 * (65.6 + 81.2), abs=0.05)
    assert got["circle_push"]["force_N"] is None and "no push between them" in got["circle_push"]["reason"]
    # CSV-style strings (margin.csv) give the same
    csv_rows = [{k: ("" if v is None else str(v)) for k, v in m.items()} for m in MS]
    assert experiments.chosen_pushes(csv_rows)[0]["force_N"] == got["straight_lateral_push"]["force_N"]
    none_fell = [margin("a_adaptation", True, 90.0, None), margin("a_no_adaptation", False, 150.0, None)]
    assert "saw no fall" in experiments.chosen_pushes(none_fell)[0]["reason"]
    nothing = [margin("a_adaptation", True, None, 1.0), margin("a_no_adaptation", False, None, 1.0)]
    assert "survived nothing" in experiments.chosen_pushes(nothing)[0]["reason"]


def test_chosen_scenarios_keep_the_push_but_its_force():
    choices = experiments.chosen_pushes(MS)
    scs = experiments.chosen_scenarios(PAPER, choices)
    assert [s.name for s in scs] == ["straight_lateral_push_chosen_adaptation", "straight_lateral_push_chosen_no_adaptation"]
    for s, p in zip(scs, PAPER[:2], strict=True):
        assert s.push.force == choices[0]["force_N"] and s.push.direction_deg == p.push.direction_deg
        assert (s.push.step, s.push.phase, s.push.duration, s.adaptation, s.gait) == \
            (p.push.step, p.push.phase, p.push.duration, p.adaptation, p.gait)


@pytest.mark.parametrize("on,off,expect", [(False, True, "separates"), (False, False, "does NOT separate: both survive"),
                                           (True, True, "does NOT separate: both fall"),
                                           (True, False, "with adaptation the robot falls")])
def test_separation_never_claims_what_did_not_happen(on, off, expect):
    assert expect in experiments.separation({"fell": on}, {"fell": off})
    assert experiments.separation(None, {"fell": off}).startswith("no verdict")


def test_report_says_when_the_nominal_controller_survives_the_paper_push():
    rows = [{"scenario": "circle_push_adaptation", "adaptation": True, "fell": False, "push_force_N": 50.0},
            {"scenario": "circle_push_no_adaptation", "adaptation": False, "fell": False, "push_force_N": 50.0}]
    assert "at 50 N the nominal controller (no adaptation) survives too" in experiments.report(rows)
    rows[1]["fell"], rows[1]["fall_time_s"] = True, 6.0
    text = experiments.report(rows)
    assert "survives too" not in text and "at 50 N the nominal controller (no adaptation) falls" in text


def test_run_chosen_runs_both_settings_and_reports(tmp_path, monkeypatch):
    """run_chosen with run_scenario replaced: a run falls above 70 N without adaptation, above 80 N with."""
    limit = {True: 80.0, False: 70.0}
    ports = []

    def fake_run(sc, run_dir, port, **kw):
        ports.append(port)
        fell = sc.push.force > limit[sc.adaptation]
        s = {"scenario": sc.name, "adaptation": sc.adaptation, "fell": fell, "fall_time_s": 5.1 if fell else None,
             "push_force_N": sc.push.force, "push_duration_s": sc.push.duration, "push": {"start_s": 3.0}}
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "summary.json").write_text(json.dumps(s))
        return s

    monkeypatch.setattr(experiments, "run_scenario", fake_run)
    ms = [margin("straight_lateral_push_adaptation", True, 78.0, 81.0),
          margin("straight_lateral_push_no_adaptation", False, 68.0, 71.0),
          margin("circle_push_adaptation", True, 60.0, 63.1), margin("circle_push_no_adaptation", False, 80.0, 83.0)]
    choices, rows, text = experiments.run_chosen(PAPER, ms, tmp_path, base_port=7824, log=lambda s: None)
    assert [r["scenario"] for r in rows] == ["straight_lateral_push_chosen_adaptation",
                                             "straight_lateral_push_chosen_no_adaptation"]
    assert ports == [7824, 7825]
    assert "straight_lateral_push: 74.5 N chosen from the margins" in text
    assert "no adaptation: smallest fall 71.0 N" in text and "separates" in text
    assert "circle_push: no push chosen" in text
    d = tmp_path / experiments.CHOSEN_DIR
    assert json.loads((d / "chosen.json").read_text())["runs"] == [r["scenario"] for r in rows]
    page = report_html.write_report(tmp_path, [], commands=["x"]).read_text()
    assert "<h2>Pushes chosen from the margins</h2>" in page and "<b>74.5</b>" in page and "separates" in page
    assert page.count("<div class='run'>") == 2
    assert (d / "report.txt").read_text().startswith("Pushes chosen from the margins")
    # the page says when the nominal controller survives the experiment's push (here: a 50 N run without it)
    paper = tmp_path / "straight_lateral_push_no_adaptation"
    fake_run(PAPER[1], paper, 7801)
    page = report_html.write_report(tmp_path, [paper], commands=["x"]).read_text()
    assert "At 50 N the nominal controller (no adaptation) survives too</b> (straight_lateral_push_no_adaptation)" in page
    assert "survives too" not in report_html.write_report(tmp_path, [], commands=["x"]).read_text()
    # the chosen runs sit in a subfolder: the comparison script's top-level listing does not see them
    assert not any((p / "summary.json").is_file() for p in tmp_path.iterdir() if p.name != paper.name)
    (tmp_path / "empty").mkdir()
    assert "No pushes chosen" in report_html.write_report(tmp_path / "empty", [], commands=["x"]).read_text()


def test_the_chosen_push_that_does_not_separate_is_reported_plainly(tmp_path, monkeypatch):
    def fake_run(sc, run_dir, port, **kw):
        s = {"scenario": sc.name, "adaptation": sc.adaptation, "fell": False, "push_force_N": sc.push.force,
             "push_duration_s": 0.1, "push": {"start_s": 3.0}}
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "summary.json").write_text(json.dumps(s))
        return s

    monkeypatch.setattr(experiments, "run_scenario", fake_run)
    _, _, text = experiments.run_chosen(PAPER, MS[:2], tmp_path, base_port=7824, log=lambda s: None)
    assert "does NOT separate: both survive" in text and "separates:" not in text
