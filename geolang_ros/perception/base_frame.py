"""Camera pose in the robot base frame at a frame's stamp, from the hand-eye calibration."""

from __future__ import annotations

from typing import Any

import numpy as np

from geolang_core.handeye import EYE_IN_HAND
from geolang_ros.perception.tool_pose_buffer import ToolPoseBuffer


class BaseFrameResolver:
    """T_base_cam for a colour stamp.

    Eye-to-hand: the calibration's fixed transform. Eye-in-hand: T_base_tool (the tool pose nearest
    the stamp) . T_tool_cam. Without a calibration there is no base frame.
    """

    def __init__(self, calibration: Any | None, tool_poses: ToolPoseBuffer, max_gap_s: float) -> None:
        self.calibration = calibration
        self.tool_poses = tool_poses
        self.max_gap_ns = int(max_gap_s * 1e9)

    @property
    def eye_in_hand(self) -> bool:
        return self.calibration is not None and self.calibration.mode == EYE_IN_HAND

    def base_from_camera(self, stamp_ns: int) -> tuple[np.ndarray | None, str]:
        """(T_base_cam, '') or (None, reason the base-frame grasp is unavailable)."""
        if self.calibration is None:
            return (
                None,
                'no hand-eye calibration loaded (calibration_file is empty): camera-frame result only',
            )
        if not self.eye_in_hand:
            return np.asarray(self.calibration.base_from_camera(), dtype=float), ''
        T_base_tool, reason = self.tool_poses.nearest(stamp_ns, self.max_gap_ns)
        if T_base_tool is None:
            return None, f'eye-in-hand: {reason}; base-frame grasp unavailable'
        return np.asarray(self.calibration.base_from_camera(T_base_tool), dtype=float), ''
