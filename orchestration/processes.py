"""Child processes (simulator node, lcm-logger) that never outlive the orchestration.

Each child starts in its own process group (``start_new_session``) and, on Linux, gets
``PR_SET_PDEATHSIG = SIGKILL`` so it dies even when this process is killed with SIGKILL.
:func:`stop` sends SIGINT/SIGTERM to the group, waits with a timeout, then SIGKILL. Every live
child is registered: :func:`stop_all` runs at exit (``atexit``) and on SIGINT/SIGTERM
(:func:`install_signal_handlers`, which turns SIGTERM into SystemExit so ``finally`` blocks run).
"""

from __future__ import annotations

import atexit
import ctypes
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import IO

_LIVE: dict[int, Child] = {}
_LOCK = threading.Lock()
_PR_SET_PDEATHSIG = 1


def _preexec() -> None:  # runs in the child between fork and exec
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except OSError:
            pass


class Child:
    """A started child process and its output file."""

    def __init__(self, name: str, argv: Sequence[str], log_path: Path | None, cwd: Path | None = None,
                 stop_signal: int = signal.SIGTERM):
        self.name = name
        self.argv = [str(a) for a in argv]
        self.log_path = log_path
        self.stop_signal = stop_signal
        self._log: IO[bytes] | None = open(log_path, "wb") if log_path else None
        try:
            self.proc = subprocess.Popen(
                self.argv, cwd=cwd, stdin=subprocess.DEVNULL,
                stdout=self._log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                start_new_session=True, preexec_fn=_preexec)
        except OSError:
            if self._log:
                self._log.close()
            raise
        with _LOCK:
            _LIVE[self.proc.pid] = self

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output_tail(self, n: int = 15) -> str:
        if not self.log_path or not self.log_path.exists():
            return ""
        lines = self.log_path.read_text(errors="replace").splitlines()
        return "\n".join(lines[-n:])

    def stop(self, grace: float = 3.0) -> int | None:
        """Stops the process group: `stop_signal`, wait `grace` s, SIGKILL. Returns the exit code."""
        try:
            if self.proc.poll() is None:
                _signal_group(self.proc.pid, self.stop_signal)
                try:
                    self.proc.wait(timeout=grace)
                except subprocess.TimeoutExpired:
                    _signal_group(self.proc.pid, signal.SIGKILL)
                    self.proc.wait(timeout=5.0)
            return self.proc.returncode
        finally:
            with _LOCK:
                _LIVE.pop(self.proc.pid, None)
            if self._log:
                self._log.close()
                self._log = None


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)  # the child leads its own group (start_new_session)
    except ProcessLookupError:
        pass


def live_children() -> list[Child]:
    with _LOCK:
        return list(_LIVE.values())


def stop_all() -> None:
    """Stops every child still registered (exit, signal)."""
    for child in live_children():
        try:
            child.stop(grace=2.0)
        except Exception as e:  # noqa: BLE001 - cleanup must go on with the others
            print(f"orchestration: could not stop {child.name} (pid {child.pid}): {e}", file=sys.stderr)


atexit.register(stop_all)


def _on_signal(signum, frame):  # noqa: ANN001
    stop_all()
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


def install_signal_handlers() -> None:
    """SIGINT/SIGTERM stop every child, then raise (KeyboardInterrupt / SystemExit). Main thread only."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_signal)
        signal.signal(signal.SIGTERM, _on_signal)
