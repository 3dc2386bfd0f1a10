"""An optimistic LIPM capture bound for a lateral push: the largest pelvis impulse I [N s] (a push of constant
force I / d for d = ``push_duration``) that *any* stepping strategy within stated stepping limits can capture,
per push side and gait phase, beside what ``make capability`` measures (orchestration.capability).

**Optimistic within the LIPM, not a bound on the robot.** Lateral (y) linear inverted pendulum only: point
mass at constant height, instantaneous weight transfer, the ZMP anywhere within the soles in contact at any
instant, the swing foot limited only by a mean speed and a minimum duration, no sagittal coupling, no friction
or joint limits other than the step widths. Left out, and able to help a real robot beyond the bound: angular
momentum (hip and arm strategies), foot rotation on a sole edge, a CoM height change. A push on the pelvis
changes the CoM velocity by I / m like one on the CoM. The bound says how far the LIPM with these stepping
limits gets; a measured value above it means the robot uses something the LIPM does not have.

Model (the formulas are checked in orchestration/tests/test_capture_bound.py as stated there):

* omega = sqrt(g / z_c); DCM xi = y + ydot / omega. With ZMP z and an external lateral force F on the CoM,
  yddot = omega^2 (y - z) + F / m, hence xi_dot = omega (xi - z) + F / (m omega) = omega (xi - z'),
  z' = z - F / (m omega^2). For constant z and F on [t0, t1]: xi(t1) = z' + (xi(t0) - z') e^{omega (t1 - t0)}.
  The push is F = +-I / d on [t_p, t_p + d], zero otherwise; :meth:`Model.evolve` splits every constant-ZMP
  interval at t_p and t_p + d. For a fixed ZMP schedule xi at any time after t_p is affine in I with a slope
  of the push's sign: for a fixed strategy, "captured" is monotone in I and the largest captured impulse of a
  grid point is -A / B for its margin A + B I (:func:`per_point_bound`; the bisection agrees to its tolerance).
  Against an impulse at t_p (d -> 0) the finite push's DCM kick is (1 - e^{-omega d}) / (omega d) times
  smaller (0.81 at 0.1 s).
* Gait (one step; time t from the leading foot's touch-down): double support (DS) on [0, T_ds], T_ds =
  ``double_support_share`` x ``step_duration``, ZMP linear from the trailing foot T (y = -W/2) to the leading
  foot S (y = +W/2); single support (SS) on S on [T_ds, T_step], ZMP at +W/2, T swings. The next step is the
  mirror image. The nominal DCM is the periodic LIPM solution: for z(t) = z0 + s t,
  xi(t) = z(t) + s / omega + (xi0 - z0 - s / omega) e^{omega t}, with xi(T_step) = -xi(0) (the next step's ZMP
  is -z(t - T_step), so its DCM is -xi(t - T_step); continuity at T_step); the only bounded solution
  (:meth:`Model.nominal_dcm`). The shipped planner's DS ZMP is a cubic Hermite (controller/trajectory/src/
  dcm.rs; laterally a smoothstep, the single supports' lateral ZMP being constant): with it this DCM moves by
  2.2 mm at phase 0.1 and < 1 mm at 0.35, 0.6, 0.85 (1 mm ~ 0.18 N s of bound).
* A push at gait phase phi starts at t_p = phi x T_step from xi_p = nominal xi(t_p). Side "stance": towards S
  (+y); "swing": towards T (-y). ZMP region of a sole at lateral position y: half width h about y + o for S
  and y - o for T, o = ``sole_offset`` (outward; 5 mm in the URDF). Below, S_out / S_in and T_out / T_in are
  the outer / inner edges (S_out = W/2 + o + h, T_out = -W/2 - o - h, ...).

Strategies (:func:`lateral_bound` takes the best; each over a grid of its free times, ``time_step`` 5 ms, up to
``time_horizon`` after the push, and widths, ``width_step`` 1 cm; the ZMP at the edge that opposes the push
best, optimal for the pushed-side condition since xi(t1) decreases with the ZMP at every earlier instant):

* ``ankle`` (0 steps): ZMP at the pushed-side edge of the support (DS: the hull [T_out, S_out]; SS: S's
  [S_in, S_out]) during the push; captured iff xi at the end of the push lies within the support (the ZMP then
  holds it; T may land anywhere later). Both sides are checked: in SS the nominal DCM may already lie beside S
  (heading for T's landing), then only pushes from ``captured_from_Ns`` on are captured without a step.
* ``step_T`` (push towards T, one step of T): SS: T is in the air, lands at t_land >= t_p + max(min_reaction,
  |dy| / v_swing) at y_T' = W/2 - W', W' in [w_min, w_max], dy = y_T' + W/2. DS: T is on the ground with the
  ZMP at T_out until T lifts at t_lift >= t_p, T lands at t_lift + swing_min + |dy| / v_swing. While T is in
  the air the ZMP is at S_in. Captured iff xi(t_land) >= T's outer edge at y_T'.
* ``two_steps`` (push towards S): T lands inward first at y_T' = W/2 - W1 (SS: t1 >= t_p + max(min_reaction,
  |dy1| / v_swing); DS: T lifts at t_p, t1 >= t_p + swing_min + |dy1| / v_swing), then a DS of t_ds >= ds_min,
  the ZMP at S_out from the push start until S lifts at t2 = t1 + t_ds; while S is in the air the ZMP is at
  T's inner edge at y_T'; S lands at t3 = t2 + swing_min + |dy2| / v_swing at y_S' = y_T' + W2 (dy2 = y_S' -
  W/2). Captured iff xi(t3) <= S's outer edge at y_S'. The ZMP depends on t1 and t_ds only through t2, so the
  grid runs over t2 = t1_min + ds_min + k dt (exact; reported with t1 at its earliest).
* With ``nominal_advance`` set (the controller), the first landing is also no sooner than the nominal
  touch-down T_step minus it. No latest landing time is imposed: at the bound an earlier landing is never
  worse (the DCM runs away from the ZMP), and an ankle capture stays captured whenever T lands.

Towards S, ``two_steps`` cannot beat ``ankle`` unless the second swing is very short: at the ankle's bound xi
sits on S_out when S lifts, and S's landing then captures iff (W1 + 2o) e^{omega (swing_min + |W2 - W1| /
v_swing)} <= W2 + 2o, possible for some W2 only when swing_min is below :func:`two_step_swing_threshold`
(25 ms with the shipped geometry). The stance-side bound is therefore the balance on S alone, the same for
both presets. Its closed form (SS, ZMP at S_out): I <= m omega (S_out - xi_p) omega d / (1 - e^{-omega d}).

Only the pushed-side condition is checked for the stepping strategies: at the bound xi reaches the pushed-side
edge, inside the other one by the support's width; ``all_below_captured`` says whether the strategies'
impulse ranges leave no gap below the bound. Not in :func:`lateral_bound`: stepping S first in DS for a
stance-side push (the controller never swaps the step order; :func:`s_first_bound`); one inward step of T for
a stance-side push only when T may cross past S (``step_T_in``, w_min < -2 sole_offset; otherwise it is the
ZMP of ``ankle``, checked later).

A landing before the push ends (possible only with min_reaction < push_duration) holds the new support's
pushed-side edge until the push end and is checked there. With ``swing_accel`` the lateral swing is
bang-bang (:meth:`StepLimits.travel`) instead of the mean speed. With ``bisect`` False the bound is the grid's
exact affine maximum instead of the bisection.

Presets (controller choices): :func:`controller_limits` (what the shipped controller's step adaptation allows)
and :func:`fast_stepping` (faster recovery steps); :func:`fmu_values` reads the parameters the FMU carries.

The robot's limits: :class:`RobotLimits` (:func:`robot_limits`: the URDF by forward kinematics at the shipped
crouched posture, orchestration.urdf_model, and the robot description's soles); :func:`physical_limits`: the
stepping limits they allow (the full sole, crossing down to the hip-roll adduction limit, the widest spread of
straight legs, the lateral swing at the hip-roll torque and velocity limits on the leg's inertia, no reaction
delay, no shortest swing or double support, no nominal-time floor); :func:`physical_bound`: the LIPM bound
within them plus an upper-body roll (:func:`flywheel_impulse`) over the push point's factor
(:func:`push_point_factor`: the pelvis push acts above the CoM). docs/capture-bound.md has the figures and the
sources. ``python -m orchestration.capture_bound`` prints the tables.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

SIDES = ("stance", "swing")
STRATEGIES = ("ankle", "step_T", "two_steps", "step_T_in")  # lateral_bound's (side_strategies)

# the FMU parameters the bound reads (fmu_values). Not in the shipped FMU (compiled into the controller):
# posture.com_height (0.53 m), wbc.cop_margin (0.005 m).
FMU_PARAMETERS = ("gait.step_width", "gait.step_duration", "gait.double_support_share", "posture.com_height",
                  "wbc.cop_margin", "adaptation.min_double_support", "adaptation.timing_tolerance",
                  "adaptation.max_swing_speed", "adaptation.min_remaining_time")
DEFAULT_VALUES: dict[str, float] = {
    "gait.step_width": 0.15,                 # [m]
    "gait.step_duration": 0.8,               # [s]
    "gait.double_support_share": 0.3,        # [1]
    "posture.com_height": 0.53,              # [m] also the LIPM height (controller/parameters)
    "wbc.cop_margin": 0.005,                 # [m] margin inside the sole rectangle
    "adaptation.min_double_support": 0.1,    # [s]
    "adaptation.timing_tolerance": 0.12,     # [s]
    "adaptation.max_swing_speed": 1.0,       # [m/s] mean swing-foot speed
    "adaptation.min_remaining_time": 0.1,    # [s]
}
MASS = 33.06        # [kg] iCubGazeboV2_5 URDF total mass (robot_description test; sum of <mass> 33.0617)
SOLE_WIDTH = 0.072  # [m] lateral size of the URDF sole collision box (robot_description/README.md)


@dataclasses.dataclass(frozen=True)
class StepLimits:
    """The LIPM and the stepping limits of the bound. Units: kg, m, s, N s. Defaults: the shipped controller
    (:func:`controller_limits`); the source of each in its comment."""

    mass: float = MASS                 # [kg] iCubGazeboV2_5 URDF total mass
    gravity: float = 9.81              # [m/s^2]
    com_height: float = 0.53           # [m] z_c, `posture.com_height` (also the planner's LIPM height)
    step_width: float = 0.15           # [m] W, lateral distance between the feet, `gait.step_width`
    step_duration: float = 0.8         # [s] T_step, `gait.step_duration`
    double_support_share: float = 0.3  # [1] T_ds / T_step, `gait.double_support_share`
    push_duration: float = 0.1         # [s] d, the capability map's push
    half_width: float = 0.031          # [m] h, lateral half width of a sole's ZMP region: the 0.072 m sole
                                       # box / 2 minus `wbc.cop_margin` 0.005 (the controller's CoP limit)
    sole_offset: float = 0.005         # [m] the region's centre lies this far outward (away from the other
                                       # foot) of the foot's lateral position: the URDF sole box centre is
                                       # 5 mm outward of the sole frame (robot_description; left sole
                                       # y in [-0.031, 0.041] m). 0: a sole centred on the foot position
    w_min: float = 0.13                # [m] smallest lateral distance between the feet (footstep planner's
                                       # min_step_width; the adaptation's region_inward 0.01 m gives 0.14)
    w_max: float = 0.40                # [m] largest lateral distance between the feet: leg reach
                                       # (controller/trajectory/src/adaptation.rs module doc; 0.15 + the
                                       # 0.25 m `adaptation.region_outward`)
    v_swing: float = 1.0               # [m/s] mean lateral swing-foot speed, `adaptation.max_swing_speed`;
                                       # with swing_accel set: the peak speed
    swing_accel: float | None = None   # [m/s^2] peak lateral swing-foot acceleration: the lateral travel is
                                       # bang-bang (accelerate, cruise at v_swing, decelerate; :meth:`travel`);
                                       # None: travel at the mean speed v_swing
    min_reaction: float = 0.1          # [s] no touch-down sooner than this after the push starts,
                                       # `adaptation.min_remaining_time`
    swing_min: float = 0.44            # [s] shortest swing from lift-off: T_step (1 - share) - 0.12 s
                                       # `adaptation.timing_tolerance` (controller); 0.25 (fast_stepping)
    ds_min: float = 0.1                # [s] shortest double support between two recovery steps,
                                       # `adaptation.min_double_support`
    nominal_advance: float | None = 0.12  # [s] the first landing no sooner than the nominal touch-down
                                          # minus this (`adaptation.timing_tolerance`); None: no such bound
    time_step: float = 0.005           # [s] grid of the free times
    width_step: float = 0.01           # [m] grid of the free widths
    time_horizon: float = 1.0          # [s] each free time ranges from its earliest to (at least) this long
                                       # after the push start: the same absolute end for every preset
    impulse_tol: float = 0.01          # [N s] bisection tolerance
    impulse_max: float = 500.0         # [N s] the search stops here (reported as reached)
    bisect: bool = True                # bound_Ns by bisection (to impulse_tol); False: the grid's exact affine
                                       # maximum (faster: two margin evaluations)
    name: str = "controller limits"

    def __post_init__(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(f"StepLimits: {msg}")
        for f in ("mass", "gravity", "com_height", "step_width", "step_duration", "push_duration", "half_width",
                  "w_max", "v_swing", "time_step", "width_step", "impulse_tol", "impulse_max"):
            v = getattr(self, f)
            need(math.isfinite(v) and v > 0, f"{f} must be > 0, got {v}")
        for f in ("min_reaction", "swing_min", "ds_min", "time_horizon"):
            v = getattr(self, f)
            need(math.isfinite(v) and v >= 0, f"{f} must be >= 0, got {v}")
        need(0.0 <= self.double_support_share < 1.0, f"double_support_share must be in [0, 1), got "
             f"{self.double_support_share}")
        need(math.isfinite(self.w_min) and self.w_min <= self.w_max, f"w_min {self.w_min} > w_max {self.w_max}")
        need(self.swing_accel is None or (math.isfinite(self.swing_accel) and self.swing_accel > 0),
             f"swing_accel must be > 0 or None, got {self.swing_accel}")
        need(math.isfinite(self.sole_offset) and abs(self.sole_offset) < self.half_width,
             f"|sole_offset| must be < half_width, got {self.sole_offset}")
        need(self.half_width - self.sole_offset < self.step_width / 2,
             "the soles' ZMP regions overlap at the nominal width (half_width - sole_offset >= step_width / 2)")
        need(self.nominal_advance is None or math.isfinite(self.nominal_advance),
             f"nominal_advance must be finite or None, got {self.nominal_advance}")

    @property
    def omega(self) -> float:
        """[1/s] sqrt(g / z_c)."""
        return math.sqrt(self.gravity / self.com_height)

    def travel(self, dy: Any) -> Any:
        """[s] the swing foot's time for a lateral travel |dy| [m] from rest to rest: |dy| / v_swing, or with
        swing_accel a: 2 sqrt(|dy| / a) below |dy| = v^2 / a, else |dy| / v + v / a (bang-bang, speed <= v)."""
        d = np.abs(np.asarray(dy, float))
        if self.swing_accel is None:
            return d / self.v_swing
        a, v = self.swing_accel, self.v_swing
        return np.where(d <= v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)

    @property
    def t_ds(self) -> float:
        """[s] nominal double support."""
        return self.double_support_share * self.step_duration

    def widths(self) -> np.ndarray:
        """[m] the width grid w_min, w_min + width_step, ..., w_max (w_max included)."""
        n = int(math.floor((self.w_max - self.w_min) / self.width_step + 1e-9))
        w = self.w_min + self.width_step * np.arange(n + 1)
        return w if w[-1] >= self.w_max - 1e-12 else np.append(w, self.w_max)

    def offsets(self, earliest: float, t_p: float) -> np.ndarray:
        """[s] 0, time_step, ...: a free time above its `earliest` value [s] (the smallest over the grid), up to
        at least `t_p` + time_horizon."""
        n = max(0, int(math.ceil((t_p + self.time_horizon - earliest) / self.time_step - 1e-9)))
        return self.time_step * np.arange(n + 1)


def _values(values: Mapping[str, Any] | None) -> dict[str, float]:
    out = dict(DEFAULT_VALUES)
    for k, v in (values or {}).items():
        if k in out and v is not None:
            out[k] = float(v)
    return out


def _base(v: dict[str, float]) -> dict[str, Any]:
    return {"com_height": v["posture.com_height"], "step_width": v["gait.step_width"],
            "step_duration": v["gait.step_duration"], "double_support_share": v["gait.double_support_share"],
            "half_width": SOLE_WIDTH / 2 - v["wbc.cop_margin"], "v_swing": v["adaptation.max_swing_speed"],
            "min_reaction": v["adaptation.min_remaining_time"]}


def controller_limits(values: Mapping[str, Any] | None = None, **overrides: Any) -> StepLimits:
    """What the shipped controller allows. `values`: FMU parameter values (:data:`FMU_PARAMETERS`, e.g. from
    :func:`fmu_values`; missing ones: :data:`DEFAULT_VALUES`). ds_min = `adaptation.min_double_support`;
    swing_min = a full single support T_step (1 - share) minus `adaptation.timing_tolerance` (0.56 - 0.12 =
    0.44 s); the first landing no sooner than the nominal touch-down minus the tolerance. `overrides`: any
    :class:`StepLimits` field."""
    v = _values(values)
    tol = v["adaptation.timing_tolerance"]
    kw = {**_base(v), "swing_min": max(0.0, v["gait.step_duration"] * (1 - v["gait.double_support_share"]) - tol),
          "ds_min": v["adaptation.min_double_support"], "nominal_advance": tol, "name": "controller limits"}
    return StepLimits(**{**kw, **overrides})


def fast_stepping(values: Mapping[str, Any] | None = None, **overrides: Any) -> StepLimits:
    """What faster recovery steps would allow: swing_min 0.25 s, ds_min 0.05 s, no bound from the nominal
    touch-down time; the rest as :func:`controller_limits`."""
    kw = {**_base(_values(values)), "swing_min": 0.25, "ds_min": 0.05, "nominal_advance": None,
          "name": "fast stepping"}
    return StepLimits(**{**kw, **overrides})


PRESETS = {"controller": controller_limits, "fast": fast_stepping}


def fmu_values(fmu: Path | str | None = None, variables: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The :data:`FMU_PARAMETERS` the FMU carries a default for ({name: value}; absent ones are left out:
    with the shipped FMU posture.com_height and wbc.cop_margin, compiled into the controller). From the FMU
    file `fmu` or its model variables `variables` (orchestration.run._fmu_variables)."""
    if variables is None:
        from .run import _fmu_variables
        _, variables = _fmu_variables(Path(fmu))  # type: ignore[arg-type]
    out = {}
    for name in FMU_PARAMETERS:
        v = variables.get(name)
        start = getattr(v, "start", None) if v is not None else None
        if start not in (None, ""):
            out[name] = float(start)
    return out


