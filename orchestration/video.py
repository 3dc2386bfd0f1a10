"""Stretch: a GIF of a run, rendered offscreen with MuJoCo (EGL) from the trajectory in its lcm.log.

The model is the simulator's own MJCF (``icub-dynamics --print-mjcf``, same URDF) with the URDF's
visual meshes (STL) added as non-colliding geoms; each frame sets qpos from the logged
ROBOT_STATE nearest in time (base pose + 23 joints by name) and draws the push as an arrow on the
pushed link while it acts. Needs the ``mujoco`` Python package (not in requirements.txt: see
README); without it :func:`render_video` raises MissingComponent saying so.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from . import components
from .components import MissingComponent
from .lcm_msgs import walking

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen; must be set before mujoco is first imported


def _rpy_to_quat(r: float, p: float, y: float) -> tuple[float, float, float, float]:
    """URDF rpy (R = Rz(y) Ry(p) Rx(r)) -> unit quaternion (w, x, y, z)."""
    cr, sr, cp, sp, cy, sy = math.cos(r / 2), math.sin(r / 2), math.cos(p / 2), math.sin(p / 2), math.cos(y / 2), math.sin(y / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def model_xml(urdf: Path, simulator: Path) -> str:
    """The simulator's MJCF with the URDF visual meshes attached to their bodies."""
    mjcf = subprocess.run([str(simulator), "--print-mjcf", "--urdf", str(urdf)], check=True, capture_output=True,
                          text=True).stdout
    root = ET.fromstring(mjcf)
    comp = root.find("compiler")
    if comp is not None:
        comp.set("discardvisual", "false")
    bodies = {b.get("name"): b for b in root.iter("body")}
    asset = root.find("asset")
    if asset is None:
        asset = ET.SubElement(root, "asset")
    package_root = urdf.resolve().parents[2]  # .../share/iCub/robots/X/model.urdf -> .../share/iCub
    names: dict[str, str] = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        body = bodies.get(link.get("name"))
        if body is None:
            continue
        for k, vis in enumerate(link.findall("visual")):
            mesh = vis.find("geometry/mesh")
            if mesh is None:
                continue
            fn = mesh.get("filename", "")
            path = package_root / fn.split("package://iCub/", 1)[1] if fn.startswith("package://iCub/") else Path(fn)
            if not path.is_file():
                continue
            key = f"{path}|{mesh.get('scale', '1 1 1')}"
            if key not in names:
                names[key] = f"vis{len(names)}"
                ET.SubElement(asset, "mesh", name=names[key], file=str(path), scale=mesh.get("scale", "1 1 1"))
            o = vis.find("origin")
            xyz = o.get("xyz", "0 0 0") if o is not None else "0 0 0"
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            ET.SubElement(body, "geom", name=f"visual_{link.get('name')}_{k}", type="mesh", mesh=names[key], pos=xyz,
                          quat=" ".join(repr(q) for q in _rpy_to_quat(*rpy)), contype="0", conaffinity="0",
                          group="1", rgba="0.75 0.75 0.78 1")
    # rendering only: lights and a checkered floor (no effect on any simulated quantity)
    vis = root.find("visual")
    if vis is None:
        vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "headlight", ambient="0.45 0.45 0.45", diffuse="0.6 0.6 0.6", specular="0.1 0.1 0.1")
    ET.SubElement(asset, "texture", name="floor_tex", type="2d", builtin="checker", rgb1="0.42 0.46 0.50",
                  rgb2="0.30 0.33 0.37", width="512", height="512")
    ET.SubElement(asset, "material", name="floor_mat", texture="floor_tex", texrepeat="20 20", reflectance="0.05")
    for g in root.iter("geom"):
        if g.get("name") == "ground":
            g.set("material", "floor_mat")
            g.set("size", "10 10 0.05")
    return ET.tostring(root, encoding="unicode")


