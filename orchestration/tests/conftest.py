"""Shared test helpers. Ports: orchestration tests use 7850-7899 (ports.TESTS)."""

import math

import numpy as np
import pytest

from orchestration import components


def synthetic_trace(adapt_at_step: int | None = 2, fall_at: float | None = None, dt: float = 0.01):
    """A hand-made trace with the FMU's column names, for testing the analysis and plotting code only
    (it is not a simulation result): 4 steps of 1 s along +x, step width 0.15 m; during step
    `adapt_at_step` the adapted footstep moves 5 cm to the left and lands 0.1 s early."""
    t = np.arange(0.0, 5.0 + dt / 2, dt)
    n = len(t)
    tr = {"time": t}
    k = np.minimum((t // 1.0).astype(int), 3)  # step index 0..3
    stance = k % 2  # 0 left, 1 right
    cur_x = 0.1 * k
    cur_y = np.where(stance == 0, 0.075, -0.075)
    nom_x = 0.1 * (k + 1)
    nom_y = np.where(stance == 0, -0.075, 0.075)
    ada_x, ada_y = nom_x.copy(), nom_y.copy()
    impact_nom = (k + 1).astype(float)
    impact_ada = impact_nom.copy()
    active = np.zeros(n)
    if adapt_at_step is not None:
        m = (k == adapt_at_step) & (t >= adapt_at_step + 0.5)
        ada_y[m] += 0.05
        impact_ada[m] -= 0.1
        active[m] = 1.0
    tr.update({
        "footstep.current.foot": stance.astype(float), "footstep.current.x": cur_x, "footstep.current.y": cur_y,
        "footstep.current.yaw": np.zeros(n),
        "footstep.next_nominal.x": nom_x, "footstep.next_nominal.y": nom_y, "footstep.next_nominal.yaw": np.zeros(n),
        "footstep.next_nominal.impact_time": impact_nom,
        "footstep.next_adapted.x": ada_x, "footstep.next_adapted.y": ada_y, "footstep.next_adapted.yaw": np.zeros(n),
        "footstep.next_adapted.impact_time": impact_ada,
        "step_duration.nominal": np.full(n, 0.8), "step_duration.adapted": np.where(active > 0, 0.7, 0.8),
        "adaptation_active": active, "walking": np.ones(n),
        "fallen": (t >= fall_at).astype(float) if fall_at is not None else np.zeros(n),
    })
    com_x = 0.1 * t
    com_y = 0.03 * np.sin(math.pi * t)
    tr.update({"com.measured.x": com_x, "com.measured.y": com_y, "com.measured.z": np.full(n, 0.53),
               "com.desired.x": com_x, "com.desired.y": com_y, "com.desired.z": np.full(n, 0.53),
               "dcm.desired.x": com_x + 0.02, "dcm.desired.y": com_y * 1.5,
               "dcm.measured.x": com_x + 0.02, "dcm.measured.y": com_y * 1.5 + np.where((t > 2.5) & (t < 3.0), 0.04, 0.0),
               "zmp.desired.x": cur_x, "zmp.desired.y": cur_y * 0.8, "zmp.measured.x": cur_x, "zmp.measured.y": cur_y * 0.8,
               "qp_solve_time": np.full(n, 5e-4)})
    return tr


def fmu_or_skip():
    try:
        return components.check_fmu()
    except components.MissingComponent as e:
        pytest.skip(f"needs the walking-controller FMU: {e}")


def simulator():
    """The simulator node (built when missing, as the dynamics tests do); the URDF must exist."""
    components.check_urdf()
    return components.check_simulator(build=True)
