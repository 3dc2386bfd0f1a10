"""README.txt of a run folder: one line per file it holds, saying what the file is."""

from __future__ import annotations

from pathlib import Path

FILES = {
    "README.txt": "this file",
    "scenario.json": "the scenario as run: push, gait, every FMU start value, LCM URL and prefix, FMU and simulator sha256",
    "summary.json": "the result: fell / fall time, adapted steps, max DCM error, push as applied, git commit, FMU sha256",
    "trace.csv": "every FMU output per communication step (0.01 s) + the push applied [SI units, world frame]",
    "lcm.log": "every LCM message of the run (lcm-logger; read with lcm.EventLog or lcm-logplayer)",
    "fmu.log": "the FMU's log messages",
    "simulator.log": "the icub-dynamics simulator node's output",
    "lcm-logger.log": "lcm-logger's output",
    "topview.png": "figure: footsteps (nominal, adapted, landed), CoM and DCM paths, push, seen from above",
    "dcm_zmp.png": "figure: DCM and ZMP, measured and desired, against time",
    "step_timing.png": "figure: per step, touch-down time and position change by the adaptation",
    "video.mp4": "video of the run (MuJoCo offscreen): robot, ground, footsteps (nominal grey, adapted green), push arrow",
    "recording.rrd": "interactive 3D recording (rerun): `python -m orchestration view THIS_FOLDER`",
}


def write_run_readme(run_dir: Path) -> Path:
    """(Re)writes run_dir/README.txt naming every file present."""
    run_dir = Path(run_dir)
    present = sorted(p.name for p in run_dir.iterdir() if p.is_file()) + ["README.txt"]
    lines = [f"Run folder {run_dir.name} (python -m orchestration; see orchestration/README.md)", ""]
    width = max(len(n) for n in present)
    for name in dict.fromkeys(present):
        lines.append(f"{name:<{width}}  {FILES.get(name, 'other file of the run')}")
    path = run_dir / "README.txt"
    path.write_text("\n".join(lines) + "\n")
    return path
