"""A worker object in a child process of its own, fed requests in order, with camera-sized
frames crossing in a ring of shared-memory slots.

One Python interpreter runs one thread at a time, so a worker THREAD overlaps only the
OpenCV calls that release the GIL; a process runs beside the caller's Python on a core
of its own. The agent's lane vision uses it (``vision_process``): the parent fills a
slot with the camera frame (or sends where the child fetches it), and the child
answers with the observation.

    caller --request (+ frame into slot s)--> pipe --> child: worker.handle(slot s, request)
    caller --command (name, payload)-------> pipe --> child: worker.command(name, payload)
    caller <-- future settled by the reader thread <-- pipe <-- (seq, result, error)

A 640 x 480 frame is 0.9 MB: a copy into a slot, never a pickle. Requests and results
(small: a colour, a pose, an observation of a few tens of kB) go over one pipe,
read by a thread that settles each request's future, in order. The child is a daemon:
it ends with ``close``, when this object is collected, or with this process.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
import weakref
from collections.abc import Callable
from concurrent.futures import Future
from multiprocessing import shared_memory
from multiprocessing.connection import Connection
from multiprocessing.context import SpawnProcess
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

SLOTS = 4  # frames that may be in flight at once
READY_SEQ = -1  # the child's first reply: its worker is built
STOP_WAIT_S = 5.0  # [s] for the child to end after "stop" before it is terminated

R = TypeVar("R")
Frame = NDArray[np.uint8]
FrameShape = tuple[int, int, int]


class SlotWorker(Protocol):
    """What runs in the child: ``handle`` serves one request with its frame slot (to read
    or to fill); ``command`` serves a request that has no frame (``"reset"``)."""

    def handle(self, frame: Frame, request: object) -> object: ...

    def command(self, name: str, payload: object) -> object: ...


class WorkerProcess(Generic[R]):
    """A ``SlotWorker`` built by ``build(*args)`` in a spawned child process.

    ``submit`` returns at once with a future; requests are served in the order they are
    made, ``command``s included. ``decode(slot, result)`` turns a reply into the future's
    value on the reader thread, before the slot can be handed out again.
    """

    def __init__(
        self,
        name: str,
        frame_shape: FrameShape,
        build: Callable[..., SlotWorker],
        args: tuple[object, ...],
        *,
        decode: Callable[[Frame, object], R],
        slots: int = SLOTS,
    ) -> None:
        self.name = name
        self._shm = shared_memory.SharedMemory(create=True, size=slots * int(np.prod(frame_shape)))
        self._slots: Frame = np.ndarray((slots, *frame_shape), np.uint8, buffer=self._shm.buf)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child_end = ctx.Pipe()
        self.process: SpawnProcess = ctx.Process(
            target=_serve,
            args=(child_end, build, args, self._shm.name, (slots, *frame_shape)),
            name=name,
            daemon=True,
        )
        self.process.start()
        child_end.close()
        self._send_lock = threading.Lock()
        self._pending: dict[int, tuple[int | None, Future[Any]]] = {}
        self._in_slot: list[Future[R] | None] = [None] * slots
        self._seq = 0
        self._next_slot = 0
        self._ready = threading.Event()
        threading.Thread(
            target=_settle_replies,
            args=(name, self._conn, self._pending, self._ready, self._slots, decode),
            name=f"{name}-replies",
            daemon=True,
        ).start()
        self._finalizer = weakref.finalize(
            self, _shut_down, self.process, self._conn, self._send_lock, self._shm
        )

    @property
    def frame_shape(self) -> FrameShape:
        shape = self._slots.shape
        return (shape[1], shape[2], shape[3])

    @property
    def shared_memory_name(self) -> str:
        return self._shm.name

    def submit(self, request: object, *, frame: Frame | None = None) -> Future[R]:
        """Queue ``request`` with the next slot (``frame`` copied into it first, if given)."""
        if frame is not None and frame.shape != self.frame_shape:
            raise ValueError(
                f"camera frame: shape {frame.shape}, the camera spec says {self.frame_shape}"
            )
        seq, slot = self._seq, self._next_slot
        self._seq += 1
        self._next_slot = (slot + 1) % len(self._slots)
        previous = self._in_slot[slot]
        if previous is not None:
            previous.exception()  # the child may still be using this slot for its last request
        if frame is not None:
            np.copyto(self._slots[slot], frame)
        future: Future[R] = Future()
        self._pending[seq] = (slot, future)
        self._in_slot[slot] = future
        self._send(("job", seq, slot, request))
        return future

    def command(self, name: str, payload: object = None) -> Future[object]:
        """Have the worker run ``command(name, payload)`` after every request already
        submitted; the future holds what it returned."""
        seq = self._seq
        self._seq += 1
        future: Future[object] = Future()
        self._pending[seq] = (None, future)
        self._send(("command", seq, name, payload))
        return future

    def close(self) -> None:
        """Stop the child and free the slots (also done when this object is collected)."""
        self._finalizer()

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Block until the child has started its interpreter and built its worker (a
        harness that times a run leaves this start-up out)."""
        deadline = time.monotonic() + timeout_s
        while not self._ready.wait(0.1):
            if not self.process.is_alive():
                raise RuntimeError(
                    f"the {self.name} process ended while starting "
                    f"(exit code {self.process.exitcode}; its error is printed above)"
                )
            if time.monotonic() > deadline:
                raise RuntimeError(f"the {self.name} process did not start within {timeout_s:g} s")

    def child_cpu_s(self) -> float:
        """CPU seconds the child has used so far (Linux ``/proc``; 0 where it is not)."""
        pid = self.process.pid
        return 0.0 if pid is None else _cpu_s_of(pid)

    def _send(self, message: tuple[object, ...]) -> None:
        if not self.process.is_alive():
            raise RuntimeError(
                f"the {self.name} process has ended (exit code {self.process.exitcode})"
            )
        with self._send_lock:
            self._conn.send(message)


