"""Orchestration of the push-recovery experiments: the walking-controller FMU (fmpy) in lockstep
with the `icub-dynamics` simulator node over LCM.

Entry point: ``python -m orchestration --help`` (subcommands ``experiments``, ``run``, ``sweep``,
``check``, ``replot``, ``video``, ``view``, ``report``). Modules:

* :mod:`orchestration.components` — where the simulator, the FMU, the URDF and lcm-logger are,
  and what to run when one is missing;
* :mod:`orchestration.ports` — one LCM udpm port (and channel prefix) per run;
* :mod:`orchestration.processes` — child processes in their own process group, always stopped;
* :mod:`orchestration.scenario` — push and gait description of one run;
* :mod:`orchestration.run` — one run: simulator + lcm-logger + ``fmpy.simulate_fmu`` -> run folder;
* :mod:`orchestration.analysis` — trace columns, footsteps, summary figures;
* :mod:`orchestration.plots` — PNG figures;
* :mod:`orchestration.sweep` — Dask sweeps and the capability map;
* :mod:`orchestration.experiments` — the paper's four runs and the text report;
* :mod:`orchestration.probe` — simulator-only lockstep probe (no controller) for process/port tests;
* :mod:`orchestration.playback`, :mod:`orchestration.video`, :mod:`orchestration.recording`, :mod:`orchestration.media` — video.mp4 and recording.rrd of a run;
* :mod:`orchestration.report_html` — results/report.html; :mod:`orchestration.run_readme` — README.txt of a run folder;
* :mod:`orchestration.bundle` — what a cluster task carries (components by content hash) and returns (artefacts);
* :mod:`orchestration.provenance` — version, git commit, content hashes.
"""
from .provenance import __version__  # noqa: E402,F401
