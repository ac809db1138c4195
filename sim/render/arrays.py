"""Typed views of OpenCV results (its stubs return a generic MatLike)."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray


def u8(image: Any) -> NDArray[np.uint8]:
    """``image`` as the uint8 array it is (a cast for the type checker, no copy)."""
    return cast(NDArray[np.uint8], image)


def f32(image: Any) -> NDArray[np.float32]:
    """``image`` as the float32 array it is (a cast for the type checker, no copy)."""
    return cast(NDArray[np.float32], image)
