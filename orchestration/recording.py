"""``recording.rrd`` of a run: an interactive 3D recording for the rerun viewer (rerun-sdk).

Entities (world frame, z up, metres; timeline ``sim_time`` [s] = the simulator's time):
* ``world/robot/<body>``: the body's pose (Transform3D from the logged robot states, every
  1/`rate` s); below it ``.../visual_k``: the URDF's visual mesh (static Mesh3D and its offset);
* ``world/com``, ``world/dcm``, ``world/zmp``: measured (points) and desired (``.../desired``)
  CoM, DCM, ZMP from the trace (ZMP/DCM on the ground, z = 0); ``world/paths/...``: their paths so far;
* ``world/footsteps/{landed,nominal,adapted}``: sole rectangles (Boxes3D), as in the video;
* ``world/push``: the push as an arrow ending at the pushed link (0.01 m per N) while it acts;
* ``plots/dcm_error``, ``plots/push_force``: scalar time series [m], [N].

:func:`open_or_print` starts the viewer when there is a display, else prints the command.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .components import MissingComponent
from .playback import Playback
from .video import ARROW_M_PER_N

RRD_NAME = "recording.rrd"
COLOURS = {"landed": (60, 110, 200, 140), "nominal": (150, 150, 150, 200), "adapted": (40, 170, 40, 230)}


def _quat_xyzw(wxyz) -> list[float]:
    w, x, y, z = (float(v) for v in wxyz)
    return [x, y, z, w]


def write_recording(run_dir: Path, out: Path | None = None, rate: float = 25.0, log=None,
                    playback: Playback | None = None) -> Path:
    """Writes run_dir/recording.rrd (or `out`); `rate`: robot poses per second of simulated time;
    `playback`: the run already loaded."""
    try:
        import rerun as rr
    except ImportError as e:
        raise MissingComponent("the recording needs the rerun-sdk package (requirements.txt): run `make setup`") from e
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"recording rate must be > 0 per s, got {rate}")
    t_wall = time.monotonic()
    pb = playback or Playback(run_dir)
    m = pb.model
    out = Path(out) if out else Path(run_dir) / RRD_NAME
    rec = rr.RecordingStream("icub_push_recovery", recording_id=pb.summary.get("scenario", Path(run_dir).name))
    rec.save(str(out))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    # meshes: static, under their body
    bodies = sorted({int(m.geom_bodyid[g]) for g in range(m.ngeom) if m.geom_group[g] == 1 and m.geom_type[g] == 7})
    body_name = {b: m.body(b).name for b in bodies}
    for g in range(m.ngeom):
        if m.geom_group[g] != 1 or m.geom_type[g] != 7:  # mjGEOM_MESH visuals only
            continue
        mid = int(m.geom_dataid[g])
        va, vn = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        fa, fn = int(m.mesh_faceadr[mid]), int(m.mesh_facenum[mid])
        path = f"world/robot/{body_name[int(m.geom_bodyid[g])]}/{m.geom(g).name}"
        rec.log(path, rr.Transform3D(translation=m.geom_pos[g].tolist(), quaternion=_quat_xyzw(m.geom_quat[g])),
                static=True)
        rec.log(path, rr.Mesh3D(vertex_positions=np.asarray(m.mesh_vert[va:va + vn], dtype=np.float32),
                                triangle_indices=np.asarray(m.mesh_face[fa:fa + fn], dtype=np.uint32),
                                albedo_factor=(190, 190, 198, 255)), static=True)
    # robot poses
    for tf in np.arange(pb.t[0], pb.t[-1] + 1e-9, 1.0 / rate):
        i = pb.state_index(tf)
        pb.set_state(i)
        rec.set_time("sim_time", duration=float(pb.t[i]))
        for b in bodies:
            rec.log(f"world/robot/{body_name[b]}", rr.Transform3D(translation=pb.data.xpos[b].tolist(),
                                                                   quaternion=_quat_xyzw(pb.data.xquat[b])))
    # trace: CoM, DCM, ZMP, footsteps, push (every trace row, 0.01 s)
    tr = pb.trace
    last_fp: dict[str, tuple] = {}
    fall = pb.summary.get("fall_time_s")
    push_shown = False
    for k, ts in enumerate(pb.trace_sim_time):
        if not np.isfinite(ts):
            continue
        rec.set_time("sim_time", duration=float(ts))
        for name, z_meas in (("com", tr.get("com.measured.z")), ("dcm", None), ("zmp", None)):
            if f"{name}.measured.x" not in tr:
                continue
            zm = float(z_meas[k]) if z_meas is not None else 0.0
            rec.log(f"world/{name}", rr.Points3D([[tr[f"{name}.measured.x"][k], tr[f"{name}.measured.y"][k], zm]],
                                                 radii=0.015, colors=[(20, 20, 20) if name == "com" else
                                                                      (150, 60, 200) if name == "dcm" else (230, 120, 0)]))
            if f"{name}.desired.x" in tr:
                zd = float(tr[f"{name}.desired.z"][k]) if f"{name}.desired.z" in tr else 0.0
                rec.log(f"world/{name}/desired", rr.Points3D([[tr[f"{name}.desired.x"][k], tr[f"{name}.desired.y"][k], zd]],
                                                             radii=0.01, colors=[(120, 120, 120)]))
        if "dcm.measured.x" in tr and "dcm.desired.x" in tr:
            err = float(np.hypot(tr["dcm.measured.x"][k] - tr["dcm.desired.x"][k], tr["dcm.measured.y"][k] - tr["dcm.desired.y"][k]))
            rec.log("plots/dcm_error", rr.Scalars(err))
        fps = pb.footprints(float(ts))
        for kind in ("landed", "nominal", "adapted"):
            sel = [f for f in fps if f.kind == kind]
            key = tuple((round(f.x, 5), round(f.y, 5), round(f.yaw, 5)) for f in sel)
            if last_fp.get(kind) == key:
                continue
            last_fp[kind] = key
            if sel:
                rec.log(f"world/footsteps/{kind}", rr.Boxes3D(
                    centers=[[f.x, f.y, 0.002] for f in sel], half_sizes=[[f.half[0], f.half[1], 0.002] for f in sel],
                    quaternions=[rr.Quaternion(xyzw=[0.0, 0.0, np.sin(f.yaw / 2), np.cos(f.yaw / 2)]) for f in sel],
                    colors=[COLOURS[kind]] * len(sel), fill_mode="solid"))
            else:
                rec.log(f"world/footsteps/{kind}", rr.Clear(recursive=False))
        push = pb.push_at(float(ts))
        if push is not None:
            link, f = push
            i = pb.state_index(float(ts))
            pb.set_state(i)
            p = pb.data.xpos[m.body(link).id]
            rec.log("world/push", rr.Arrows3D(origins=[(p - ARROW_M_PER_N * f).tolist()],
                                              vectors=[(ARROW_M_PER_N * f).tolist()], colors=[(255, 120, 0)], radii=0.012))
            push_shown = True
        elif push_shown:
            rec.log("world/push", rr.Clear(recursive=False))
            push_shown = False
        pf = tr.get("push.fx")
        if pf is not None:
            rec.log("plots/push_force", rr.Scalars(float(np.linalg.norm([tr["push.fx"][k], tr["push.fy"][k], tr["push.fz"][k]]))))
        if fall is not None and abs(float(tr["time"][k]) - fall) < 0.5 * 0.01 + 1e-9:
            rec.log("events", rr.TextLog(f"fallen at t = {fall:.2f} s", level="WARN"))
    rec.flush()
    rec.disconnect()
    if log is not None:
        log(f"{out}: {out.stat().st_size / 1e6:.1f} MB in {time.monotonic() - t_wall:.1f} s")
    return out


def viewer_command(rrd: Path) -> list[str]:
    """The rerun viewer of this environment (`rerun` next to the Python executable, else on PATH)."""
    exe = Path(sys.executable).parent / "rerun"
    return [str(exe) if exe.is_file() else (shutil.which("rerun") or "rerun"), str(rrd)]


def open_or_print(run_dir: Path, rebuild: bool = False, display: str | None = None) -> tuple[Path, bool]:
    """Writes the run's recording when missing (or `rebuild`); with a display ($DISPLAY or
    $WAYLAND_DISPLAY) starts the viewer on it, else prints the file and the viewer command.
    Returns (rrd path, viewer started)."""
    rrd = Path(run_dir) / RRD_NAME
    if rebuild or not rrd.is_file():
        write_recording(run_dir, log=print)
    cmd = viewer_command(rrd)
    display = display if display is not None else (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if display:
        subprocess.Popen(cmd, stdin=subprocess.DEVNULL, start_new_session=True)
        print(f"opened {rrd} in the rerun viewer: {' '.join(cmd)}")
        return rrd, True
    print(f"no display ($DISPLAY / $WAYLAND_DISPLAY unset): recording written to {rrd}\n"
          f"open it where there is a display with:\n  {' '.join(cmd)}\n"
          f"or in a browser:\n  {cmd[0]} --web-viewer {rrd}")
    return rrd, False
