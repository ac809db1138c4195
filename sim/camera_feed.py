"""One robot's D435i stream: the shutter fires at ``camera_hz``, the frame renders when read.

At each shutter instant the feed keeps the true pose and twist (a few floats);
the image is rendered by ``sim.camera.CameraRenderer`` only if and when the
agent reads its pixels (``FeedFrame.image``: on the thread that reads them, the
agent's perception worker in a ride), and only the newest capture is kept (a slow
reader skips frames, as with a real camera's latest-frame queue). Headless runs
that never read the camera therefore pay nothing for it. ``render`` is a pure
function of the capture, so the thread that renders changes no pixel.

The recipe of a frame is this feed's ``CameraMaker`` (the map, camera, lighting and
seed: what builds an identical renderer) and the capture. A frame not rendered yet
offers it to the agent as a ``robot_agent.perception.FrameRef`` (the maker is the
camera's ``FrameSource``): an agent whose lane vision runs in a process of its own
hands that process the recipe instead of the pixels, so the frame renders there,
beside the vision that reads it, and neither a render nor a frame copy takes the
control loop's interpreter.
"""

from __future__ import annotations

import threading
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
from robot_agent.perception.frame_source import FrameFetch, FrameRef
from sim.mecanum import Twist
from sim.render.solids import SolidView

if TYPE_CHECKING:
    from sim.camera import CameraRenderer
    from sim.lighting import LightingPreset


@dataclass(frozen=True, slots=True)
class CameraCapture:
    """The instant the shutter fired: true pose and twist and what stood on the floor
    near the robot then (``sim.render.solids``), rendered when read."""

    pose: Pose2D
    twist_r: Twist
    t_s: float
    seq: int
    solids: tuple[SolidView, ...] = ()


def render_capture(renderer: CameraRenderer, capture: object) -> NDArray[np.uint8]:
    """The frame of ``capture`` (a ``CameraCapture``; a recipe's arrives untyped)."""
    if not isinstance(capture, CameraCapture):
        raise TypeError(f"camera render: a CameraCapture, not {capture!r}")
    return renderer.render(
        capture.pose, t_s=capture.t_s, twist_r=capture.twist_r, solids=capture.solids
    )


@dataclass(frozen=True, slots=True)
class CameraMaker:
    """What builds this camera's renderer, here or in another process (the camera's
    ``FrameSource``: picklable, it carries no renderer, only what builds one)."""

    hospital: HospitalMap
    camera: CameraSpec
    lighting: LightingPreset
    seed: int

    def renderer(self) -> CameraRenderer:
        from sim.camera import CameraRenderer  # cv2 and the floor raster: only on demand

        return CameraRenderer(self.hospital, self.camera, lighting=self.lighting, seed=self.seed)

    def open(self) -> FrameFetch:
        """The function from a ``CameraCapture`` to its frame, with a renderer built here."""
        return partial(render_capture, self.renderer())


class FeedFrame:
    """One frame of a ``CameraFeed`` (a ``CameraFrame``): its image renders on first
    access, once, on the thread that asks first; a reader arriving meanwhile waits for
    it. Until then ``ref`` names the recipe another process renders it from."""

    __slots__ = ("_image", "_lock", "_recipe", "_render", "seq", "stamp_s")

    def __init__(
        self, render: Callable[[], NDArray[np.uint8]], recipe: FrameRef, *, stamp_s: float, seq: int
    ) -> None:
        self._image: NDArray[np.uint8] | None = None
        self._render: Callable[[], NDArray[np.uint8]] | None = render
        self._lock = threading.Lock()
        self._recipe = recipe
        self.stamp_s = stamp_s
        self.seq = seq

    @property
    def image(self) -> NDArray[np.uint8]:
        image = self._image
        if image is not None:
            return image
        with self._lock:
            if self._image is None:
                assert self._render is not None  # dropped only once the image exists
                self._image = self._render()
                self._render = None
            return self._image

    def ref(self) -> FrameRef | None:
        """The recipe while the frame is not rendered here; None once it is (its pixels
        then cost less to send than to render again)."""
        return None if self._image is not None else self._recipe

    def __repr__(self) -> str:
        return f"FeedFrame(stamp_s={self.stamp_s!r}, seq={self.seq!r})"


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

    def shutter(
        self, pose: Pose2D, twist_r: Twist, t_s: float, solids: tuple[SolidView, ...] = ()
    ) -> None:
        """Keep this instant's true pose and twist (and the bodies in view) as the newest frame."""
        self.pending = CameraCapture(pose, twist_r, t_s, self._seq, solids)
        self._seq += 1
        self._next_s = max(self._next_s + self._period_s, t_s)

    def read(self) -> FeedFrame | None:
        """The newest unread capture, or None if there is none. Its image renders when
        first read, on the reader's thread (the agent's perception worker, usually)."""
        capture = self.pending
        if capture is None:
            return None
        self.pending = None
        render = partial(render_capture, self.renderer(), capture)
        recipe = FrameRef(self.recipe_key, self.maker, capture)
        return FeedFrame(render, recipe, stamp_s=capture.t_s, seq=capture.seq)

    def renderer(self) -> CameraRenderer:
        if self._renderer is None:
            self._renderer = self.maker.renderer()
        return self._renderer
