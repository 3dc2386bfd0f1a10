"""Reading a run's lcm.log (lcm-logger) with lcm.EventLog and the lcm-gen classes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lcm

from .lcm_msgs import walking


def sim_status_summary(log_path: Path, prefix: str) -> dict[str, Any]:
    """From SIM_STATUS: first fallen time [s] and reason, counts; from the log: messages per channel."""
    w = walking()
    status_ch = prefix + "SIM_STATUS"
    counts: dict[str, int] = {}
    first_fall: tuple[float, str] | None = None
    last = None
    log = lcm.EventLog(str(log_path), "r")
    try:
        for ev in log:
            counts[ev.channel] = counts.get(ev.channel, 0) + 1
            if ev.channel != status_ch:
                continue
            try:
                st = w.sim_status_t.decode(ev.data)
            except ValueError:
                continue
            last = st
            if st.fallen and first_fall is None:
                first_fall = (st.utime * 1e-6, st.fall_reason)
    finally:
        log.close()
    out: dict[str, Any] = {
        "channels": counts,
        "sim_fallen": first_fall is not None,
        "sim_fall_time_s": first_fall[0] if first_fall else None,
        "sim_fall_reason": first_fall[1] if first_fall else "",
    }
    if last is not None:
        out.update(sim_last_tick=int(last.tick), sim_rejected_commands=int(last.rejected_commands),
                   sim_wrong_tick_commands=int(last.wrong_tick_commands), sim_fault=last.fault)
    return out
