"""One robot's D435i stream: the shutter fires at ``camera_hz``, the frame renders when read.

At each shutter instant the feed keeps the true pose and twist (a few floats);
the image is rendered by ``sim.camera.CameraRenderer`` only if and when the
agent reads its pixels (``CameraFrame.image`` of a deferred frame: on the thread
that reads them, the agent's perception worker in a ride), and only the newest
capture is kept (a slow reader skips frames, as with a real camera's
latest-frame queue). Headless runs that never read the camera therefore pay
nothing for it. ``render`` is a pure function of the capture, so the thread that
renders changes no pixel.

Each deferred frame also carries a ``FrameRecipe``: this feed's ``CameraMaker`` (the
map, camera, lighting and seed: what builds an identical renderer) and the capture.
An agent whose lane vision runs in a process of its own hands that process the recipe
instead of the pixels, so the frame renders there, beside the vision that reads it,
and neither a render nor a frame copy takes the control loop's interpreter.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import CameraSpec
from robot_agent.hardware import CameraFrame, FrameRecipe
from sim.mecanum import Twist

if TYPE_CHECKING:
    from sim.camera import CameraRenderer
    from sim.lighting import LightingPreset


@dataclass(frozen=True, slots=True)
class CameraCapture:
    """The instant the shutter fired: true pose and twist, rendered when read."""

    pose: Pose2D
    twist_r: Twist
    t_s: float
    seq: int


def render_capture(renderer: CameraRenderer, capture: object) -> NDArray[np.uint8]:
    """The frame of ``capture`` (a ``CameraCapture``; a recipe's arrives untyped)."""
    if not isinstance(capture, CameraCapture):
        raise TypeError(f"camera render: a CameraCapture, not {capture!r}")
    return renderer.render(capture.pose, t_s=capture.t_s, twist_r=capture.twist_r)


@dataclass(frozen=True, slots=True)
class CameraMaker:
    """What builds this camera's renderer, here or in another process (``FrameMaker``)."""

    hospital: HospitalMap
    camera: CameraSpec
    lighting: LightingPreset
    seed: int

    def renderer(self) -> CameraRenderer:
        from sim.camera import CameraRenderer  # cv2 and the floor raster: only on demand

        return CameraRenderer(self.hospital, self.camera, lighting=self.lighting, seed=self.seed)

    def build(self) -> Callable[[object], NDArray[np.uint8]]:
        return partial(render_capture, self.renderer())


class CameraFeed:
    def __init__(
        self,
        hospital: HospitalMap,
        camera: CameraSpec,
        *,
        camera_hz: float,
        lighting: LightingPreset,
        seed: int,
    ) -> None:
        self._period_s = 1.0 / camera_hz
        self._renderer: CameraRenderer | None = None
        self.maker = CameraMaker(hospital, camera, lighting, seed)
        self.recipe_key = f"camera-{uuid.uuid4().hex}"  # one renderer per feed elsewhere
        self._next_s = 0.0
        self._seq = 0
        self.pending: CameraCapture | None = None

    @property
    def seed(self) -> int:
        return self.maker.seed

    def start(self, pose: Pose2D, t_s: float) -> None:
        """The camera is streaming from ``t_s``: take the first capture now."""
        self._next_s = t_s
        self.shutter(pose, (0.0, 0.0, 0.0), t_s)

    def due(self, t_s: float) -> bool:
        return t_s + 1e-9 >= self._next_s

    def shutter(self, pose: Pose2D, twist_r: Twist, t_s: float) -> None:
        """Keep this instant's true pose and twist as the newest frame."""
        self.pending = CameraCapture(pose, twist_r, t_s, self._seq)
        self._seq += 1
        self._next_s = max(self._next_s + self._period_s, t_s)

    def read(self) -> CameraFrame | None:
        """The newest unread capture, or None if there is none. Its image renders when
        first read, on the reader's thread (the agent's perception worker, usually)."""
        capture = self.pending
        if capture is None:
            return None
        self.pending = None
        render = partial(render_capture, self.renderer(), capture)
        recipe = FrameRecipe(self.recipe_key, self.maker, capture)
        return CameraFrame.deferred(render, stamp_s=capture.t_s, seq=capture.seq, recipe=recipe)

    def renderer(self) -> CameraRenderer:
        if self._renderer is None:
            self._renderer = self.maker.renderer()
        return self._renderer