# ---------------------------------------------------------------------------------------------------------------
# the LIPM


class Model:
    """The lateral LIPM of one push: `limits`, push start `t_p` [s] (step time), direction `sign` (+1 towards
    S, -1 towards T). Positions [m] in the step's frame (S at +W/2, T at -W/2), times [s] from the leading
    foot's touch-down."""

    def __init__(self, limits: StepLimits, t_p: float = 0.0, sign: float = 1.0):
        self.lim = limits
        self.w = limits.omega
        self.t_p = float(t_p)
        self.sign = float(sign)

    def evolve(self, xi: Any, t0: Any, t1: Any, z: Any, impulse: Any) -> np.ndarray:
        """xi(t1) from xi(t0) with the ZMP at z on [t0, t1] (t1 >= t0) and the push sign x impulse / d on
        [t_p, t_p + d]: the closed form per piece of constant force (module doc). Broadcasts."""
        lim, w = self.lim, self.w
        t0, t1 = np.asarray(t0, float), np.asarray(t1, float)
        a = np.clip(self.t_p, t0, t1)
        b = np.clip(self.t_p + lim.push_duration, t0, t1)
        zf = z - self.sign * np.asarray(impulse, float) / lim.push_duration / (lim.mass * w * w)
        xi = z + (xi - z) * np.exp(w * (a - t0))
        xi = zf + (xi - zf) * np.exp(w * (b - a))
        return z + (xi - z) * np.exp(w * (t1 - b))

    def s_sole(self, y: Any) -> tuple[Any, Any]:
        """[m] (inner, outer) lateral edge of the ZMP region of the +y foot (S) at lateral position `y`."""
        c = y + self.lim.sole_offset
        return c - self.lim.half_width, c + self.lim.half_width

    def t_sole(self, y: Any) -> tuple[Any, Any]:
        """[m] (outer, inner) lateral edge of the ZMP region of the -y foot (T) at lateral position `y`."""
        c = y - self.lim.sole_offset
        return c - self.lim.half_width, c + self.lim.half_width

    def nominal_zmp(self, t: Any) -> np.ndarray:
        """[m] the nominal ZMP on [0, T_step] (module doc)."""
        lim = self.lim
        t = np.asarray(t, float)
        half = lim.step_width / 2
        if lim.t_ds <= 0:
            return np.full_like(t, half)
        return np.where(t < lim.t_ds, -half + lim.step_width * t / lim.t_ds, half)

    def nominal_xi0(self) -> float:
        """[m] the periodic nominal DCM at the touch-down, from xi(T_step) = -xi(0)."""
        lim, w = self.lim, self.w
        half = lim.step_width / 2
        e2 = math.exp(w * (lim.step_duration - lim.t_ds))
        if lim.t_ds <= 0:  # xi(T) = W/2 + (xi0 - W/2) e2 = -xi0
            return half * (e2 - 1) / (1 + e2)
        s = lim.step_width / lim.t_ds
        e1 = math.exp(w * lim.t_ds)
        # xi(T_ds) = W/2 + s/w + (xi0 + W/2 - s/w) e1;  xi(T) = W/2 + (xi(T_ds) - W/2) e2 = -xi0
        return -(half + (s / w) * e2 + (half - s / w) * e1 * e2) / (1 + e1 * e2)

    def nominal_dcm(self, t: Any) -> np.ndarray:
        """[m] the periodic nominal DCM on [0, T_step] (module doc)."""
        lim, w = self.lim, self.w
        t = np.asarray(t, float)
        half = lim.step_width / 2
        xi0 = self.nominal_xi0()
        if lim.t_ds <= 0:
            return half + (xi0 - half) * np.exp(w * t)
        s = lim.step_width / lim.t_ds
        ds = -half + s * t + s / w + (xi0 + half - s / w) * np.exp(w * np.minimum(t, lim.t_ds))
        xi_ds = half + s / w + (xi0 + half - s / w) * math.exp(w * lim.t_ds)
        ss = half + (xi_ds - half) * np.exp(w * (t - lim.t_ds))
        return np.where(t < lim.t_ds, ds, ss)