def _settle_replies(
    name: str,
    conn: Connection,
    pending: dict[int, tuple[int | None, Future[Any]]],
    ready: threading.Event,
    slots: Frame,
    decode: Callable[[Frame, object], R],
) -> None:
    """The parent's reader: each reply settles its request's future; EOF ends it."""
    while True:
        try:
            seq, result, error = conn.recv()
        except (EOFError, OSError):
            for _, future in pending.values():
                future.cancel()
            return
        if seq == READY_SEQ:
            ready.set()
            continue
        slot, future = pending.pop(seq)
        if error is not None:
            future.set_exception(RuntimeError(f"{name} failed in its process: {error}"))
            continue
        try:
            future.set_result(result if slot is None else decode(slots[slot], result))
        except Exception as exc:  # a decoding error reaches the caller, not this thread's end
            future.set_exception(exc)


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
    build: Callable[..., SlotWorker],
    args: tuple[object, ...],
    shm_name: str,
    shape: tuple[int, ...],
) -> None:
    """The child: requests and commands in order until "stop" or the parent's end."""
    # the parent owns and unlinks the segment; a spawned child shares the parent's
    # resource tracker, where attaching only re-adds the name the parent registered
    shm = shared_memory.SharedMemory(name=shm_name)
    slots: Frame = np.ndarray(shape, np.uint8, buffer=shm.buf)
    worker = build(*args)
    conn.send((READY_SEQ, None, None))
    try:
        while True:
            try:
                message = conn.recv()
            except EOFError:
                return
            if message[0] == "stop":
                return
            kind, seq, *rest = message
            try:
                if kind == "command":
                    result = worker.command(*rest)
                else:
                    slot, request = rest
                    result = worker.handle(slots[slot], request)
            except Exception as exc:  # the parent's future carries it to the caller
                conn.send((seq, None, f"{type(exc).__name__}: {exc}"))
            else:
                conn.send((seq, result, None))
    finally:
        del slots
        shm.close()
