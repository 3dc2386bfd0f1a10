"""``video.mp4`` of a run (H.264, yuv420p), rendered offscreen with MuJoCo (Mesa EGL, software, no
display) from the robot states in its ``lcm.log``.

Each frame shows the robot (the URDF's visual meshes on the simulator's own MJCF), the checkered
ground, the footsteps (stance footsteps landed so far in the foot's colour, the pending next
footstep nominal in grey and adapted in green when it differs by > 1 mm) and, while it acts, the push
as an orange arrow ending at the pushed link (length 0.5 m per 50 N). The camera follows the pelvis.
Shadows, reflections and multisampling are off: that makes software rendering about 5x faster.
Encoding: the ffmpeg binary of the ``imageio-ffmpeg`` package.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .components import MissingComponent
from .playback import Playback

COLOURS = {"landed0": (0.12, 0.47, 0.71, 0.55), "landed1": (0.84, 0.15, 0.16, 0.55),
           "nominal": (0.55, 0.55, 0.55, 0.85), "adapted": (0.17, 0.63, 0.17, 0.95)}
ARROW_M_PER_N = 0.01  # drawn arrow length per push force [m/N]


def _add_box(mujoco, scene, fp, z: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    c, s = np.cos(fp.yaw), np.sin(fp.yaw)
    mat = np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0])
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_BOX, np.array([fp.half[0], fp.half[1], 0.002]),
                        np.array([fp.x, fp.y, z]), mat, np.asarray(rgba, dtype=np.float32))
    scene.ngeom += 1


def _add_arrow(mujoco, scene, tail, head, rgba=(1.0, 0.45, 0.0, 1.0)) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.asarray(rgba, dtype=np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.025, np.asarray(tail, float), np.asarray(head, float))
    scene.ngeom += 1


def render_video(run_dir: Path, out: Path | None = None, fps: int = 10, width: int = 640, height: int = 360,
                 log=None, playback: Playback | None = None, captions: bool = True) -> Path:
    """Writes run_dir/video.mp4 (or `out`) and returns its path. fps: frames per second of simulated time
    (the video plays in real time). width, height: pixels, even numbers. `playback`: the run already loaded.
    `captions`: draw the title, time, push and fall texts and the legend."""
    if width % 2 or height % 2 or width < 16 or height < 16:
        raise ValueError(f"video size must be even and >= 16 pixels, got {width} x {height}")
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise MissingComponent("video needs the imageio-ffmpeg package (requirements.txt): run `make setup`") from e
    from PIL import Image, ImageDraw, ImageFont

    t_wall, t_cpu = time.monotonic(), time.process_time()
    pb = playback or Playback(run_dir)
    mujoco, model = pb.mujoco, pb.model
    model.vis.quality.offsamples = 0
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    renderer = mujoco.Renderer(model, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 2.8, 225.0, -42.0
    s = pb.summary
    title = f"{s['scenario']}  (adaptation {'on' if s.get('adaptation') else 'off'})"
    try:
        font = ImageFont.load_default(size=15)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    out = Path(out) if out else Path(run_dir) / "video.mp4"
    writer = imageio_ffmpeg.write_frames(str(out), (width, height), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                         quality=7, macro_block_size=2, ffmpeg_log_level="error")
    writer.send(None)
    n = 0
    try:
        for tf in np.arange(pb.t[0], pb.t[-1] + 1e-9, 1.0 / fps):
            i = pb.state_index(tf)
            t = float(tf)  # frame time; the robot pose is the logged state nearest to it
            pb.set_state(i)
            cam.lookat[:] = [pb.base[i][0], pb.base[i][1], 0.3]
            renderer.update_scene(pb.data, cam)
            sc = renderer.scene
            sc.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            sc.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            for fp in pb.footprints(t):
                key = f"landed{fp.foot}" if fp.kind == "landed" else fp.kind
                _add_box(mujoco, sc, fp, {"landed": 0.002, "nominal": 0.004, "adapted": 0.006}[fp.kind], COLOURS[key])
            push = pb.push_at(t, min_show=0.3)
            if push is not None:
                link, f = push
                p = pb.data.xpos[model.body(link).id]
                _add_arrow(mujoco, sc, p - ARROW_M_PER_N * f, p)
            img = Image.fromarray(renderer.render())
            if not captions:
                writer.send(np.ascontiguousarray(np.asarray(img.convert("RGB"))).tobytes())
                n += 1
                continue
            d = ImageDraw.Draw(img)
            d.text((8, 6), title, fill=(255, 255, 255), font=font)
            d.text((8, 24), f"t = {t:5.2f} s", fill=(255, 255, 255), font=font)
            d.text((8, height - 22), "footsteps: grey nominal, green adapted, blue/red landed L/R", fill=(230, 230, 230),
                   font=font)
            if push is not None:
                d.text((8, 42), f"push {s['push_force_N']:.0f} N for {s['push']['duration_s']:.2f} s", fill=(255, 140, 0),
                       font=font)
            if s.get("fall_time_s") is not None and tf >= s["fall_time_s"] - float(s.get("time_offset_s", 0.0)):
                d.text((8, 60), "FALLEN", fill=(255, 60, 60), font=font)
            writer.send(np.ascontiguousarray(np.asarray(img.convert("RGB"))).tobytes())
            n += 1
    finally:
        writer.close()
        renderer.close()
    if log is not None:
        log(f"{out}: {n} frames {width}x{height} at {fps} fps in {time.monotonic() - t_wall:.1f} s "
            f"({time.process_time() - t_cpu:.1f} s CPU in this process)")
    return out
