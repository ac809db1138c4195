"""Camera frames the vision process can fetch itself, so their pixels need not cross to it.

A 640 x 480 frame is 0.9 MB. A camera whose frames another process can reach on its
own (a driver's shared frame buffers, say) lets the vision process fetch each frame
where it is processed: the parent hands over a small ``FrameRef`` instead of the
pixels, and the fetch and the vision then run back to back on the vision process's
core, leaving the control loop's interpreter alone.

    parent: frame.ref() -> FrameRef(source_key, source, handle) --pipe--> vision process
    vision process: source.open() once per source_key, then fetch(handle) -> pixels

A frame offers this by having a ``ref`` method (``SourcedFrame``); it returns None once
the pixels are in the parent's memory anyway, as sending them then costs less than
fetching them again. Any other frame is sent as pixels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

FrameFetch = Callable[[object], NDArray[np.uint8]]  # a frame's handle -> its H x W x 3 BGR pixels


class FrameSource(Protocol):
    """One camera's frames as another process reaches them: picklable, opened there once."""

    def open(self) -> FrameFetch:
        """What fetches a frame's pixels from its ``FrameRef.handle``, in this process."""
        ...


@dataclass(frozen=True, slots=True)
class FrameRef:
    """Where another process finds one frame's pixels: ``source`` (the same for every frame
    of one camera, named by ``source_key``) and ``handle`` (which frame: small, picklable)."""

    source_key: str
    source: FrameSource
    handle: object


@runtime_checkable
class SourcedFrame(Protocol):
    """A camera frame that another process may fetch through its camera's source."""

    def ref(self) -> FrameRef | None:
        """Where to fetch this frame, or None once its pixels are in this process."""
        ...