# ---------------------------------------------------------------------------------------------------------------
# strategies: each returns margin(I) on its grid (>= 0: captured; affine and decreasing in I), the grid's free
# variables, and for the ankle the opposite side's margin (>= 0: that side holds)


def _hold_to_push_end(m: Model, xi: np.ndarray, t: Any, edge: Any, impulse: Any) -> np.ndarray:
    """xi at the push end from xi at a landing at `t` with the ZMP at the new support's pushed-side `edge`;
    unchanged for a landing after the push. With the ZMP on that edge afterwards, captured iff xi there is
    inside it."""
    t_end = m.t_p + m.lim.push_duration
    t = np.asarray(t, float)
    if not np.any(t < t_end):
        return xi
    return np.where(t < t_end, m.evolve(xi, t, np.maximum(t, t_end), edge, impulse), xi)


def _first_landing_floor(lim: StepLimits) -> float:
    return -math.inf if lim.nominal_advance is None else lim.step_duration - lim.nominal_advance


def _ankle(m: Model, xi_p: float, in_ds: bool):
    """0 steps: the support is the DS hull or S (module doc)."""
    lim = m.lim
    half = lim.step_width / 2
    s_in, s_out = m.s_sole(half)
    lo, hi = (m.t_sole(-half)[0], s_out) if in_ds else (s_in, s_out)
    edge, opposite = (hi, lo) if m.sign > 0 else (lo, hi)
    t_end = m.t_p + lim.push_duration

    def margin(impulse):  # ZMP at the pushed-side edge: the least xi can move towards that side
        return np.atleast_1d(m.sign * (edge - m.evolve(xi_p, m.t_p, t_end, edge, impulse)))

    def other(impulse):  # ZMP at the opposite edge: the most xi can move towards the pushed side
        return float(m.sign * (m.evolve(xi_p, m.t_p, t_end, opposite, impulse) - opposite))

    return margin, {"t_end_s": np.array([t_end]), "zmp_m": np.array([edge])}, other


