"""A watchdog beside the control loop: if the loop stops feeding it, the wheels stop.

The control loop calls ``feed()`` every tick. A daemon thread checks every
quarter of the timeout; once ``timeout_s`` passes without a feed it commands zero
wheel speeds itself (the motor controllers then brake at their own limit) and
counts a trip. The loop sees ``take_trip()`` on its next tick and restarts its
motion plans from standstill. The thread never drives: it can only stop.

``clock`` is the robot's time (``RobotAgent`` passes ``Hardware.now_s``): on a
real robot the wall clock, on a simulated one the world's clock, which stands
still when the process is descheduled, so a loaded CPU never cuts the wheels of
a robot that is not moving without control (a cut while towing can tear the
casters out of the pads).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from robot_agent.hardware import Hardware


class ControlWatchdog:
    def __init__(
        self,
        hardware: Hardware,
        *,
        timeout_s: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if timeout_s <= 0:
            raise ValueError(f"timeout_s must be positive, got {timeout_s}")
        self._hw = hardware
        self.timeout_s = timeout_s
        self._clock = clock
        self._last_feed = clock()
        self._lock = threading.Lock()
        self._tripped = False
        self.trips = 0
        self.longest_stall_s = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def feed(self) -> None:
        with self._lock:
            now = self._clock()
            self.longest_stall_s = max(self.longest_stall_s, now - self._last_feed)
            self._last_feed = now

    def check(self) -> bool:
        """Stop the wheels if the loop is overdue; True if this call tripped it."""
        with self._lock:
            overdue = self._clock() - self._last_feed > self.timeout_s
            if not overdue or self._tripped:
                return False
            self._tripped = True
            self.trips += 1
        self._hw.set_wheel_speeds(np.zeros(4))
        return True

    def take_trip(self) -> bool:
        """True once after a trip (the loop should restart its motion from rest)."""
        with self._lock:
            tripped, self._tripped = self._tripped, False
            return tripped

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="control-watchdog", daemon=True)
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def _run(self) -> None:
        while not self._stop.wait(self.timeout_s / 4.0):
            self.check()