def _states(log_path: Path, prefix: str):
    import lcm
    w = walking()
    times, base, quat, joints, names = [], [], [], [], None
    log = lcm.EventLog(str(log_path), "r")
    try:
        for ev in log:
            if ev.channel == prefix + "ROBOT_STATE":
                s = w.robot_state_t.decode(ev.data)
                times.append(s.sim_time)
                base.append(s.base_position)
                quat.append(s.base_orientation)
                joints.append(s.joint_positions)
            elif names is None and ev.channel == prefix + "SIM_STATUS":
                names = list(w.sim_status_t.decode(ev.data).joint_names)
    finally:
        log.close()
    if not times or names is None:
        raise ValueError(f"{log_path}: no ROBOT_STATE/SIM_STATUS on prefix {prefix!r}")
    order = np.argsort(times, kind="stable")
    return (np.asarray(times)[order], np.asarray(base)[order], np.asarray(quat)[order], np.asarray(joints)[order], names)


def render_video(run_dir: Path, out: Path | None = None, fps: int = 20, width: int = 480, height: int = 360) -> Path:
    """Writes run_dir/video.gif (or `out`) and returns its path."""
    try:
        import mujoco
    except ImportError as e:
        raise MissingComponent("video needs the mujoco Python package: .venv/bin/python -m pip install mujoco") from e
    from PIL import Image, ImageDraw

    run_dir = Path(run_dir)
    meta = json.loads((run_dir / "scenario.json").read_text())
    summary = json.loads((run_dir / "summary.json").read_text())
    prefix = meta["lcm_prefix"]
    t, base, quat, q, names = _states(run_dir / "lcm.log", prefix)
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "icub_visual.xml"
        xml.write_text(model_xml(components.check_urdf(), components.check_simulator()))
        model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    adr = [model.joint(n).qposadr[0] for n in names]
    free = model.joint(0).qposadr[0]
    renderer = mujoco.Renderer(model, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 2.2, 200.0, -15.0
    push = summary.get("push")
    title = f"{summary['scenario']}  (adaptation {'on' if summary.get('adaptation') else 'off'})"
    frames = []
    for tf in np.arange(t[0], t[-1] + 1e-9, 1.0 / fps):
        i = min(int(np.searchsorted(t, tf)), len(t) - 1)
        data.qpos[free:free + 3] = base[i]
        data.qpos[free + 3:free + 7] = quat[i]
        data.qpos[adr] = q[i]
        mujoco.mj_kinematics(model, data)
        cam.lookat[:] = [base[i][0], base[i][1], 0.45]
        renderer.update_scene(data, cam)
        active = push is not None and push["start_s"] <= t[i] < push["start_s"] + max(push["duration_s"], 0.15)
        if active:
            sc = renderer.scene
            if sc.ngeom < sc.maxgeom:
                p = data.xpos[model.body(push["link"]).id]
                f = np.asarray(push["force_world_N"])
                tail = p - 0.35 * f / max(np.linalg.norm(f), 1e-9)
                g = sc.geoms[sc.ngeom]
                mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                                    np.array([1.0, 0.45, 0.0, 1.0], dtype=np.float32))
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.02, tail, p)
                sc.ngeom += 1
        img = Image.fromarray(renderer.render())
        d = ImageDraw.Draw(img)
        d.text((8, 6), title, fill=(255, 255, 255))
        d.text((8, 20), f"t = {t[i]:5.2f} s", fill=(255, 255, 255))
        if active:
            d.text((8, 34), f"push {summary['push_force_N']:.0f} N, {push['duration_s']:.2f} s", fill=(255, 140, 0))
        if summary.get("fall_time_s") is not None and t[i] >= summary["fall_time_s"]:
            d.text((8, 48), "FALLEN", fill=(255, 60, 60))
        frames.append(img.convert("P", palette=Image.ADAPTIVE, colors=128))
    renderer.close()
    out = Path(out) if out else run_dir / "video.gif"
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0, optimize=True)
    return out
