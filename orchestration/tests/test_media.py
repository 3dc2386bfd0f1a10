"""What people look at: video.mp4, recording.rrd, `view`, report.html in headless chromium,
README.txt, --version. One short run of the C test double (it holds the posture in lockstep with
the real simulator; it does not walk) with a world-frame push at 0.5 s gives the run folder.
Ports 7690-7699."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestration import plots, provenance, run
from orchestration.scenario import Push

from .test_end_to_end import double_fmu, double_scenario  # noqa: F401 - fixture

ROOT = Path(__file__).resolve().parents[2]
PORT = 7690
CHROMIUM = shutil.which("chromium")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


@pytest.fixture(scope="module")
def run_dir(double_fmu, tmp_path_factory):  # noqa: F811
    out = tmp_path_factory.mktemp("media") / "pushed_double"
    old = os.environ.get("WALKING_FMU")
    os.environ["WALKING_FMU"] = str(double_fmu)
    try:
        run.run_scenario(double_scenario("pushed_double", stop_time=1.5,
                                         push=Push(force=60.0, direction_deg=90.0, start_time=0.5, duration=0.2,
                                                   frame="world")), out, PORT, log=lambda m: None)
    finally:
        if old is None:
            os.environ.pop("WALKING_FMU", None)
        else:
            os.environ["WALKING_FMU"] = old
    return out


def _frames(path: Path, size):
    import imageio_ffmpeg
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    assert tuple(meta["size"]) == size
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(size[1], size[0], 3) for f in gen]
    return meta, frames


def _orange(img: np.ndarray) -> int:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return int(((r > 200) & (g > 70) & (g < 170) & (b < 70)).sum())


def test_summary_has_git_commit_and_fmu_sha256_and_the_folder_a_readme(run_dir, double_fmu):  # noqa: F811
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["fmu_sha256"] == provenance.sha256_file(double_fmu)
    assert s["git_commit"] == provenance.git_commit(ROOT)["git_commit"] and len(s["git_commit"]) == 40
    readme = (run_dir / "README.txt").read_text()
    for f in run_dir.iterdir():
        assert f"\n{f.name} " in readme, f"README.txt does not name {f.name}"


def test_video_shows_the_push_arrow_only_while_it_acts(run_dir):
    from orchestration.video import render_video
    mp4 = render_video(run_dir, fps=10, width=320, height=180, captions=False)  # the push caption is orange too
    meta, frames = _frames(mp4, (320, 180))
    assert meta["fps"] == 10 and 14 <= len(frames) <= 16  # 1.5 s at 10 fps
    orange = [_orange(f) for f in frames]
    during = orange[5:7]   # t = 0.5, 0.6 s: the push acts (0.5 .. 0.7 s)
    before = orange[:4]
    after = orange[-3:]    # t >= 1.2 s: arrow gone (shown at least 0.3 s)
    assert min(during) > 30 and max(before) == 0 and max(after) == 0, orange
    assert frames[0].std() > 10, "the frame is not blank"


def test_recording_holds_the_robot_meshes_and_the_timeline(run_dir):
    from orchestration.recording import viewer_command, write_recording
    rrd = write_recording(run_dir, out=run_dir / "test.rrd")
    rerun = viewer_command(rrd)[0]
    v = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert v.returncode == 0, v.stderr
    p = subprocess.run([rerun, "rrd", "print", "--verbose", str(rrd)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    text = p.stdout + p.stderr
    # the test double outputs CoM, footsteps (not walking: constant) and no DCM/ZMP
    for entity in ("world/robot/root_link", "world/robot/l_foot", "world/com", "world/footsteps/nominal",
                   "world/push", "plots/push_force"):
        assert entity in text, f"{entity} missing from the recording"
    assert "@Mesh3D:vertex_positions" in text and "@Mesh3D:triangle_indices" in text
    import re
    moving = [int(n) for n in re.findall(r"with (\d+) rows \([^)]*\) - /world/robot/root_link - data columns: "
                                         r"\[/world/robot/root_link@Transform3D", text)]
    assert sum(moving) >= 25, f"the pelvis pose should be logged over time (25 per s for 1.5 s): {moving}"
    (run_dir / "test.rrd").unlink()


def test_view_without_a_display_writes_the_recording_and_prints_the_command(run_dir):
    env = {k: v for k, v in _env().items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "orchestration", "view", str(run_dir)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (run_dir / "recording.rrd").is_file()
    assert "no display" in r.stdout and f"rerun {run_dir / 'recording.rrd'}" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "orchestration", "view", str(run_dir / "nope")], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "nope: no such run folder or log file" in bad.stderr


def test_version(tmp_path):
    r = subprocess.run([sys.executable, "-m", "orchestration", "--version"], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    assert r.stdout.startswith(f"orchestration {provenance.__version__}\n")
    assert provenance.git_commit(ROOT)["git_commit"] in r.stdout and "mujoco 3.3.7" in r.stdout


def _chromium(url: str, tmp: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={tmp}", "--virtual-time-budget=10000",
                           *extra, url], capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (make deps installs it)")
def test_report_page_in_headless_chromium_has_every_image_and_video(run_dir, tmp_path):
    from orchestration.report_html import write_report
    from orchestration.video import render_video
    render_video(run_dir, fps=5, width=160, height=96)
    cells = [{"direction_deg": d, "phase": 0.5, "adaptation": a, "max_survived_N": 40.0 if a else 20.0,
              "smallest_fall_N": 60.0} for d in (0.0, 90.0, 180.0, -90.0) for a in (True, False)]
    sweep_dir = tmp_path / "results" / "sweep"
    sweep_dir.mkdir(parents=True)
    (sweep_dir / "capability.csv").write_text("made by the test\n")
    plots.capability_polar(cells, sweep_dir / "capability_polar.png", title="test", duration_s=0.1)
    out = tmp_path / "results"
    runs = []
    for name in ("a", "b"):  # two copies of the run side by side
        shutil.copytree(run_dir, out / name)
        runs.append(out / name)
    page = write_report(out, runs, commands=["make experiments"], sweep_dirs=[sweep_dir])
    shot = tmp_path / "report.png"
    r = _chromium(page.as_uri(), tmp_path / "profile1", f"--screenshot={shot}", "--window-size=1600,2000")
    assert r.returncode == 0 and shot.stat().st_size > 20_000, r.stderr[-2000:]
    dom = _chromium(page.as_uri(), tmp_path / "profile2", "--dump-dom").stdout
    assert 'data-missing-media="none"' in dom, dom[:400]
    assert 'data-images="7"' in dom and 'data-videos="2"' in dom  # 2 x 3 figures + polar plot; 2 videos
    # the check can fail: a missing figure and a missing video are reported
    (out / "b" / "dcm_zmp.png").unlink()
    (out / "b" / "video.mp4").unlink()
    (out / "b" / "video.mp4").write_bytes(b"not a video")
    dom = _chromium(page.as_uri(), tmp_path / "profile3", "--dump-dom").stdout
    assert "b/dcm_zmp.png" in dom.split("data-missing-media=")[1].split(">")[0]
    assert "b/video.mp4" in dom.split("data-missing-media=")[1].split(">")[0]
