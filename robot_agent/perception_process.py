"""The lane pipeline in a child process, so vision and control use two cores.

One Python interpreter runs one thread at a time: a vision worker THREAD overlaps
only the OpenCV calls that release the GIL, and the pipeline's Python (colour
palette, centreline tracing, waypoints) takes turns with the control loop's. A
robot's computer has several cores, so the agent may run its ``LanePerception`` in
a process of its own (``AgentSettings.perception_process``):

    control thread --frame--> perception thread (camera read / render, copy into
    shared memory) --slot--> vision process (BEV ... waypoints) --observation--> due

Frames cross in a ring of shared-memory slots (a 640 x 480 frame is 0.9 MB: a copy,
not a pickle); the observation comes back pickled (the BEV image and mask, about
80 kB). The child keeps the pipeline's frame-to-frame state, and one child serves
the frames and ``reset`` calls in the order they were made, so the observations
are the ones the in-process pipeline would give, byte for byte.
"""

from __future__ import annotations

import multiprocessing
import os
import weakref
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from protocol.robot import CameraSpec
from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings

SLOTS = 4  # frames that may be in flight at once (the queue holds at most latency / period + 1)

_worker: tuple[LanePerception, shared_memory.SharedMemory, np.ndarray] | None = None


class ProcessLanePerception(LanePerception):
    """A ``LanePerception`` whose frames are processed in a child process.

    ``submit`` hands a frame over and returns at once; ``process`` waits for it. The
    parent's own pipeline object is never run: its fields serve only those who read
    the settings and the BEV grid.
    """

    def __init__(self, camera: CameraSpec, settings: VisionSettings | None = None) -> None:
        super().__init__(camera, settings)
        shape = (camera.height_px, camera.width_px, 3)
        self._shm = shared_memory.SharedMemory(create=True, size=SLOTS * int(np.prod(shape)))
        self._slots: np.ndarray = np.ndarray((SLOTS, *shape), np.uint8, buffer=self._shm.buf)
        self._pool = ProcessPoolExecutor(
            max_workers=1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker,
            initargs=(camera, self.settings, self._shm.name, shape),
        )
        self._in_slot: list[Future[LaneObservation] | None] = [None] * SLOTS
        self._next_slot = 0
        self._finalizer = weakref.finalize(self, _shut_down, self._pool, self._shm)

    def submit(self, image_bgr: UInt8Image, color: LaneColor) -> Future[LaneObservation]:
        """Copy the frame into the next slot and queue it; the future holds its observation."""
        if image_bgr.shape != self._slots.shape[1:]:
            raise ValueError(
                f"camera frame: shape {image_bgr.shape}, the camera spec says "
                f"{self._slots.shape[1:]}"
            )
        slot = self._next_slot
        self._next_slot = (slot + 1) % SLOTS
        previous = self._in_slot[slot]
        if previous is not None:
            previous.exception()  # the child may still be reading this slot's last frame
        np.copyto(self._slots[slot], image_bgr)
        future = self._pool.submit(_process_slot, slot, color)
        self._in_slot[slot] = future
        return future

    def process(self, image_bgr: UInt8Image, color: LaneColor, **_: object) -> LaneObservation:
        return self.submit(image_bgr, color).result()

    def reset(self) -> None:
        """Forget the lane position, after every frame already submitted."""
        self._pool.submit(_reset)

    def close(self) -> None:
        """Stop the child and free the slots (also done when this object is collected)."""
        self._finalizer()

    def child_cpu_s(self) -> float:
        """CPU seconds the child has used so far (Linux ``/proc``; 0 where it is not)."""
        processes = getattr(self._pool, "_processes", None) or {}
        return sum(_cpu_s_of(pid) for pid in processes)


def _cpu_s_of(pid: int) -> float:
    """utime + stime of a live process, from ``/proc/PID/stat`` (fields 14 and 15)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0.0
    fields = stat.rsplit(")", 1)[1].split()  # after the command name, which may hold spaces
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def lane_perception(
    camera: CameraSpec, settings: VisionSettings | None = None, *, separate_process: bool
) -> LanePerception:
    """The agent's pipeline: in this process, or in a child of its own."""
    if separate_process:
        return ProcessLanePerception(camera, settings)
    return LanePerception(camera, settings)


def _shut_down(pool: ProcessPoolExecutor, shm: shared_memory.SharedMemory) -> None:
    pool.shutdown(wait=True, cancel_futures=True)
    shm.close()
    shm.unlink()


def _start_worker(
    camera: CameraSpec, settings: VisionSettings, shm_name: str, shape: tuple[int, int, int]
) -> None:
    global _worker
    # the parent owns and unlinks the segment; a spawned child shares the parent's
    # resource tracker, where attaching only re-adds the name the parent registered
    shm = shared_memory.SharedMemory(name=shm_name)
    slots: np.ndarray = np.ndarray((SLOTS, *shape), np.uint8, buffer=shm.buf)
    _worker = (LanePerception(camera, settings), shm, slots)


def _process_slot(slot: int, color: LaneColor) -> LaneObservation:
    assert _worker is not None, "the vision process was not initialised"
    perception, _, slots = _worker
    return perception.process(slots[slot], color)


def _reset() -> None:
    assert _worker is not None, "the vision process was not initialised"
    _worker[0].reset()
