"""The lane pipeline in a child process, so vision and control use two cores.

One Python interpreter runs one thread at a time: a vision worker THREAD overlaps
only the OpenCV calls that release the GIL, and the pipeline's Python (colour
palette, centreline tracing, waypoints) takes turns with the control loop's. A
robot's computer has several cores, so the agent may run its ``LanePerception`` in
a process of its own (``AgentSettings.perception_process``):

    control thread --frame--> perception thread (camera read / render, copy into
    shared memory) --slot--> vision process (BEV ... waypoints) --observation--> due

Frames cross in a ring of shared-memory slots (a 640 x 480 frame is 0.9 MB: a copy,
not a pickle); the requests and the pickled observations (the BEV image and mask,
about 80 kB) go over one pipe, read by a thread that settles each frame's future.
The child keeps the pipeline's frame-to-frame state and serves the frames and
``reset`` calls in the order they were made, so the observations are the ones the
in-process pipeline would give, byte for byte. The child is a daemon: it ends with
``close``, when the object is collected, or with this process.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
import weakref
from concurrent.futures import Future
from multiprocessing import shared_memory
from multiprocessing.connection import Connection
from multiprocessing.context import SpawnProcess
from pathlib import Path

import numpy as np

from protocol.robot import CameraSpec
from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings

SLOTS = 4  # frames that may be in flight at once (the queue holds at most latency / period + 1)
READY_SEQ = -1  # the child's first reply: its pipeline is built
STOP_WAIT_S = 5.0  # [s] for the child to end after "stop" before it is terminated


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
        ctx = multiprocessing.get_context("spawn")
        self._conn, child_end = ctx.Pipe()
        self._process = ctx.Process(
            target=_serve,
            args=(child_end, camera, self.settings, self._shm.name, shape),
            name="lane-vision",
            daemon=True,
        )
        self._process.start()
        child_end.close()
        self._send_lock = threading.Lock()
        self._pending: dict[int, Future[LaneObservation]] = {}
        self._in_slot: list[Future[LaneObservation] | None] = [None] * SLOTS
        self._seq = 0
        self._ready = threading.Event()
        threading.Thread(
            target=_settle_replies, args=(self._conn, self._pending, self._ready), daemon=True
        ).start()
        self._finalizer = weakref.finalize(
            self, _shut_down, self._process, self._conn, self._send_lock, self._shm
        )

    def submit(self, image_bgr: UInt8Image, color: LaneColor) -> Future[LaneObservation]:
        """Copy the frame into the next slot and queue it; the future holds its observation."""
        if image_bgr.shape != self._slots.shape[1:]:
            raise ValueError(
                f"camera frame: shape {image_bgr.shape}, the camera spec says "
                f"{self._slots.shape[1:]}"
            )
        seq, slot = self._seq, self._seq % SLOTS
        self._seq += 1
        previous = self._in_slot[slot]
        if previous is not None:
            previous.exception()  # the child may still be reading this slot's last frame
        np.copyto(self._slots[slot], image_bgr)
        future: Future[LaneObservation] = Future()
        self._pending[seq] = future
        self._in_slot[slot] = future
        self._send(("frame", seq, slot, color))
        return future

    def process(self, image_bgr: UInt8Image, color: LaneColor, **_: object) -> LaneObservation:
        return self.submit(image_bgr, color).result()

    def reset(self) -> None:
        """Forget the lane position, after every frame already submitted."""
        self._send(("reset",))

    def close(self) -> None:
        """Stop the child and free the slots (also done when this object is collected)."""
        self._finalizer()

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Block until the child has started its interpreter and built its pipeline (a
        harness that times the ride leaves this start-up out)."""
        deadline = time.monotonic() + timeout_s
        while not self._ready.wait(0.1):
            if not self._process.is_alive():
                raise RuntimeError(
                    f"the lane-vision process ended while starting "
                    f"(exit code {self._process.exitcode}; its error is printed above)"
                )
            if time.monotonic() > deadline:
                raise RuntimeError(f"the lane-vision process did not start within {timeout_s:g} s")

    def child_cpu_s(self) -> float:
        """CPU seconds the child has used so far (Linux ``/proc``; 0 where it is not)."""
        pid = self._process.pid
        return 0.0 if pid is None else _cpu_s_of(pid)

    def _send(self, message: tuple[object, ...]) -> None:
        if not self._process.is_alive():
            raise RuntimeError(
                f"the lane-vision process has ended (exit code {self._process.exitcode})"
            )
        with self._send_lock:
            self._conn.send(message)


def lane_perception(
    camera: CameraSpec, settings: VisionSettings | None = None, *, separate_process: bool
) -> LanePerception:
    """The agent's pipeline: in this process, or in a child of its own."""
    if separate_process:
        return ProcessLanePerception(camera, settings)
    return LanePerception(camera, settings)


def _settle_replies(
    conn: Connection, pending: dict[int, Future[LaneObservation]], ready: threading.Event
) -> None:
    """The parent's reader: each reply settles its frame's future; EOF ends it."""
    while True:
        try:
            seq, observation, error = conn.recv()
        except (EOFError, OSError):
            for future in pending.values():
                future.cancel()
            return
        if seq == READY_SEQ:
            ready.set()
            continue
        future = pending.pop(seq)
        if error is not None:
            future.set_exception(RuntimeError(f"lane vision failed in its process: {error}"))
        else:
            future.set_result(observation)


def _shut_down(
    process: SpawnProcess, conn: Connection, lock: threading.Lock, shm: shared_memory.SharedMemory
) -> None:
    try:
        with lock:
            conn.send(("stop",))
    except OSError:
        pass  # the child is gone already
    process.join(STOP_WAIT_S)
    if process.is_alive():
        process.terminate()
        process.join(STOP_WAIT_S)
    conn.close()
    shm.close()
    shm.unlink()


def _cpu_s_of(pid: int) -> float:
    """utime + stime of a live process, from ``/proc/PID/stat`` (fields 14 and 15)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0.0
    fields = stat.rsplit(")", 1)[1].split()  # after the command name, which may hold spaces
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _serve(
    conn: Connection,
    camera: CameraSpec,
    settings: VisionSettings,
    shm_name: str,
    shape: tuple[int, int, int],
) -> None:
    """The child: frames and resets in order until "stop" or the parent's end."""
    # the parent owns and unlinks the segment; a spawned child shares the parent's
    # resource tracker, where attaching only re-adds the name the parent registered
    shm = shared_memory.SharedMemory(name=shm_name)
    slots: np.ndarray = np.ndarray((SLOTS, *shape), np.uint8, buffer=shm.buf)
    perception = LanePerception(camera, settings)
    conn.send((READY_SEQ, None, None))
    try:
        while True:
            try:
                message = conn.recv()
            except EOFError:
                return
            if message[0] == "stop":
                return
            if message[0] == "reset":
                perception.reset()
                continue
            _, seq, slot, color = message
            try:
                conn.send((seq, perception.process(slots[slot], color), None))
            except Exception as exc:  # the parent's future carries it to the control loop
                conn.send((seq, None, f"{type(exc).__name__}: {exc}"))
    finally:
        del slots
        shm.close()
