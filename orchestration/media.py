"""A run's media, rendered after the run: ``video.mp4`` (:mod:`orchestration.video`) and
``recording.rrd`` (:mod:`orchestration.recording`); several runs in parallel, one process per run
(each with its own offscreen GL context), at most `jobs` at once."""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def render_run(run_dir: str, video: bool = True, recording: bool = True) -> dict:
    """Renders one run folder; never raises: {"run_dir", "video", "recording", "errors", "seconds"}."""
    from .run_readme import write_run_readme
    out: dict = {"run_dir": run_dir, "video": None, "recording": None, "errors": [], "seconds": {}, "cpu_s": {}}
    pb = None
    t0, c0 = time.monotonic(), time.process_time()
    try:
        from .playback import Playback
        pb = Playback(Path(run_dir))
    except Exception as e:  # noqa: BLE001
        out["errors"].append(f"loading the run: {type(e).__name__}: {e}")
        video = recording = False
    out["seconds"]["load"], out["cpu_s"]["load"] = time.monotonic() - t0, time.process_time() - c0
    if video:
        t0, c0 = time.monotonic(), time.process_time()
        try:
            from .video import render_video
            out["video"] = str(render_video(Path(run_dir), playback=pb))
        except Exception as e:  # noqa: BLE001 - reported per run, the others go on
            out["errors"].append(f"video: {type(e).__name__}: {e}")
        out["seconds"]["video"], out["cpu_s"]["video"] = time.monotonic() - t0, time.process_time() - c0
    if recording:
        t0, c0 = time.monotonic(), time.process_time()
        try:
            from .recording import write_recording
            out["recording"] = str(write_recording(Path(run_dir), playback=pb))
        except Exception as e:  # noqa: BLE001
            out["errors"].append(f"recording: {type(e).__name__}: {e}")
        out["seconds"]["recording"], out["cpu_s"]["recording"] = time.monotonic() - t0, time.process_time() - c0
    try:
        write_run_readme(Path(run_dir))
    except OSError as e:
        out["errors"].append(f"README.txt: {e}")
    return out


def render_runs(run_dirs: list[Path], jobs: int = 2, video: bool = True, recording: bool = True,
                log: Callable[[str], None] = print) -> list[dict]:
    """render_run for each folder, `jobs` processes in parallel (spawned: a fresh GL context each)."""
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    t0 = time.monotonic()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, max(len(run_dirs), 1)), mp_context=ctx) as pool:
        res = list(pool.map(render_run, [str(d) for d in run_dirs], [video] * len(run_dirs),
                            [recording] * len(run_dirs)))
    for r in res:
        secs = ", ".join(f"{k} {v:.1f} s ({r['cpu_s'].get(k, 0.0):.1f} s CPU)" for k, v in r["seconds"].items())
        log(f"[{Path(r['run_dir']).name}] media: {secs}" + (f"; FAILED: {'; '.join(r['errors'])}" if r["errors"] else ""))
    log(f"media of {len(run_dirs)} runs in {time.monotonic() - t0:.1f} s ({jobs} in parallel)")
    return res
