"""Pinocchio timings for the icub_model benchmark (benches/dynamics.rs runs this).

Reads the same JSON request as pinocchio_reference.py on stdin (same URDF, reduced model and
configurations) and prints, per algorithm, "algo <name> <calls> <median_ns> <p99_ns>": the time of
one pass of the algorithm (`calls` Python calls), each sample averaging one sweep over all
configurations, and "overhead <median_ns>": the Python→C++ call overhead, measured as the median
time of `pin.isNormalized(model, q)` (boost.python dispatch and numpy→Eigen conversion of q
around a 4-element norm). The benchmark subtracts calls × overhead.
"""
import json
import sys
import time

import numpy as np
import pinocchio as pin

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from pinocchio_reference import build, q_to_pin, v_to_pin  # noqa: E402

SAMPLES = 300


def measure(fn, configs):
    per_call = []
    for _ in range(SAMPLES):
        t0 = time.perf_counter_ns()
        for q, v in configs:
            fn(q, v)
        per_call.append((time.perf_counter_ns() - t0) / len(configs))
    per_call = np.array(per_call)
    return float(np.median(per_call)), float(np.percentile(per_call, 99))


def main():
    req = json.load(sys.stdin)
    model, idx_q, perm = build(req)
    data = model.createData()
    configs = [(q_to_pin(model, np.array(c["q"]), idx_q), v_to_pin(np.array(c["v"]), perm)) for c in req["configs"]]
    lf, rf = model.getFrameId("l_sole"), model.getFrameId("r_sole")
    LWA = pin.LOCAL_WORLD_ALIGNED
    a0 = np.zeros(model.nv)

    def jac(q, v):
        pin.computeJointJacobians(model, data, q)
        pin.getFrameJacobian(model, data, lf, LWA)
        pin.getFrameJacobian(model, data, rf, LWA)

    def jdotv(q, v):
        pin.forwardKinematics(model, data, q, v, a0)
        pin.getFrameClassicalAcceleration(model, data, lf, LWA)
        pin.getFrameClassicalAcceleration(model, data, rf, LWA)

    def tick(q, v):
        pin.computeAllTerms(model, data, q, v)
        pin.getFrameJacobian(model, data, lf, LWA)
        pin.getFrameJacobian(model, data, rf, LWA)
        pin.getFrameClassicalAcceleration(model, data, lf, LWA)
        pin.getFrameClassicalAcceleration(model, data, rf, LWA)

    algos = [
        ("forward_kinematics", 1, lambda q, v: pin.forwardKinematics(model, data, q, v, a0)),
        ("crba", 1, lambda q, v: pin.crba(model, data, q)),
        ("nonlinear_effects", 1, lambda q, v: pin.nonLinearEffects(model, data, q, v)),
        ("gravity", 1, lambda q, v: pin.computeGeneralizedGravity(model, data, q)),
        ("sole_jacobians", 3, jac),
        ("sole_jdot_v", 3, jdotv),
        ("com_jacobian", 1, lambda q, v: pin.jacobianCenterOfMass(model, data, q)),
        ("centroidal_momentum_matrix", 1, lambda q, v: pin.ccrba(model, data, q, v)),
        ("one_tick", 5, tick),
    ]
    overhead, _ = measure(lambda q, v: pin.isNormalized(model, q), configs)
    print(f"version {pin.__version__}")
    print(f"overhead {overhead}")
    for name, calls, fn in algos:
        med, p99 = measure(fn, configs)
        print(f"algo {name} {calls} {med} {p99}")


if __name__ == "__main__":
    main()
