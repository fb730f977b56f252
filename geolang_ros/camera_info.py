"""``sensor_msgs/CameraInfo`` <-> :class:`geolang_core.camera.CameraIntrinsics`.

Only the pinhole part (``k``) and the distortion coefficients (``d``) are carried over.
An all-zero ``d`` means "no distortion" and maps to an empty ``distortion`` tuple. Binning and
ROI are refused rather than silently mis-scaled.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from geolang_core.camera import CameraIntrinsics

_MODEL_BY_COUNT = {5: 'plumb_bob', 8: 'rational_polynomial'}


def camera_info_to_intrinsics(msg: Any) -> CameraIntrinsics:
    """Intrinsics of a CameraInfo; raises ValueError naming what is wrong (e.g. an all-zero ``k``)."""
    k = np.asarray(msg.k, dtype=float)
    if k.size != 9:
        msg_ = f'CameraInfo.k must have 9 entries, got {k.size}'
        raise ValueError(msg_)
    if not np.any(k):
        msg_ = 'CameraInfo.k is all zeros: the camera is not calibrated'
        raise ValueError(msg_)
    if max(int(msg.binning_x), 1) != 1 or max(int(msg.binning_y), 1) != 1:
        msg_ = f'CameraInfo binning {msg.binning_x}x{msg.binning_y} is not supported'
        raise ValueError(msg_)
    roi = msg.roi
    if int(roi.width) or int(roi.height) or int(roi.x_offset) or int(roi.y_offset):
        msg_ = 'CameraInfo with a region of interest is not supported'
        raise ValueError(msg_)
    d = tuple(float(v) for v in msg.d)
    distortion = d if any(d) else ()
    try:
        return CameraIntrinsics.from_K(k, int(msg.width), int(msg.height), distortion)
    except ValueError as err:
        msg_ = f'invalid CameraInfo: {err}'
        raise ValueError(msg_) from err


def intrinsics_to_camera_info(intrinsics: CameraIntrinsics, header: Header | None = None) -> CameraInfo:
    """A CameraInfo with ``k``, ``p`` (no baseline), identity ``r`` and the distortion model."""
    msg = CameraInfo()
    if header is not None:
        msg.header = header
    msg.width, msg.height = int(intrinsics.width), int(intrinsics.height)
    d = list(intrinsics.distortion) or [0.0] * 5
    msg.distortion_model = _MODEL_BY_COUNT.get(len(d), 'plumb_bob')
    msg.d = [float(v) for v in d]
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    msg.k = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg
