"""Publish RGB-D frames as realsense-ros D405 topics (tests, the node benchmark, demos without a camera).

Colour (rgb8), depth aligned to colour (16UC1 millimetres) and camera_info go out with one shared stamp
and the colour optical frame id, as realsense-ros does with ``align_depth.enable:=true``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from geolang_core.camera import CameraIntrinsics
from geolang_ros import qos
from geolang_ros.camera_info import intrinsics_to_camera_info
from geolang_ros.image_conversions import numpy_to_image
from geolang_ros.perception.parameters import PerceptionParameters

DEFAULTS = PerceptionParameters()


def depth_to_mm(depth_m: np.ndarray) -> np.ndarray:
    """Metres (0/NaN = no depth) -> realsense-style uint16 millimetres."""
    depth = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16)


class D405FramePublisher:
    """Publishers for one camera on ``node``; ``publish`` sends one synced frame."""

    def __init__(
        self,
        node: Any,
        color_topic: str = DEFAULTS.color_topic,
        depth_topic: str = DEFAULTS.depth_topic,
        camera_info_topic: str = DEFAULTS.camera_info_topic,
        frame_id: str = DEFAULTS.camera_frame,
    ) -> None:
        self.node = node
        self.frame_id = frame_id
        self.color_pub = node.create_publisher(Image, color_topic, qos.RELIABLE_QOS)
        self.depth_pub = node.create_publisher(Image, depth_topic, qos.RELIABLE_QOS)
        self.info_pub = node.create_publisher(CameraInfo, camera_info_topic, qos.RELIABLE_QOS)
        self.published = 0
        self._color: Image | None = None
        self._depth: Image | None = None
        self._info: CameraInfo | None = None

    def set_frame(
        self, rgb: np.ndarray, depth: np.ndarray, intrinsics: CameraIntrinsics, depth_encoding: str = '16UC1'
    ) -> None:
        """The frame to publish from now on; ``depth`` is metres (converted to mm for 16UC1)."""
        header = Header(frame_id=self.frame_id)
        self._color = numpy_to_image(np.ascontiguousarray(rgb, dtype=np.uint8), 'rgb8', header)
        if depth_encoding == '16UC1':
            self._depth = numpy_to_image(depth_to_mm(depth), '16UC1', header)
        else:
            self._depth = numpy_to_image(np.asarray(depth, dtype=np.float32), depth_encoding, header)
        self._info = intrinsics_to_camera_info(intrinsics, header)

    def set_messages(self, color: Image, depth: Image, info: CameraInfo | None) -> None:
        """Publish these (possibly deliberately broken) messages instead."""
        self._color, self._depth, self._info = color, depth, info

    @property
    def messages(self) -> tuple[Image | None, Image | None, CameraInfo | None]:
        """The colour, depth and camera_info messages being published."""
        return self._color, self._depth, self._info

    def publish(self, stamp: Any | None = None) -> Any:
        """Send colour, depth and camera_info with one stamp (default: now); returns the stamp."""
        if self._color is None or self._depth is None:
            msg = 'D405FramePublisher.publish before set_frame'
            raise RuntimeError(msg)
        stamp = self.node.get_clock().now().to_msg() if stamp is None else stamp
        for msg in (self._color, self._depth, self._info):
            if msg is not None:
                msg.header.stamp = stamp
        if self._info is not None:
            self.info_pub.publish(self._info)
        self.color_pub.publish(self._color)
        self.depth_pub.publish(self._depth)
        self.published += 1
        return stamp