def _t_landings(m: Model, in_ds: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One step of T to y_T' = W/2 - W' (module doc, ``step_T``): (the widths W', y_T', T's lift-off times (NaN:
    in the air at the push), the landing times), axes (k, W')."""
    lim = m.lim
    half = lim.step_width / 2
    wid = lim.widths()
    y_land = half - wid
    dy = np.abs(y_land + half)
    floor = _first_landing_floor(lim)
    if in_ds:
        t_lift = m.t_p + lim.offsets(m.t_p, m.t_p)[:, None]
        t_land = np.maximum(t_lift + lim.swing_min + lim.travel(dy), max(floor, m.t_p + lim.min_reaction))
        t_lift = np.broadcast_to(t_lift, t_land.shape)
    else:
        earliest = np.maximum(m.t_p + np.maximum(lim.min_reaction, lim.travel(dy)), floor)
        t_land = earliest + lim.offsets(float(earliest.min()), m.t_p)[:, None]
        t_lift = np.full_like(t_land, np.nan)  # in the air at the push
    return wid, y_land, t_lift, t_land


def _step_T(m: Model, xi_p: float, in_ds: bool):
    """Push towards T: one step of T (module doc). Axes (k, W')."""
    half = m.lim.step_width / 2
    wid, y_land, t_lift, t_land = _t_landings(m, in_ds)
    y = np.broadcast_to(y_land, t_land.shape)

    def margin(impulse):
        if in_ds:
            xi = m.evolve(xi_p, m.t_p, t_lift, m.t_sole(-half)[0], impulse)  # T's outer edge while T is down
            xi = m.evolve(xi, t_lift, t_land, m.s_sole(half)[0], impulse)    # S's inner edge while T swings
        else:
            xi = m.evolve(xi_p, m.t_p, t_land, m.s_sole(half)[0], impulse)
        edge = m.t_sole(y)[0]  # T's outer edge after the landing
        return _hold_to_push_end(m, xi, t_land, edge, impulse) - edge

    return margin, {"t_lift_s": t_lift, "t_land_s": t_land, "width_m": np.broadcast_to(wid, t_land.shape),
                    "y_T_m": y}, None


def _two_steps(m: Model, xi_p: float, in_ds: bool):
    """Push towards S: T inward, then S outward (module doc). Axes (W1, k, W2)."""
    lim = m.lim
    half = lim.step_width / 2
    wid = lim.widths()
    w1 = wid[:, None, None]
    w2 = wid[None, None, :]
    y_t = half - w1
    dy1 = np.abs(y_t + half)
    floor = _first_landing_floor(lim)
    if in_ds:  # T lifts at the push start
        t1 = np.maximum(m.t_p + lim.swing_min + lim.travel(dy1), max(floor, m.t_p + lim.min_reaction))
    else:
        t1 = np.maximum(m.t_p + np.maximum(lim.min_reaction, lim.travel(dy1)), floor)
    t2_min = t1 + lim.ds_min
    t2 = t2_min + lim.offsets(float(t2_min.min()), m.t_p)[None, :, None]
    y_s = y_t + w2
    t3 = t2 + lim.swing_min + lim.travel(y_s - half)
    s_out = m.s_sole(half)[1]
    t_edge = m.t_sole(y_t)[1]  # T's edge towards S (its outer one when T crossed past S)
    crossed = bool(np.any(t_edge > s_out))
    shape = np.broadcast_shapes(t2.shape, t3.shape)

    def margin(impulse):
        if crossed:  # the +y edge of the support: S's outer edge until T lands, then the hull's
            xi = m.evolve(xi_p, m.t_p, t1, s_out, impulse)
            xi = m.evolve(xi, t1, t2, np.maximum(s_out, t_edge), impulse)
        else:
            xi = m.evolve(xi_p, m.t_p, t2, s_out, impulse)      # S's outer edge until S lifts
        xi = m.evolve(xi, t2, t3, t_edge, impulse)               # T's edge towards S while S swings
        edge = np.maximum(m.s_sole(y_s)[1], t_edge) if crossed else m.s_sole(y_s)[1]  # after S's landing
        return edge - _hold_to_push_end(m, xi, t3, edge, impulse)

    b = np.broadcast_to
    return margin, {"t1_s": b(t1, shape), "t_ds_s": b(t2 - t1, shape), "t2_s": b(t2, shape), "t3_s": b(t3, shape),
                    "width1_m": b(w1, shape), "width2_m": b(w2, shape), "y_T_m": b(y_t, shape),
                    "y_S_m": b(y_s, shape)}, None


def _step_T_in(m: Model, xi_p: float, in_ds: bool):
    """Push towards S, one step of T inwards, possibly crossing past S (w_min < 0: T lands in front of or behind
    S, the soles clear sagittally): the ZMP at S_out until T lands at y_T' = W/2 - W' (timing as ``step_T``),
    captured iff xi(t_land) lies below the new support's +y edge max(S_out, T's +y edge). Only with crossing
    (:func:`side_strategies`): otherwise that edge is S_out and the strategy is the ankle's, checked later."""
    s_out = m.s_sole(m.lim.step_width / 2)[1]
    wid, y_land, _, t_land = _t_landings(m, in_ds)
    edge = np.maximum(s_out, m.t_sole(y_land)[1])

    def margin(impulse):
        return edge - _hold_to_push_end(m, m.evolve(xi_p, m.t_p, t_land, s_out, impulse), t_land, edge, impulse)

    return margin, {"t_land_s": t_land, "width_m": np.broadcast_to(wid, t_land.shape),
                    "y_T_m": np.broadcast_to(y_land, t_land.shape)}, None


def _s_first(m: Model, xi_p: float, in_ds: bool):
    """Push towards S in DS: S lifts first at t_lift >= t_p (the ZMP at S's outer edge until then, at T's inner
    edge -W/2 + h while S swings) and lands at t_lift + swing_min + |dy| / v_swing at y_S' = -W/2 + W2
    (dy = y_S' - W/2); captured iff xi <= y_S' + h at the landing. Not part of :func:`lateral_bound` (the
    controller never swaps the step order): :func:`s_first_bound`."""
    lim = m.lim
    half = lim.step_width / 2
    wid = lim.widths()
    y_s = -half + wid
    t_lift = m.t_p + lim.offsets(m.t_p, m.t_p)[:, None]
    t_land = np.maximum(t_lift + lim.swing_min + lim.travel(y_s - half), m.t_p + lim.min_reaction)

    def margin(impulse):
        xi = m.evolve(xi_p, m.t_p, t_lift, m.s_sole(half)[1], impulse)
        xi = m.evolve(xi, t_lift, t_land, m.t_sole(-half)[1], impulse)
        edge = m.s_sole(y_s)[1]
        return edge - _hold_to_push_end(m, xi, t_land, edge, impulse)

    return margin, {"t_lift_s": np.broadcast_to(t_lift, t_land.shape), "t_land_s": t_land,
                    "width_m": np.broadcast_to(wid, t_land.shape), "y_S_m": np.broadcast_to(y_s, t_land.shape)}, None


BUILDS = {"ankle": _ankle, "step_T": _step_T, "two_steps": _two_steps, "step_T_in": _step_T_in,
          "S_first": _s_first}


def side_strategies(side: str, limits: StepLimits) -> tuple[str, ...]:
    """The strategies :func:`lateral_bound` takes the best of: towards S ankle, two_steps and, when T may land
    beyond S's outer edge (w_min < -2 sole_offset: crossing), step_T_in; towards T ankle, step_T."""
    if side == "swing":
        return ("ankle", "step_T")
    return ("ankle", "two_steps") + (("step_T_in",) if limits.w_min < -2 * limits.sole_offset else ())


def largest_captured(margin, lim: StepLimits) -> tuple[float | None, bool]:
    """(the largest impulse [N s] at which some grid point has margin >= 0, by bisection to impulse_tol;
    None when not even 0 is captured) and whether the search stopped at impulse_max. Relies on the margin
    being decreasing in the impulse (module doc; tested)."""
    def ok(impulse: float) -> bool:
        return bool(np.any(margin(impulse) >= 0.0))
    if not ok(0.0):
        return None, False
    lo, hi = 0.0, 1.0
    while ok(hi):
        lo, hi = hi, 2.0 * hi
        if lo >= lim.impulse_max:
            return lim.impulse_max, True
    while hi - lo > lim.impulse_tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, False


def per_point_bound(margin) -> np.ndarray:
    """[N s] each grid point's largest captured impulse from the margin's affine form A + B I (B < 0):
    -A / B; -inf where 0 is not captured, +inf where the push does not act (B = 0, A >= 0)."""
    a = np.asarray(margin(0.0), float)
    b = np.asarray(margin(1.0), float) - a
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(b < 0, -a / b, np.where(a >= 0, math.inf, -math.inf))
    return np.where(a >= 0, out, -math.inf)


def evaluate(name: str, m: Model, xi_p: float, in_ds: bool) -> dict[str, Any]:
    """One strategy (:data:`BUILDS`) from the DCM `xi_p` at the push start: bound_Ns (bisection; None: 0 is not
    captured), exact_Ns (the affine solution's maximum over the grid), the grid point of exact_Ns (times [s,
    step time], widths and landing positions [m]); the ankle's captured_from_Ns (the smallest captured
    impulse: in SS the nominal DCM may lie beside S)."""
    margin, grid, other = BUILDS[name](m, xi_p, in_ds)
    pts = per_point_bound(margin)
    if m.lim.bisect:
        best, capped = largest_captured(margin, m.lim)
    else:  # the affine solution (the bisection agrees to impulse_tol; tested)
        top = float(np.max(pts))
        best, capped = (None, False) if top == -math.inf else (min(top, m.lim.impulse_max), top >= m.lim.impulse_max)
    out: dict[str, Any] = {"strategy": name, "bound_Ns": best, "reached_impulse_max": capped,
                           "exact_Ns": float(np.max(pts)) if best is not None else None}
    if best is not None:
        i = np.unravel_index(int(np.argmax(pts)), pts.shape)
        out.update({k: float(np.broadcast_to(v, pts.shape)[i]) for k, v in grid.items()})
    if other is not None:
        out["captured_from_Ns"] = None
        if best is not None:
            lo, hi = 0.0, best
            if other(0.0) >= 0:
                hi = 0.0
            elif other(best) >= 0:
                while hi - lo > m.lim.impulse_tol:
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if other(mid) >= 0 else (mid, hi)
            else:  # pragma: no cover - at the bound xi is on the pushed-side edge, inside the other one
                hi = math.nan
            out["captured_from_Ns"] = hi
    return out


def two_step_swing_threshold(limits: StepLimits) -> float:
    """[s] the second swing's swing_min below which ``two_steps`` can capture a DCM on S's outer edge when S
    lifts (module doc), i.e. beat ``ankle`` towards S: max over W2 of (W2 + 2o) - (W1 + 2o) e^{omega
    (swing_min + (W2 - W1) / v)} > 0 with W1 = w_min, whose maximum lies at e^{...} = v / (omega (W1 + 2o)):
    swing_min < [(W1 + 2o) - (v / omega) (1 - ln(v / (omega (W1 + 2o))))] / v (W2 = w_max if that optimum lies
    beyond it; 0 when even swing_min = 0 fails)."""
    w, v, o = limits.omega, limits.v_swing, limits.sole_offset
    a = limits.w_min + 2 * o
    if v / (w * a) <= 1.0:  # f decreases from f(W1) = a (1 - e^{omega swing_min}) <= 0: never
        return 0.0
    sm = (a - (v / w) * (1 - math.log(v / (w * a)))) / v
    if limits.w_min + (v / w) * math.log(v / (w * a)) - v * sm > limits.w_max:  # the optimal W2 is out of
        sm = math.log((limits.w_max + 2 * o) / a) / w - (limits.w_max - limits.w_min) / v  # reach: W2 = w_max
    return max(0.0, sm)


def _setup(side: str, phase: float, limits: StepLimits) -> tuple[Model, float, bool]:
    """(the push's model, the nominal DCM at the push start, whether it starts in double support)."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    if not (math.isfinite(phase) and 0.0 <= phase < 1.0):
        raise ValueError(f"phase must be in [0, 1), got {phase}")
    t_p = phase * limits.step_duration
    m = Model(limits, t_p, 1.0 if side == "stance" else -1.0)
    return m, float(m.nominal_dcm(t_p)), t_p < limits.t_ds


def _covered(res: dict[str, dict[str, Any]], top: float | None) -> bool | None:
    """Whether the strategies' captured impulses cover [0, top] without a gap (the ankle's start at
    captured_from_Ns, a stepping strategy's at 0: module doc)."""
    if top is None:
        return None
    spans = sorted((r.get("captured_from_Ns", 0.0), r["bound_Ns"]) for r in res.values()
                   if r["bound_Ns"] is not None and r.get("captured_from_Ns", 0.0) is not None)
    reach = 0.0
    for lo, hi in spans:
        if lo > reach + 1e-9:
            return False
        reach = max(reach, hi)
    return reach >= top - 1e-9


def bound_from_state(side: str, t_p: float, xi_p: float, in_ds: bool, limits: StepLimits) -> dict[str, Any]:
    """:func:`lateral_bound` from any DCM `xi_p` [m] at the push start `t_p` [s] (step time) in double
    (`in_ds`) or single support: the side's strategies and their best."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    m = Model(limits, t_p, 1.0 if side == "stance" else -1.0)
    res = {n: evaluate(n, m, xi_p, in_ds) for n in side_strategies(side, limits)}
    best = max(res.values(), key=lambda r: -1.0 if r["bound_Ns"] is None else r["bound_Ns"])
    top = best["bound_Ns"]
    return {"side": side, "t_push_s": t_p, "xi_push_m": xi_p, "in_double_support": in_ds, "bound_Ns": top,
            "strategy": best["strategy"] if top is not None else None, "best": best if top is not None else None,
            "all_below_captured": _covered(res, top), "strategies": res, "limits": limits.name}


def lateral_bound(side: str, phase: float, limits: StepLimits | None = None) -> dict[str, Any]:
    """The capture bound [N s] of a lateral push towards the stance foot (`side` "stance") or the swing foot
    ("swing") starting at gait phase `phase` in [0, 1) of a step, from the nominal DCM (module doc).
    Returns {side, phase, t_push_s, xi_push_m, in_double_support, bound_Ns (None: not even 0 is captured),
    strategy (the best one's name), best (its bound_Ns, exact_Ns, times [s, step time: from the leading
    foot's touch-down] and widths / landing positions [m]), all_below_captured (every smaller impulse is
    captured by one of the strategies), strategies (every evaluated strategy's), limits (the preset's name)}."""
    limits = limits or controller_limits()
    m, xi_p, in_ds = _setup(side, phase, limits)
    return {"phase": float(phase), **bound_from_state(side, m.t_p, xi_p, in_ds, limits)}


def s_first_bound(phase: float, limits: StepLimits | None = None) -> dict[str, Any] | None:
    """A stance-side push in DS captured by stepping S first (not in :func:`lateral_bound`: module doc); None
    when the phase is in single support."""
    limits = limits or fast_stepping()
    m, xi_p, in_ds = _setup("stance", phase, limits)
    return evaluate("S_first", m, xi_p, True) if in_ds else None


# ---------------------------------------------------------------------------------------------------------------
# the robot's physical limits (URDF) and the physical bound


@dataclasses.dataclass(frozen=True)
class RobotLimits:
    """What the robot has, from the URDF (orchestration.urdf_model) and the project's robot description (sole
    boxes), at the shipped crouched posture. Lengths [m], masses [kg], inertias [kg m^2], torques [N m]."""

    mass: float                 # whole-body mass (sum of the URDF's <mass>)
    com_height: float           # CoM above the contact plane at the posture (`posture.com_height`)
    leg_length: float           # hip-roll axis to the sole frame, all joints 0 (forward kinematics)
    ankle_to_sole: float        # ankle-roll axis to the sole frame, all joints 0
    sole_to_contact: float      # the contact plane below the sole frame (robot description `contact_z`)
    hip_height: float           # hip-roll axis above the contact plane at the posture
    hip_width: float            # lateral distance between the hip-roll axes at the posture
    sole_width: float           # lateral size of a sole collision box (robot description)
    sole_length: float          # sagittal size of a sole collision box
    sole_offset: float          # the box centre's outward offset from the sole frame
    collision_width: float      # smallest lateral distance between the sole frames, feet side by side, at which
                                # the boxes do not intersect (robot description support rectangles)
    hip_roll_lower: float       # [rad] hip-roll limits (left leg; negative: adduction)
    hip_roll_upper: float       # [rad]
    hip_roll_effort: float      # [N m] URDF <limit effort>
    hip_roll_velocity: float    # [rad/s] URDF <limit velocity>
    ankle_roll_range: float     # [rad] |ankle-roll limit| (keeps a sole flat under an inclined leg)
    leg_mass: float             # the leg below the hip roll (hip_2 and its subtree)
    leg_inertia: float          # the leg's moment of inertia about its hip-roll axis at the posture
    upper_mass: float           # everything but the stance leg below its hip roll
    upper_inertia: float        # its moment of inertia about the axis through its CoM parallel to the hip roll
    hip_hold_torque: float      # [N m] stance hip-roll torque holding the rest against gravity in single support
    push_height: float          # the push point (root_link origin) above the whole-body CoM at the posture
    torso_roll_effort: float    # [N m] URDF value (a placeholder in iCubGazeboV2_5: 50000; not used)
    w_cross: float              # narrowest (negative: crossed) lateral distance between the sole frames: both
                                # hip rolls at the adduction limit, the ankle rolls levelling the soles, the
                                # rest at the posture (forward kinematics, pelvis level)

    @property
    def hip_reach(self) -> float:
        """[m] lateral reach of a straight leg (hip-roll axis to contact plane, all joints 0) from below its hip
        at the posture's hip height (constant CoM height)."""
        full = self.leg_length + self.sole_to_contact
        return math.sqrt(max(0.0, full * full - self.hip_height ** 2))

    @property
    def w_max(self) -> float:
        """[m] widest lateral distance between the feet: both straight legs spread (:attr:`hip_reach` each)."""
        return self.hip_width + 2.0 * self.hip_reach

    @property
    def swing_accel(self) -> float:
        """[m/s^2] the swing foot's lateral acceleration at the hip-roll torque limit: hip_height x effort /
        leg_inertia (gravity about the hip-roll axis left out)."""
        return self.hip_height * self.hip_roll_effort / self.leg_inertia

    @property
    def swing_speed(self) -> float:
        """[m/s] the swing foot's lateral speed at the hip-roll velocity limit."""
        return self.hip_height * self.hip_roll_velocity

    @property
    def flywheel_torque(self) -> float:
        """[N m] hip-roll torque left to turn the upper body beyond holding it (effort - hip_hold_torque)."""
        return max(0.0, self.hip_roll_effort - self.hip_hold_torque)


    def derived(self) -> dict[str, float]:
        """The derived limits by name (hip_reach, w_max, w_cross, swing_accel, swing_speed, flywheel_torque)."""
        return {k: getattr(self, k) for k in ("hip_reach", "w_max", "swing_accel", "swing_speed", "flywheel_torque")}


