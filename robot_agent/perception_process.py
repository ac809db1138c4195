"""The lane pipeline in a child process, so vision and control use two cores.

One Python interpreter runs one thread at a time: a vision worker THREAD overlaps
only the OpenCV calls that release the GIL, and the pipeline's Python (colour
palette, centreline tracing, waypoints) takes turns with the control loop's. A
robot's computer has several cores, so the agent may run its ``LanePerception`` in
a process of its own (``AgentSettings.perception_process``):

    control thread --frame (copied into a shared-memory slot), or its recipe-->
    vision process (render from the recipe; BEV ... waypoints) --observation--> due

The plumbing is ``robot_agent.worker_process``. A simulated camera's frame has no
pixels until read and carries a recipe for them (``CameraFrame.recipe``); if nothing
in this process has read the pixels yet, the child is sent the recipe and renders the
frame itself, with a renderer it builds once per camera (``prepare``). A frame's
render and its vision are one chain (the observation is due one frame period after
the shutter, and the ticks after that depend on it), so the two run back to back in
one process, on the core the control loop leaves free. The observations (with the
BEV image and mask, about 80 kB) come back pickled. The child keeps the pipeline's
frame-to-frame state and serves the frames and ``reset`` calls in the order they were
made, so the observations are the ones the in-process pipeline would give, byte for
byte.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from protocol.robot import CameraSpec
from robot_agent.hardware import CameraFrame, FrameMaker
from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings
from robot_agent.worker_process import Frame, WorkerProcess


class ProcessLanePerception(LanePerception):
    """A ``LanePerception`` whose frames are processed in a child process.

    ``submit`` hands a frame over and returns at once; ``process`` waits for it. The
    parent's own pipeline object is never run: its fields serve only those who read
    the settings and the BEV grid.
    """

    def __init__(self, camera: CameraSpec, settings: VisionSettings | None = None) -> None:
        super().__init__(camera, settings)
        self.worker: WorkerProcess[LaneObservation] = WorkerProcess(
            "lane-vision",
            (camera.height_px, camera.width_px, 3),
            _VisionWorker,
            (camera, self.settings),
            decode=_observation,
        )
        self._makers: set[str] = set()  # recipe keys whose maker the child has

    def submit(self, image_bgr: UInt8Image, color: LaneColor) -> Future[LaneObservation]:
        """Copy the frame into the next slot and queue it; the future holds its observation."""
        return self.worker.submit(_VisionRequest(color), frame=image_bgr)

    def submit_frame(self, frame: CameraFrame, color: LaneColor) -> Future[LaneObservation]:
        """Queue a camera frame: its recipe if its pixels are not made here yet, else them."""
        recipe = frame.recipe
        if recipe is None or frame.rendered:
            return self.submit(frame.image, color)
        self.prepare(recipe.key, recipe.maker)
        return self.worker.submit(_VisionRequest(color, recipe.key, recipe.capture))

    def prepare(self, key: str, maker: FrameMaker) -> Future[object]:
        """Have the child build ``maker`` for the recipes named ``key`` (once per key); the
        future is done when it is built (a harness waits for it before timing a ride)."""
        if key in self._makers:
            done: Future[object] = Future()
            done.set_result(None)
            return done
        self._makers.add(key)
        return self.worker.command("maker", (key, maker))

    def process(self, image_bgr: UInt8Image, color: LaneColor, **_: object) -> LaneObservation:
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
) -> LanePerception:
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
    """One frame for the child: the lane colour, and the recipe if it renders the frame."""

    color: LaneColor
    maker_key: str | None = None
    capture: object = None


class _VisionWorker:
    """The child's side: the pipeline, its state kept from frame to frame, and the
    frame makers of the recipes it was sent."""

    def __init__(self, camera: CameraSpec, settings: VisionSettings) -> None:
        self._perception = LanePerception(camera, settings)
        self._makers: dict[str, Callable[[object], UInt8Image]] = {}

    def handle(self, frame: UInt8Image, request: object) -> LaneObservation:
        if not isinstance(request, _VisionRequest):
            raise TypeError(f"lane vision: a frame's request, not {request!r}")
        if request.maker_key is not None:
            np.copyto(frame, self._makers[request.maker_key](request.capture))
        return self._perception.process(frame, request.color)

    def command(self, name: str, payload: object) -> None:
        if name == "reset":
            self._perception.reset()
        elif name == "maker" and isinstance(payload, tuple):
            key, maker = payload
            self._makers[key] = maker.build()
        else:
            raise ValueError(f"lane vision: unknown command {name!r} (known: reset, maker)")
