"""The lane pipeline in a child process, so vision and control use two cores.

One Python interpreter runs one thread at a time: a vision worker THREAD overlaps
only the OpenCV calls that release the GIL, and the pipeline's Python (colour
palette, centreline tracing, waypoints) takes turns with the control loop's. A
robot's computer has several cores, so the agent may run its lane pipeline in a
process of its own (``AgentSettings.perception_process``):

    control thread --frame (copied into a shared-memory slot), or its FrameRef-->
    vision process (fetch the frame from its source; BEV ... waypoints) --observation--> due

The plumbing is ``worker_process``. The parent builds no pipeline: the child builds
the ``LanePerception`` it runs, keeps its frame-to-frame state and serves the frames
and ``reset`` calls in the order they were made, so the observations are the ones the
in-process pipeline would give, byte for byte. A frame its camera lets another
process fetch (``frame_source``) is sent as its ``FrameRef`` while its pixels are not
in this process: the child opens the camera's source once (``prepare``) and fetches
the frame itself. A frame's fetch and its vision are one chain (the observation is due
one frame period after the shutter, and the ticks after that depend on it), so the
two run back to back in one process, on the core the control loop leaves free. The
observations (with the BEV image and mask, about 80 kB) come back pickled.
"""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass

from protocol.robot import CameraSpec
from robot_agent.hardware import CameraFrame
from robot_agent.perception.frame_source import FrameFetch, FrameSource, SourcedFrame
from robot_agent.perception.interface import Perception
from robot_agent.perception.worker_process import Frame, WorkerProcess
from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings


class ProcessLanePerception:
    """The lane pipeline run in a child process (a ``SubmittingPerception``).

    ``submit`` hands a frame over and returns at once; ``process`` waits for it.
    """

    def __init__(self, camera: CameraSpec, settings: VisionSettings | None = None) -> None:
        self.worker: WorkerProcess[LaneObservation] = WorkerProcess(
            "lane-vision",
            (camera.height_px, camera.width_px, 3),
            _VisionWorker,
            (camera, settings or VisionSettings()),
            decode=_observation,
        )
        self._sources: set[str] = set()  # source keys the child has opened

    def submit(self, image_bgr: UInt8Image, color: LaneColor) -> Future[LaneObservation]:
        """Copy the frame into the next slot and queue it; the future holds its observation."""
        return self.worker.submit(_VisionRequest(color), frame=image_bgr)

    def submit_frame(self, frame: CameraFrame, color: LaneColor) -> Future[LaneObservation]:
        """Queue a camera frame: where the child fetches it, if it can, else its pixels."""
        ref = frame.ref() if isinstance(frame, SourcedFrame) else None
        if ref is None:
            return self.submit(frame.image, color)
        self.prepare(ref.source_key, ref.source)
        return self.worker.submit(_VisionRequest(color, ref.source_key, ref.handle))

    def prepare(self, key: str, source: FrameSource) -> Future[object]:
        """Have the child open ``source`` for the frames named ``key`` (once per key); the
        future is done when it is open (a harness waits for it before timing a ride)."""
        if key in self._sources:
            done: Future[object] = Future()
            done.set_result(None)
            return done
        self._sources.add(key)
        return self.worker.command("open", (key, source))

    def process(self, image_bgr: UInt8Image, color: LaneColor) -> LaneObservation:
        return self.submit(image_bgr, color).result()

    def reset(self) -> None:
        """Forget the lane position, after every frame already submitted."""
        self.worker.command("reset")

    def close(self) -> None:
        """Stop the child and free the slots (also done when this object is collected)."""
        self.worker.close()

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Block until the child has started its interpreter and built its pipeline."""
        self.worker.wait_ready(timeout_s)

    def child_cpu_s(self) -> float:
        """CPU seconds the child has used so far (Linux ``/proc``; 0 where it is not)."""
        return self.worker.child_cpu_s()


def lane_perception(
    camera: CameraSpec, settings: VisionSettings | None = None, *, separate_process: bool
) -> Perception:
    """The agent's pipeline: in this process, or in a child of its own."""
    if separate_process:
        return ProcessLanePerception(camera, settings)
    return LanePerception(camera, settings)


def _observation(_frame: Frame, result: object) -> LaneObservation:
    """A reply as the observation it is (the slot held the camera frame: not read back)."""
    if not isinstance(result, LaneObservation):
        raise TypeError(f"lane vision: the child answered {type(result).__name__}")
    return result


@dataclass(frozen=True, slots=True)
class _VisionRequest:
    """One frame for the child: the lane colour, and where to fetch the frame if the
    child fetches it (``source_key`` None: the slot holds its pixels)."""

    color: LaneColor
    source_key: str | None = None
    handle: object = None


class _VisionWorker:
    """The child's side: the pipeline it builds, its state kept from frame to frame, and
    the frame sources it was sent."""

    def __init__(self, camera: CameraSpec, settings: VisionSettings) -> None:
        self._perception = LanePerception(camera, settings)
        self._fetches: dict[str, FrameFetch] = {}

    def handle(self, frame: UInt8Image, request: object) -> LaneObservation:
        if not isinstance(request, _VisionRequest):
            raise TypeError(f"lane vision: a frame's request, not {request!r}")
        if request.source_key is not None:  # the slot stays unused: nothing reads it back
            frame = self._fetches[request.source_key](request.handle)
        return self._perception.process(frame, request.color)

    def command(self, name: str, payload: object) -> None:
        if name == "reset":
            self._perception.reset()
        elif name == "open" and isinstance(payload, tuple):
            key, source = payload
            self._fetches[key] = source.open()
        else:
            raise ValueError(f"lane vision: unknown command {name!r} (known: reset, open)")
