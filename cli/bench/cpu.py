"""CPU seconds a process has used (user + system), for the benchmarks' per-message costs.

Wall-clock latency on a shared machine says how loaded it was as much as how costly
the code is; CPU time per message is the figure that compares across runs. Read
from ``/proc/PID/stat`` (Linux); elsewhere ``None`` and the figure is left out.
"""

from __future__ import annotations

import os
from pathlib import Path

_TICKS_PER_S = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def cpu_seconds(pid: int) -> float | None:
    """User plus system CPU seconds of ``pid`` so far, or ``None`` if it cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces
    fields = stat[stat.rindex(")") + 2 :].split()
    utime, stime = int(fields[11]), int(fields[12])  # fields 14 and 15 of proc(5)
    return (utime + stime) / _TICKS_PER_S


class CpuMeter:
    """CPU seconds of named processes over a window: ``start()``, then ``stop()``."""

    def __init__(self, pids: dict[str, list[int]]) -> None:
        self.pids = pids
        self._t0: dict[str, float | None] = {}

    def _now(self) -> dict[str, float | None]:
        totals: dict[str, float | None] = {}
        for name, pids in self.pids.items():
            values = [cpu_seconds(pid) for pid in pids]
            totals[name] = None if any(v is None for v in values) else sum(v or 0.0 for v in values)
        return totals

    def start(self) -> None:
        self._t0 = self._now()

    def stop(self) -> dict[str, float | None]:
        """CPU seconds each name used since ``start()`` (``None`` where unreadable)."""
        now = self._now()
        used: dict[str, float | None] = {}
        for name, t0 in self._t0.items():
            t1 = now.get(name)
            used[name] = None if t0 is None or t1 is None else round(t1 - t0, 3)
        return used