POSTURE_ARMS = {"shoulder_pitch": 0.0, "shoulder_roll": 0.25, "elbow": 0.5}  # `posture.*` defaults (controller)
COM_X_IN_SOLE = 0.0265  # [m] `posture.com_x_in_sole` default


def robot_limits(urdf: Path | str | None = None, com_height: float = 0.53,
                 contact: Mapping[str, Any] | None = None) -> RobotLimits:
    """:class:`RobotLimits` of the URDF `urdf` (default: components.urdf_path()) at the crouched posture of CoM
    height `com_height` [m]; `contact`: the robot description's ``contact`` (default: the `robot-description`
    binary's, orchestration.description)."""
    from . import urdf_model
    if urdf is None:
        from .components import urdf_path
        urdf = urdf_path()
    if contact is None:
        from .description import description
        contact = description(build=False)["contact"]
    u = urdf_model.load(str(urdf))
    left, right = contact["soles"][0], contact["soles"][1]
    to_contact = -float(contact["contact_z"])
    q = urdf_model.crouched_posture(u, com_height, COM_X_IN_SOLE, to_contact, POSTURE_ARMS)
    p0, p = u.poses({}), u.poses(q)
    hip0, _ = u.joint_frame(p0, "l_hip_roll")
    ankle0, _ = u.joint_frame(p0, "l_ankle_roll")
    sole0 = p0["l_sole"][:3, 3]
    hip_l, axis_l = u.joint_frame(p, "l_hip_roll")
    hip_r, _ = u.joint_frame(p, "r_hip_roll")
    up = np.array([0.0, 0.0, 1.0])  # the root frame's z is up at the posture (level pelvis)
    contact_z = float(p["l_sole"][:3, 3] @ up) - to_contact
    leg = u.subtree(u.joints["l_hip_roll"].child)
    m_leg, _ = u.com(p, leg)
    rest = [n for n in u.inertials if n not in leg]
    m_rest, c_rest = u.com(p, rest)
    _, c_all = u.com(p)
    jr, jt, ja = u.joints["l_hip_roll"], u.joints["torso_roll"], u.joints["l_ankle_roll"]
    lateral = p["l_sole"][:3, :3] @ np.array([0.0, 1.0, 0.0])  # the sole's y (outward for the left foot) in root
    # the crossing limit: both hips adducted to the limit, each ankle roll (within its range) levelling its sole
    a = -min(abs(jr.lower), abs(ja.lower), abs(ja.upper))
    best: tuple[float, dict[str, float]] | None = None
    for sign in (1.0, -1.0):
        qc = {**q, "l_hip_roll": a, "r_hip_roll": a, "l_ankle_roll": sign * a, "r_ankle_roll": sign * a}
        tilt = float(u.poses(qc)["l_sole"][:3, 2] @ p["l_sole"][:3, 2])  # 1: as level as at the posture
        if best is None or tilt > best[0]:
            best = (tilt, qc)
    pc = u.poses(best[1])
    w_cross = float((pc["l_sole"][:3, 3] - pc["r_sole"][:3, 3]) @ lateral)
    y_l = [float(v) for v in left["support"]["y"]]
    y_r = [float(v) for v in right["support"]["y"]]
    return RobotLimits(
        mass=u.total_mass, com_height=float(c_all @ up) - contact_z,
        leg_length=float(np.linalg.norm(sole0 - hip0)), ankle_to_sole=float(np.linalg.norm(sole0 - ankle0)),
        sole_to_contact=to_contact, hip_height=float(hip_l @ up) - contact_z,
        hip_width=float(abs((hip_l - hip_r) @ lateral)), sole_width=float(left["box_size"][1]),
        sole_length=float(left["box_size"][0]), sole_offset=float(left["box_centre"][1]),
        collision_width=(-y_l[0]) + y_r[1],
        hip_roll_lower=jr.lower, hip_roll_upper=jr.upper, hip_roll_effort=jr.effort, hip_roll_velocity=jr.velocity,
        ankle_roll_range=min(abs(ja.lower), abs(ja.upper)), leg_mass=m_leg,
        leg_inertia=u.inertia_about_axis(p, leg, hip_l, axis_l), upper_mass=m_rest,
        upper_inertia=u.inertia_about_axis(p, rest, c_rest, axis_l),
        hip_hold_torque=m_rest * 9.81 * float(abs((c_rest - hip_l) @ lateral)),
        push_height=float((p["root_link"][:3, 3] - c_all) @ up), torso_roll_effort=jt.effort, w_cross=w_cross)


