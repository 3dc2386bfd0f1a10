"""The LIPM capture bound (orchestration.capture_bound): the closed forms against a numerical integration of the
pendulum, the periodic nominal DCM, monotonicity in the impulse, the limit case of an impulse with a fixed ZMP,
the stance side's closed form and the two-step threshold, the presets and the FMU's values; and the capability
summary and polar maps with the bound (synthetic cells and a fake runner; no simulation)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from orchestration import capability as cap
from orchestration import capture_bound as cb
from orchestration import components, plots

from .test_capability import fake_runner, small_spec, synthetic_cells, thresholds

PHASES = (0.1, 0.35, 0.6, 0.85)
PRESETS = {"controller": cb.controller_limits(), "fast": cb.fast_stepping()}


def rk4_lipm(y, yd, t0, t1, zmp, force, lim, n=20000):
    """yddot = omega^2 (y - zmp(t)) + force(t) / m by RK4 with n steps; returns (y, ydot) at t1."""
    w2 = lim.omega ** 2
    h = (t1 - t0) / n
    s = np.array([y, yd], float)

    def f(t, s):
        return np.array([s[1], w2 * (s[0] - zmp(t)) + force(t) / lim.mass])

    t = t0
    for _ in range(n):
        k1 = f(t, s)
        k2 = f(t + h / 2, s + h / 2 * k1)
        k3 = f(t + h / 2, s + h / 2 * k2)
        k4 = f(t + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return s


@pytest.mark.parametrize("t0,t1", [(0.20, 0.55), (0.30, 0.36), (0.34, 0.60), (0.10, 0.25), (0.45, 0.70)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_dcm_closed_form_with_a_push_equals_the_integrated_pendulum(t0, t1, sign):
    """xi(t1) = z' + (xi(t0) - z') e^{omega (t1 - t0)} per piece of constant force, the push on [0.3, 0.4]
    overlapping the interval wholly, partly or not at all; against RK4 of yddot = omega^2 (y - z) + F / m."""
    lim = cb.controller_limits()
    m = cb.Model(lim, t_p=0.3, sign=sign)
    impulse, z = 7.3, 0.031
    y0, yd0 = 0.02, -0.11
    xi0 = y0 + yd0 / lim.omega
    y1, yd1 = rk4_lipm(y0, yd0, t0, t1, lambda t: z,
                       lambda t: sign * impulse / lim.push_duration if 0.3 <= t < 0.4 else 0.0, lim,
                       n=int((t1 - t0) / 1e-5))
    assert float(m.evolve(xi0, t0, t1, z, impulse)) == pytest.approx(y1 + yd1 / lim.omega, abs=2e-6)
    # the same through a split: evolve is a flow (xi(t1) from xi(tm) from xi(t0))
    tm = 0.5 * (t0 + t1)
    assert float(m.evolve(m.evolve(xi0, t0, tm, z, impulse), tm, t1, z, impulse)) == \
        pytest.approx(float(m.evolve(xi0, t0, t1, z, impulse)), abs=1e-12)


def test_the_push_kick_and_the_dcm_ode():
    """An impulse I moves the DCM by I / (m omega) (d -> 0); a push of duration d by I / (m omega) (e^{omega d} - 1)
    / (omega d) at its end; xi_dot = omega (xi - z) + F / (m omega) from the closed form by finite differences."""
    lim = cb.controller_limits()
    w, mass = lim.omega, lim.mass
    m = cb.Model(lim, t_p=0.0)
    kick = float(m.evolve(0.0, 0.0, lim.push_duration, 0.0, 1.0))
    assert kick == pytest.approx((math.exp(w * lim.push_duration) - 1) / (w * lim.push_duration) / (mass * w))
    short = cb.Model(dataclasses.replace(lim, push_duration=1e-7), t_p=0.0)
    assert float(short.evolve(0.0, 0.0, 1e-7, 0.0, 1.0)) == pytest.approx(1 / (mass * w), rel=1e-6)
    f, xi, z, t, h = 20.0 / lim.push_duration, 0.04, 0.01, 0.05, 1e-7
    assert (float(m.evolve(xi, t, t + h, z, 20.0)) - xi) / h == pytest.approx(w * (xi - z) + f / (mass * w), rel=1e-5)
    assert (float(m.evolve(xi, 0.2, 0.2 + h, z, 20.0)) - xi) / h == pytest.approx(w * (xi - z), rel=1e-5)  # after it


@pytest.mark.parametrize("share", [0.3, 0.1, 0.0])
def test_the_nominal_dcm_is_continuous_periodic_mirrored_and_solves_the_lipm(share):
    lim = cb.controller_limits(values={"gait.double_support_share": share})
    m = cb.Model(lim)
    T, tds, w = lim.step_duration, lim.t_ds, lim.omega
    xi0 = m.nominal_xi0()
    assert float(m.nominal_dcm(0.0)) == pytest.approx(xi0, abs=1e-12)
    assert float(m.nominal_dcm(T)) == pytest.approx(-xi0, abs=1e-12)  # mirrored: the next step's xi(0)
    if tds > 0:
        assert float(m.nominal_dcm(tds - 1e-9)) == pytest.approx(float(m.nominal_dcm(tds + 1e-9)), abs=1e-8)
    t = np.linspace(1e-4, T - 1e-4, 801)
    t = t[np.abs(t - tds) > 1e-3]
    h = 1e-6
    dxi = (m.nominal_dcm(t + h) - m.nominal_dcm(t - h)) / (2 * h)
    assert np.allclose(dxi, w * (m.nominal_dcm(t) - m.nominal_zmp(t)), atol=1e-6)
    # and from the ODE integrated forwards from xi0 (RK4 of the pendulum started with y = xi0, ydot = 0)
    y, yd = rk4_lipm(xi0, 0.0, 0.0, T, lambda s: float(m.nominal_zmp(s)), lambda s: 0.0, lim, n=80000)
    assert y + yd / w == pytest.approx(-xi0, abs=1e-6)
    # bounded between the feet
    assert np.all(np.abs(m.nominal_dcm(np.linspace(0, T, 200))) < lim.step_width / 2)


def test_the_nominal_dcm_values():
    m = cb.Model(cb.controller_limits())
    assert m.w == pytest.approx(math.sqrt(9.81 / 0.53))
    assert m.nominal_xi0() == pytest.approx(0.01564, abs=1e-5)
    assert [round(float(m.nominal_dcm(ph * 0.8)), 4) for ph in PHASES] == [0.0432, 0.0653, 0.0521, 0.0209]


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("side", cb.SIDES)
@pytest.mark.parametrize("phase", PHASES)
def test_captured_is_monotone_in_the_impulse_and_the_bisection_finds_the_affine_maximum(preset, side, phase):
    lim = PRESETS[preset]
    m, xi_p, in_ds = cb._setup(side, phase, lim)
    for name in cb.side_strategies(side, lim):
        margin, _, _ = cb.BUILDS[name](m, xi_p, in_ds)
        a, b = margin(0.0), margin(1.0) - margin(0.0)
        assert np.all(b < 0)  # the margin falls with the impulse
        assert np.allclose(margin(13.7), a + 13.7 * b, atol=1e-12)  # affine
        caps = [bool(np.any(margin(i) >= 0)) for i in np.arange(0.0, 45.0, 0.25)]
        assert caps == sorted(caps, reverse=True), name  # captured(I) implies captured at every smaller I
        r = cb.evaluate(name, m, xi_p, in_ds)
        if r["bound_Ns"] is None:
            assert not caps[0]
            continue
        assert r["exact_Ns"] - lim.impulse_tol <= r["bound_Ns"] <= r["exact_Ns"] + 1e-12
        assert np.any(margin(r["bound_Ns"]) >= 0) and not np.any(margin(r["bound_Ns"] + lim.impulse_tol) >= 0)


def test_limit_case_an_impulse_with_a_fixed_zmp_gives_m_omega_d_exp_minus_omega_t():
    """The issue's closed form: an impulse (d -> 0) on a DCM at rest on the fixed ZMP (S's inner edge), one
    step landing T after the push; the DCM must travel an extra D (to the landing foot's outer edge, here W' +
    2 sole_offset) within T: I <= m omega D e^{-omega T}."""
    for T, width in ((0.1, 0.25), (0.2, 0.4), (0.35, 0.2)):
        lim = cb.fast_stepping(push_duration=1e-6, v_swing=1e6, min_reaction=T, w_min=width, w_max=width,
                               impulse_tol=1e-4)
        half = lim.step_width / 2
        m = cb.Model(lim, t_p=0.5, sign=-1.0)
        xi_p = m.s_sole(half)[0]  # at rest on the ZMP: no nominal motion
        r = cb.bound_from_state("swing", 0.5, xi_p, False, lim)
        d = width + 2 * lim.sole_offset
        expected = lim.mass * lim.omega * d * math.exp(-lim.omega * T)
        st = r["strategies"]["step_T"]
        assert r["strategy"] == "step_T" and st["t_land_s"] == pytest.approx(0.5 + T, abs=1e-6)
        assert st["exact_Ns"] == pytest.approx(expected, rel=1e-5)
        assert r["bound_Ns"] == pytest.approx(expected, abs=2e-4)
        assert r["strategies"]["ankle"]["bound_Ns"] == 0.0  # the ankle holds nothing more
    # the 0.1 s push instead of the impulse: the kick is (1 - e^{-omega d}) / (omega d) smaller
    lim = cb.fast_stepping(v_swing=1e6, min_reaction=0.3, w_min=0.25, w_max=0.25, impulse_tol=1e-4)
    m = cb.Model(lim, t_p=0.5, sign=-1.0)
    r = cb.bound_from_state("swing", 0.5, m.s_sole(lim.step_width / 2)[0], False, lim)
    wd = lim.omega * lim.push_duration
    assert r["strategies"]["step_T"]["exact_Ns"] == pytest.approx(
        lim.mass * lim.omega * 0.26 * math.exp(-lim.omega * 0.3) * wd / (1 - math.exp(-wd)), rel=1e-9)


@pytest.mark.parametrize("phase", PHASES)
def test_the_stance_side_bound_is_the_balance_on_the_stance_foot(phase):
    """Towards S both presets give the ankle's closed form I = m omega (S_out - xi_p) omega d / (1 - e^{-omega d})
    (two_steps stays below: its second swing is longer than two_step_swing_threshold)."""
    for lim in PRESETS.values():
        r = cb.lateral_bound("stance", phase, lim)
        s_out = lim.step_width / 2 + lim.sole_offset + lim.half_width
        wd = lim.omega * lim.push_duration
        exact = lim.mass * lim.omega * (s_out - r["xi_push_m"]) * wd / (1 - math.exp(-wd))
        assert r["strategy"] == "ankle"
        assert r["strategies"]["ankle"]["exact_Ns"] == pytest.approx(exact, rel=1e-9)
        assert r["strategies"]["two_steps"]["bound_Ns"] < r["bound_Ns"]
        assert r["all_below_captured"] is True
        assert lim.swing_min > cb.two_step_swing_threshold(lim)


def test_two_steps_beats_the_ankle_only_below_the_swing_threshold():
    base = cb.fast_stepping(ds_min=0.0, min_reaction=0.1)
    thr = cb.two_step_swing_threshold(base)
    assert thr == pytest.approx(0.0254, abs=2e-4)  # shipped geometry, v_swing 1 m/s
    assert cb.two_step_swing_threshold(dataclasses.replace(base, sole_offset=0.0)) == pytest.approx(0.0326, abs=2e-4)
    for phase in (0.35, 0.6):
        fast = cb.lateral_bound("stance", phase, dataclasses.replace(base, swing_min=max(0.0, thr - 0.02)))
        slow = cb.lateral_bound("stance", phase, dataclasses.replace(base, swing_min=thr + 0.01))
        assert fast["strategy"] == "two_steps" and fast["bound_Ns"] > fast["strategies"]["ankle"]["bound_Ns"] + 0.1
        assert slow["strategy"] == "ankle"
    assert cb.two_step_swing_threshold(dataclasses.replace(base, w_min=0.3)) == 0.0  # v / (omega a) <= 1


def test_bound_table_ordering_and_values():
    """fast >= controller >= 0 everywhere (the fast preset's stepping limits contain the controller's; the same
    absolute time horizon), the table of record (impulse_tol 0.01 N s: to 0.02 here)."""
    table = cb.bound_table(PHASES, PRESETS)
    for r in table:
        assert r["fast_Ns"] >= r["controller_Ns"] - 1e-9 >= 0.0, r
    got = {(r["side"], r["phase"]): (r["controller_Ns"], r["fast_Ns"]) for r in table}
    expect = {("stance", 0.1): (11.86, 11.86), ("stance", 0.35): (7.99, 7.99), ("stance", 0.6): (10.30, 10.30),
              ("stance", 0.85): (15.77, 15.77), ("swing", 0.1): (26.98, 26.98), ("swing", 0.35): (15.69, 32.45),
              ("swing", 0.6): (27.20, 30.13), ("swing", 0.85): (24.67, 24.67)}
    for k, (c, f) in expect.items():
        assert got[k][0] == pytest.approx(c, abs=0.02) and got[k][1] == pytest.approx(f, abs=0.02), k
    # the controller's swing-side landings are held at the nominal touch-down minus the tolerance
    r = cb.lateral_bound("swing", 0.35, PRESETS["controller"])
    assert r["best"]["t_land_s"] == pytest.approx(0.8 - 0.12) and r["best"]["width_m"] == pytest.approx(0.40)
    r = cb.lateral_bound("swing", 0.35, PRESETS["fast"])
    assert r["best"]["t_land_s"] == pytest.approx(0.28 + 0.1)  # min_reaction after the push
    # with the brief's centred soles (sole_offset 0) the stance side is 7.12 N s at phase 0.35
    assert cb.lateral_bound("stance", 0.35, cb.controller_limits(sole_offset=0.0))["bound_Ns"] == \
        pytest.approx(7.12, abs=0.02)


def test_ankle_in_single_support_may_need_a_push_to_capture():
    r = cb.lateral_bound("stance", 0.85, PRESETS["controller"])
    a = r["strategies"]["ankle"]
    assert a["captured_from_Ns"] > 0  # the nominal DCM lies beside S, heading for T's landing
    assert r["strategies"]["two_steps"]["bound_Ns"] >= a["captured_from_Ns"] and r["all_below_captured"]
    assert cb.lateral_bound("swing", 0.85, PRESETS["controller"])["strategies"]["ankle"]["bound_Ns"] is None


def test_presets_fmu_values_and_validation():
    c, f = PRESETS["controller"], PRESETS["fast"]
    assert (c.mass, c.com_height, c.step_width, c.step_duration, c.double_support_share) == (33.06, 0.53, 0.15, 0.8, 0.3)
    assert c.half_width == pytest.approx(0.031) and c.swing_min == pytest.approx(0.44) and c.ds_min == 0.1
    assert c.nominal_advance == 0.12 and c.v_swing == 1.0 and c.min_reaction == 0.1 and (c.w_min, c.w_max) == (0.13, 0.40)
    assert (f.swing_min, f.ds_min, f.nominal_advance) == (0.25, 0.05, None)
    assert list(c.widths()[[0, -1]]) == pytest.approx([0.13, 0.40]) and len(c.widths()) == 28

    class V:
        def __init__(self, start):
            self.start = start

    variables = {"gait.step_duration": V("1.0"), "adaptation.timing_tolerance": V("0.2"), "gait.step_width": V(0.2),
                 "other": V(1.0)}
    vals = cb.fmu_values(variables=variables)
    assert vals == {"gait.step_duration": 1.0, "adaptation.timing_tolerance": 0.2, "gait.step_width": 0.2}
    lim = cb.controller_limits(vals)
    assert lim.swing_min == pytest.approx(1.0 * 0.7 - 0.2) and lim.nominal_advance == 0.2 and lim.step_width == 0.2
    with pytest.raises(ValueError, match="w_min"):
        cb.StepLimits(w_min=0.5)
    with pytest.raises(ValueError, match="push_duration must be > 0"):
        cb.StepLimits(push_duration=0.0)
    with pytest.raises(ValueError, match="side must be one of"):
        cb.lateral_bound("left", 0.3)
    with pytest.raises(ValueError, match="phase must be in"):
        cb.lateral_bound("stance", 1.0)
    assert cb.side_of(90.0, "right") == "stance" and cb.side_of(90.0, "left") == "swing"
    assert cb.side_of(-90.0, "right") == "swing" and cb.side_of(270.0, "left") == "stance"
    assert cb.side_of(0.0, "left") is None and cb.side_of(90.0, None) is None


def test_the_shipped_fmu_carries_most_of_the_parameters():
    from .conftest import fmu_or_skip
    vals = cb.fmu_values(fmu_or_skip())
    # posture.com_height and wbc.cop_margin are compiled into the controller, not FMU parameters (shipped FMU)
    assert set(cb.FMU_PARAMETERS) - {"posture.com_height", "wbc.cop_margin"} <= set(vals) <= set(cb.FMU_PARAMETERS)
    for k, v in vals.items():
        assert v == pytest.approx(cb.DEFAULT_VALUES[k]), k  # the defaults here are the shipped ones


def bound_limits():
    return cap.bound_limits(small_spec(), {})


def test_summary_and_polar_maps_carry_the_bound(tmp_path):
    cells = synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0)
    limits = bound_limits()
    rows = cap.capture_bounds(cells, limits)
    assert len(rows) == 16  # straight and circle, +-90 deg, 4 phases, position+timing only
    by = {(r["path"], r["direction_deg"], r["phase"]): r for r in rows}
    r = by[("straight", 90.0, 0.35)]  # right foot swings: +90 deg is towards the stance (left) foot
    assert r["side"] == "stance" and r["bound_controller_Ns"] == pytest.approx(7.99, abs=0.02)
    assert r["ratio_to_controller_bound"] == pytest.approx(11.0 / r["bound_controller_Ns"])
    assert by[("straight", -90.0, 0.35)]["side"] == "swing"
    assert by[("circle", -90.0, 0.6)]["bound_fast_Ns"] == by[("straight", -90.0, 0.6)]["bound_fast_Ns"]
    c = next(c for c in cells if c["path"] == "straight" and c["direction_deg"] == 90.0 and c["phase"] == 0.35
             and c["mode"] == "position+timing")
    assert c["push_side"] == "stance" and c["capture_bound_controller_Ns"] == r["bound_controller_Ns"]
    assert "capture_bound_controller_Ns" not in next(c for c in cells if c["mode"] == "off")
    # a left swing foot swaps the sides
    left = cap.capture_bounds(synthetic_cells(pt=11.0, off=5.0, circle=8.5, best=16.0, swing="left"), limits)
    assert next(x for x in left if x["direction_deg"] == 90.0)["side"] == "swing"
    info = {"date": "2026-12-15T06:00:00+00:00", "git_commit": "abc", "git_dirty": False, "fmu_sha256": "f" * 64,
            "command": "make capability", "wall_time_s": 900.0, "runs": 10, "failed_runs": 0, "workers": 2,
            "push_duration_s": 0.1, "push_link": "root_link", "push_step": 4, "double_support_share": 0.3,
            "max_impulse_Ns": 25.0, "scan_step_Ns": 2.0, "fine_step_Ns": 0.5, "above_falls": 2,
            "resolution_Ns": 0.5, "scan_cells": 48, "cells_with_islands": 0, "window_steps": 3.0, "window_s": 2.4,
            "min_steps_after_push": 3, "parameters": {}, "confirm": None, "confirm_stop_s": 12.6,
            "capture_bound": cap.capture_bound_info(limits, rows)}
    md = cap.summary_markdown(info, cells, [], [], cap.timing_gain(cells))
    assert "## Lateral pushes: survived to X against the LIPM capture bound (position+timing)" in md
    assert f"| straight | +90° left | stance | 0.35 | 11.00 | {r['bound_controller_Ns']:.2f} (ankle) | " in md
    assert "swing ≥ 0.44 s, first landing ≥ nominal − 0.12 s" in md and "swing ≥ 0.25 s" in md
    json.dumps(cap._clean(info))  # JSON-safe (nominal_advance None, the fast preset)
    assert "LIPM capture bound" not in cap.summary_markdown({**info, "capture_bound": None}, cells, [], [], [])
    for panels in ("mode", "phase"):
        for path, n in (("straight", 50_000), ("circle", 30_000)):
            p = tmp_path / f"{path}_{panels}.png"
            cs = [c for c in cells if c["path"] == path]
            plots.capability_polar_modes(cs, p, title="t", subtitle="s", panels=panels, max_impulse=25.0,
                                         bounds=cap.polar_bounds(rows, path))
            assert p.stat().st_size > n
    assert cap.polar_bounds(rows, "straight")[(90.0, 0.35)] == r["bound_controller_Ns"]


def test_run_capability_writes_the_bound_with_a_fake_runner(tmp_path):
    """run_capability end to end with a stand-in for the runs (orchestration.tests.test_capability's fake
    runner): summary.json and summary.md carry the bound, the polar maps are drawn with it."""
    try:
        components.check_all(build=False, lcm_log=False)
    except components.MissingComponent as e:
        pytest.skip(f"needs the FMU and the simulator node: {e}")
    spec = small_spec(scan=(("straight", (90.0, -90.0), (0.35,), ("position+timing",)),), check=(),
                      confirm="none")
    info = cap.run_capability(spec, tmp_path, client=None, progress=False, fn=fake_runner(thresholds))
    s = json.loads((tmp_path / "summary.json").read_text())
    rows = s["capture_bound"]["cells"]
    assert {(r["direction_deg"], r["side"]) for r in rows} == {(90.0, "stance"), (-90.0, "swing")}
    stance = next(r for r in rows if r["side"] == "stance")
    assert stance["bound_controller_Ns"] == pytest.approx(7.99, abs=0.02)
    assert stance["ratio_to_controller_bound"] == pytest.approx(9.5 / stance["bound_controller_Ns"])
    assert s["capture_bound"]["limits"]["straight"]["fast"]["nominal_advance"] is None
    cell = next(c for c in s["cells"] if c["direction_deg"] == 90.0)
    assert cell["capture_bound_controller_Ns"] == stance["bound_controller_Ns"] and cell["push_side"] == "stance"
    assert "against the LIPM capture bound" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "capability_polar_straight.png").stat().st_size > 30_000 and info["figures"]
