"""What the readers yield: plain numpy RGB-D frames, or serialized messages passed through unchanged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geolang_core.camera import CameraIntrinsics


@dataclass(frozen=True)
class RgbdFrame:
    """One colour image with depth aligned to it, as realsense-ros publishes it.

    ``stamp_ns`` is the recording time (ns since the bag started, monotonic); ``color`` is HxWx3 uint8 RGB;
    ``depth_mm`` is HxW uint16 millimetres (0 = no depth) on the colour pixel grid; ``intrinsics`` belong to
    the colour stream and so also to the aligned depth.
    """

    index: int
    stamp_ns: int
    color: np.ndarray
    depth_mm: np.ndarray
    intrinsics: CameraIntrinsics


@dataclass(frozen=True)
class RawMessage:
    """A CDR-serialized ROS 2 message to publish as is (``topic`` is already the output topic)."""

    stamp_ns: int
    topic: str
    msgtype: str
    data: bytes