@functools.lru_cache(maxsize=1)
def default_robot() -> RobotLimits:
    """:func:`robot_limits` of the project's URDF and robot description at the shipped posture (cached)."""
    return robot_limits()


def physical_limits(robot: RobotLimits, values: Mapping[str, Any] | None = None, crossing: bool = True,
                    **overrides: Any) -> StepLimits:
    """The robot's stepping limits (no controller choice): the full sole (no CoP margin), widths from
    `robot`.w_cross (crossing, with the swing sole landing at least a sole length ahead of or behind the
    stance sole; `crossing` False: `robot`.collision_width, side by side) to `robot`.w_max, the lateral swing
    bang-bang at the hip-roll torque and velocity limits, no reaction delay, no shortest swing or double support
    (instantaneous lift-off and weight transfer), no nominal-time floor. The gait (width, duration, share) is
    the walk's (`values`, as :func:`controller_limits`)."""
    v = _values(values)
    kw = {**_base(v), "mass": robot.mass, "half_width": robot.sole_width / 2, "sole_offset": robot.sole_offset,
          "w_min": robot.w_cross if crossing else robot.collision_width, "w_max": robot.w_max,
          "v_swing": robot.swing_speed, "swing_accel": robot.swing_accel, "min_reaction": 0.0, "swing_min": 0.0,
          "ds_min": 0.0, "nominal_advance": None, "bisect": False,
          "name": "physical limits" + ("" if crossing else " (no crossing)")}
    return StepLimits(**{**kw, **overrides})


