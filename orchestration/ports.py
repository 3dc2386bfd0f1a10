"""One LCM URL per run: udpm on 239.255.76.67 with ttl=0 (never leaves this machine).

Port ranges: paper experiments 7800-7849, orchestration tests 7850-7899, sweeps 7900+."""

from __future__ import annotations

import re
from dataclasses import dataclass

GROUP = "239.255.76.67"
EXPERIMENTS_BASE, EXPERIMENTS_SIZE = 7800, 50
TESTS_BASE, TESTS_SIZE = 7850, 50
SWEEP_BASE, SWEEP_SIZE = 7900, 65535 - 7900 + 1


def lcm_url(port: int) -> str:
    """`udpm://239.255.76.67:PORT?ttl=0` — the only URL form this package uses."""
    if not isinstance(port, int) or not 1024 <= port <= 65535:
        raise ValueError(f"LCM port must be an integer in 1024..65535, got {port!r}")
    return f"udpm://{GROUP}:{port}?ttl=0"


def run_prefix(name: str) -> str:
    """Channel prefix of a run (`name/`, restricted to [A-Za-z0-9_-]): a second guard after the port."""
    clean = re.sub(r"[^A-Za-z0-9_-]", "_", name)[:48] or "run"
    return clean + "/"


@dataclass(frozen=True)
class PortAllocator:
    """Ports `base + index` for index in [0, size)."""

    base: int
    size: int

    def port(self, index: int) -> int:
        if not 0 <= index < self.size:
            raise ValueError(f"run index {index} outside the port range {self.base}..{self.base + self.size - 1}")
        p = self.base + index
        if p > 65535:
            raise ValueError(f"run index {index} gives port {p} > 65535")
        return p

    def url(self, index: int) -> str:
        return lcm_url(self.port(index))


EXPERIMENTS = PortAllocator(EXPERIMENTS_BASE, EXPERIMENTS_SIZE)
TESTS = PortAllocator(TESTS_BASE, TESTS_SIZE)
SWEEPS = PortAllocator(SWEEP_BASE, SWEEP_SIZE)
