"""The simulator's fixed-step clock: as fast as the CPU allows, or paced to the wall clock.

Simulated time is ``steps * dt_s`` (an integer count, so 10^6 steps do not drift).
Headless, ``tick`` returns at once. Paced, ``tick`` sleeps until the wall clock
reaches ``anchor_wall + (t - anchor_t) / speed``; a simulation that falls more
than ``max_lag_s`` behind (a slow frame, a debugger) is re-anchored instead of
racing to catch up, so the demo never fast-forwards in a burst.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

DEFAULT_DT_S = 0.01  # [s] 100 Hz physics
RTF_WINDOW_TICKS = 100  # ticks over which real_time_factor is measured


class SimClock:
    def __init__(
        self,
        dt_s: float = DEFAULT_DT_S,
        *,
        paced: bool = False,
        speed: float = 1.0,
        max_lag_s: float = 0.25,
        wall: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not 1e-4 <= dt_s <= 0.1:
            raise ValueError(f"dt_s: {dt_s} s is outside 0.0001..0.1 s")
        self.dt_s = dt_s
        self.steps = 0
        self.max_lag_s = max_lag_s
        self._wall = wall
        self._sleep = sleep
        self._history: deque[tuple[float, float]] = deque(maxlen=RTF_WINDOW_TICKS)
        self.paced = False
        self.speed = 1.0
        self.set_pace(paced=paced, speed=speed)

    @property
    def t_s(self) -> float:
        return self.steps * self.dt_s

    def set_pace(self, *, paced: bool, speed: float = 1.0) -> None:
        """Switch between headless and paced (``speed`` x real time); re-anchors."""
        if speed <= 0.0:
            raise ValueError(f"speed: {speed} must be positive")
        self.paced, self.speed = paced, speed
        self._anchor_wall, self._anchor_t = self._wall(), self.t_s
        self._history.clear()
        self._history.append((self._anchor_wall, self._anchor_t))

    def tick(self) -> float:
        """Advance one step (sleeping first when paced); returns the new time."""
        self.steps += 1
        t = self.t_s
        if self.paced:
            target = self._anchor_wall + (t - self._anchor_t) / self.speed
            delay = target - self._wall()
            if delay > 0.0:
                self._sleep(delay)
            elif -delay > self.max_lag_s:
                self._anchor_wall, self._anchor_t = self._wall(), t
        self._history.append((self._wall(), t))
        return t

    def real_time_factor(self) -> float:
        """Simulated seconds per wall second over the last ticks (inf if no wall time passed)."""
        (w0, t0), (w1, t1) = self._history[0], self._history[-1]
        if w1 <= w0:
            return float("inf") if t1 > t0 else 0.0
        return (t1 - t0) / (w1 - w0)
