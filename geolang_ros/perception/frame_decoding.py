"""Turn one synced frame's messages into arrays for the predictor, or a coded reason why not."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from geolang_msgs.msg import GraspResult

from geolang_core.camera import CameraIntrinsics
from geolang_ros.camera_info import camera_info_to_intrinsics
from geolang_ros.image_conversions import ImageEncodingError, to_depth_m, to_rgb8
from geolang_ros.perception.frame_buffer import SyncedFrame


class FrameError(Exception):
    """A frame that cannot be used; ``code`` is a GraspResult.ERROR_* value."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


@dataclass
class DecodedFrame:
    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    warnings: list[str] = field(default_factory=list)


def decode_frame(frame: SyncedFrame, depth_scale: float) -> DecodedFrame:
    """Colour as uint8 HxWx3, depth as float32 metres (0 = invalid), intrinsics at colour size."""
    if frame.camera_info is None:
        raise FrameError(GraspResult.ERROR_NO_CAMERA_INFO, 'no camera_info received yet')
    try:
        rgb = to_rgb8(frame.color)
    except ImageEncodingError as err:
        raise FrameError(GraspResult.ERROR_UNSUPPORTED_ENCODING, f'colour image: {err}') from err
    try:
        depth, invalid_count = to_depth_m(frame.depth, depth_scale)
    except ImageEncodingError as err:
        raise FrameError(GraspResult.ERROR_UNSUPPORTED_ENCODING, f'depth image: {err}') from err
    height, width = rgb.shape[:2]
    if depth.shape[:2] != (height, width):
        raise FrameError(
            GraspResult.ERROR_SIZE_MISMATCH,
            f'depth is {depth.shape[1]}x{depth.shape[0]} but colour is {width}x{height}; '
            'subscribe to the depth aligned to colour (align_depth.enable:=true)',
        )
    warnings: list[str] = []
    intrinsics = _intrinsics_for(frame.camera_info, width, height, warnings)
    if invalid_count:
        # 32FC1 marks holes with NaN (and sometimes inf); they now read as 0, "no depth".
        warnings.append(f'{invalid_count} NaN/inf/negative depth pixels treated as invalid')
    if not np.any(depth > 0):
        raise FrameError(
            GraspResult.ERROR_INVALID_DEPTH, 'depth image has no valid pixel (all zero, negative, NaN or inf)'
        )
    return DecodedFrame(rgb, depth, intrinsics, warnings)


def _intrinsics_for(info: object, width: int, height: int, warnings: list[str]) -> CameraIntrinsics:
    try:
        intrinsics = camera_info_to_intrinsics(info)
    except ValueError as err:
        raise FrameError(GraspResult.ERROR_NO_CAMERA_INFO, f'camera_info is unusable: {err}') from err
    if (intrinsics.width, intrinsics.height) == (width, height):
        return intrinsics
    # Same aspect ratio: the camera_info belongs to another resolution of the same stream.
    if abs(intrinsics.width * height - intrinsics.height * width) <= max(width, height):
        warnings.append(
            f'camera_info is {intrinsics.width}x{intrinsics.height}, colour {width}x{height}: '
            'intrinsics rescaled'
        )
        return intrinsics.scaled(width, height)
    raise FrameError(
        GraspResult.ERROR_SIZE_MISMATCH,
        f'camera_info is {intrinsics.width}x{intrinsics.height} but colour is {width}x{height}',
    )