def flywheel_impulse(torque: float, inertia: float, angle: float, limits: StepLimits) -> float:
    """[N s] the push impulse (of duration limits.push_duration) whose DCM kick an upper-body roll cancels:
    bang-bang `torque` [N m] on `inertia` [kg m^2] from rest through `angle` [rad] back to rest (accelerate for
    t1 = sqrt(angle inertia / torque), decelerate for t1) from the push start. The body's rate of angular
    momentum tau acts on the CoM like a lateral force tau / z_c (ground moment balance about the CoM), so its
    equivalent impulse at the push start is (tau / (z_c omega)) (1 - e^{-omega t1})^2, and the push's is the
    impulse times (1 - e^{-omega d}) / (omega d). The body stays turned by `angle` (its return, later, is
    left out)."""
    if torque <= 0 or inertia <= 0 or angle <= 0:
        return 0.0
    w, d = limits.omega, limits.push_duration
    t1 = math.sqrt(angle * inertia / torque)
    at_push_start = torque / (limits.com_height * w) * (1.0 - math.exp(-w * t1)) ** 2
    return at_push_start * (w * d) / (1.0 - math.exp(-w * d))


def push_point_factor(robot: RobotLimits) -> float:
    """[1] how much harder a pelvis push is than one on the CoM when the ground carries its moment: a force F at
    push_height above the CoM needs a ZMP shift as for F (1 + push_height / z_c) (zero rate of angular momentum
    about the CoM)."""
    return 1.0 + robot.push_height / robot.com_height


