"""Pinocchio reference for the icub_model tests.

Reads a JSON request on stdin:
  {"urdf": path, "joints": [names], "locked": [[name, value], ...],
   "frames": [names], "configs": [{"q": [...], "v": [...]}, ...],
   "added_frames": [{"name": n, "parent": frame name, "translation": [3], "rotation": [9, row-major]}]}
("added_frames" optional: frames added on the reduced model with addFrame, placement relative to
the parent frame, as icub_model's Model::add_frame)
with q, v in the icub_model convention (q = [p_W_base, quat (x,y,z,w), joints in `joints` order],
v = [v_base, w_base in the BASE frame, joint rates]; identical to pinocchio's free-flyer except
for the joint order). Builds the same reduced model (buildModelFromUrdf + JointModelFreeFlyer,
then buildReducedModel locking every other joint at the given position, 0 by default) and prints,
for every configuration, lines "key v1 v2 ..." (matrices row-major, already permuted to the
icub_model joint order), configurations separated by a line "config <i>".
"""
import json
import sys

import numpy as np
import pinocchio as pin


def build(req):
    full = pin.buildModelFromUrdf(req["urdf"], pin.JointModelFreeFlyer())
    joints = req["joints"]
    locked = dict(req.get("locked", []))
    q_ref = pin.neutral(full)
    lock_ids = []
    for jid in range(2, full.njoints):
        name = full.names[jid]
        if name in joints:
            continue
        lock_ids.append(jid)
        if name in locked:
            j = full.joints[jid]
            if j.nq == 1:
                q_ref[j.idx_q] = locked[name]
            else:  # continuous: (cos, sin)
                q_ref[j.idx_q], q_ref[j.idx_q + 1] = np.cos(locked[name]), np.sin(locked[name])
    model = pin.buildReducedModel(full, lock_ids, q_ref)
    for f in req.get("added_frames", []):
        pid = model.getFrameId(f["parent"])
        assert pid < len(model.frames), f["parent"]
        parent = model.frames[pid]
        placement = pin.SE3(np.array(f["rotation"]).reshape(3, 3), np.array(f["translation"]))
        model.addFrame(pin.Frame(f["name"], parent.parentJoint, pid, parent.placement * placement, pin.FrameType.OP_FRAME))
    idx_q, nq_j, idx_v = [], [], []
    for name in joints:
        j = model.joints[model.getJointId(name)]
        assert j.nv == 1 and j.nq in (1, 2), name  # continuous joints: nq 2 (cos, sin)
        idx_q.append(j.idx_q)
        nq_j.append(j.nq)
        idx_v.append(j.idx_v)
    return model, (idx_q, nq_j), np.array(list(range(6)) + idx_v)


def q_to_pin(model, q, joints_q):
    out = np.zeros(model.nq)
    out[:7] = q[:7]
    for k, (iq, nq) in enumerate(zip(*joints_q, strict=True)):
        if nq == 1:
            out[iq] = q[7 + k]
        else:
            out[iq], out[iq + 1] = np.cos(q[7 + k]), np.sin(q[7 + k])
    return out


def v_to_pin(v, perm):
    out = np.zeros(len(v))
    out[perm] = v
    return out


def main():
    req = json.load(sys.stdin)
    model, idx_q, perm = build(req)
    data = model.createData()
    out = sys.stdout
    fids = {name: model.getFrameId(name) for name in req["frames"]}
    RF = {"lwa": pin.LOCAL_WORLD_ALIGNED, "local": pin.LOCAL, "world": pin.WORLD}

    def emit(key, arr):
        arr = np.asarray(arr, dtype=float).ravel()
        out.write(key + " " + " ".join(repr(float(x)) for x in arr) + "\n")

    emit("total_mass", [pin.computeTotalMass(model)])
    for i, cfg in enumerate(req["configs"]):
        out.write(f"config {i}\n")
        q = q_to_pin(model, np.array(cfg["q"]), idx_q)
        v = v_to_pin(np.array(cfg["v"]), perm)
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        emit("M", M[np.ix_(perm, perm)])
        emit("nle", pin.nonLinearEffects(model, data, q, v)[perm])
        emit("g", pin.computeGeneralizedGravity(model, data, q)[perm])
        emit("Jcom", pin.jacobianCenterOfMass(model, data, q)[:, perm])
        pin.centerOfMass(model, data, q, v)
        emit("com", data.com[0])
        emit("vcom", data.vcom[0])
        emit("Ag", pin.ccrba(model, data, q, v)[:, perm])
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, np.zeros(model.nv))
        emit("hg", data.hg.vector)
        emit("dhg", data.dhg.vector)
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        for name, fid in fids.items():
            pose = data.oMf[fid]
            emit(f"pos_{name}", pose.translation)
            emit(f"rot_{name}", pose.rotation)
            for rk, rf in RF.items():
                emit(f"J_{rk}_{name}", pin.getFrameJacobian(model, data, fid, rf)[:, perm])
                emit(f"vel_{rk}_{name}", pin.getFrameVelocity(model, data, fid, rf).vector)
            emit(f"jdotv_lwa_{name}", pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector)
            emit(f"jdotv_local_{name}", pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector)
            emit(f"jdotv_world_{name}", pin.getFrameAcceleration(model, data, fid, pin.WORLD).vector)
    out.flush()


if __name__ == "__main__":
    main()