def physical_bound(side: str, phase: float, robot: RobotLimits, limits: StepLimits | None = None) -> dict[str, Any]:
    """The physical bound [N s] of a lateral pelvis push: the LIPM bound within `limits` (default
    :func:`physical_limits`) plus the upper-body roll (:func:`flywheel_impulse`: the stance hip's
    flywheel_torque on upper_inertia through the hip-roll adduction range), divided by
    :func:`push_point_factor`: (I_LIPM + I_fly) / (1 + h / z_c). Also lipm_Ns, flywheel_Ns, push_point_factor
    and the LIPM result (`lipm`)."""
    limits = limits or physical_limits(robot)
    r = lateral_bound(side, phase, limits)
    fly = flywheel_impulse(robot.flywheel_torque, robot.upper_inertia, abs(robot.hip_roll_lower), limits)
    k = push_point_factor(robot)
    total = None if r["bound_Ns"] is None else (r["bound_Ns"] + fly) / k
    return {"side": side, "phase": float(phase), "bound_Ns": total, "lipm_Ns": r["bound_Ns"], "flywheel_Ns": fly,
            "push_point_factor": k, "strategy": r["strategy"], "lipm": r}


def straight_walk_table(robot: RobotLimits, phases=(0.1, 0.35, 0.6, 0.85),
                        values: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Per side and phase of the straight walk: the controller bound (:func:`controller_limits`), the LIPM bound
    within the physical limits without and with crossing, the physical bound (:func:`physical_bound`) and the
    ratios physical / controller. [N s]."""
    ctrl = controller_limits(values)
    nocross = physical_limits(robot, values, crossing=False)
    cross = physical_limits(robot, values)
    rows = []
    for side in SIDES:
        for ph in phases:
            c = lateral_bound(side, float(ph), ctrl)
            n = lateral_bound(side, float(ph), nocross)
            p = physical_bound(side, float(ph), robot, cross)
            rows.append({"side": side, "phase": float(ph), "controller_Ns": c["bound_Ns"],
                         "controller_strategy": c["strategy"], "lipm_no_crossing_Ns": n["bound_Ns"],
                         "lipm_no_crossing_strategy": n["strategy"], "lipm_Ns": p["lipm_Ns"],
                         "lipm_strategy": p["strategy"], "flywheel_Ns": p["flywheel_Ns"],
                         "push_point_factor": p["push_point_factor"], "physical_Ns": p["bound_Ns"],
                         "ratio": None if not c["bound_Ns"] or p["bound_Ns"] is None else p["bound_Ns"] / c["bound_Ns"]})
    return rows


def bound_table(phases, presets: Mapping[str, StepLimits]) -> list[dict[str, Any]]:
    """Rows {side, phase, <preset>_Ns, <preset>_strategy} for every side and phase."""
    rows = []
    for side in SIDES:
        for ph in phases:
            row: dict[str, Any] = {"side": side, "phase": float(ph)}
            for key, lim in presets.items():
                r = lateral_bound(side, float(ph), lim)
                row[f"{key}_Ns"] = r["bound_Ns"]
                row[f"{key}_strategy"] = r["strategy"]
            rows.append(row)
    return rows


def side_of(direction_deg: float, swing_foot: str | None) -> str | None:
    """"stance" / "swing" for a lateral push (+90 deg towards the left foot, -90 deg the right) given the swing
    foot ("left" / "right") at the push; None for other directions or an unknown swing foot."""
    d = ((float(direction_deg) + 180.0) % 360.0) - 180.0
    if swing_foot not in ("left", "right") or abs(abs(d) - 90.0) > 1e-9:
        return None
    towards = "left" if d > 0 else "right"
    return "swing" if towards == swing_foot else "stance"


def _main() -> None:  # pragma: no cover - tables on stdout
    import sys
    phases = [float(x) for x in sys.argv[1:]] or [0.1, 0.35, 0.6, 0.85]
    presets = {"controller": controller_limits(), "fast": fast_stepping()}
    print("side    phase  controller [N s] (strategy)   fast [N s] (strategy)")
    for r in bound_table(phases, presets):
        print(f"{r['side']:7s} {r['phase']:5.2f}  {r['controller_Ns']!s:>8} ({r['controller_strategy']})"
              f"   {r['fast_Ns']!s:>8} ({r['fast_strategy']})")
    robot = default_robot()
    print("\nrobot limits (URDF, shipped posture):")
    for k, v in {**dataclasses.asdict(robot), **robot.derived()}.items():
        print(f"  {k:18s} {v:.4f}")
    print("\nstraight walk, 0.1 s pelvis push [N s]: controller bound; LIPM within the physical limits without / with "
          "crossing (strategy); flywheel; push-point factor; physical bound = (LIPM + flywheel) / factor; physical / "
          "controller")
    print("side    phase  controller  no-cross  LIPM (strategy)        flywheel  factor  physical  ratio")
    for r in straight_walk_table(robot, phases):
        print(f"{r['side']:7s} {r['phase']:5.2f}  {r['controller_Ns']:10.2f}  {r['lipm_no_crossing_Ns']:8.2f}  "
              f"{r['lipm_Ns']:6.2f} ({r['lipm_strategy']:9s})  {r['flywheel_Ns']:8.2f}  {r['push_point_factor']:6.3f}  "
              f"{r['physical_Ns']:8.2f}  {r['ratio']:5.2f}")


if __name__ == "__main__":  # pragma: no cover
    _main()
