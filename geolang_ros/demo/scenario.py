"""The demo cell's fixed geometry: where the Nova 2 stands on the generator's table, and the D405 mount.

Frames (metres):

* ``world``: the synthetic-data generator's frame; the table top is z = 0, objects lie around the origin.
* ``base_link``: the Nova 2 base (DOBOT user frame 0), standing on the table ``BASE_IN_WORLD`` away from the
  scene centre, with the same orientation as world. Table objects then land at x ~ 0.2-0.5 m, inside the
  driver's default workspace box (x 0.15-0.55, y +-0.35, z 0-0.40) and the arm's 625 mm reach.
* ``Link6``: the flange (DOBOT tool frame 0). ``T_TOOL_CAM`` is the eye-in-hand camera mount: the D405 sits
  beside the gripper, 65 mm off the flange axis and 30 mm out along it, turned 90 deg about the flange z and
  tipped 8 deg towards the gripper axis, so it looks at the spot under the gripper.

No ROS here: the bag builder, the demo and the tests share these numbers.
"""

from __future__ import annotations

import math

import numpy as np

from geolang_core.transforms import make_transform

BASE_FRAME = 'base_link'
TOOL_FRAME = 'Link6'
CAMERA_FRAME = 'camera_color_optical_frame'
CALIBRATION_NAME = 'nova2_d405_eye_in_hand'

# Robot base in the generator's world frame (same orientation): the scene centre is 0.35 m in front of it.
BASE_IN_WORLD = (-0.35, 0.0, 0.0)
TABLE_HEIGHT_IN_BASE = 0.0

# Where the driver's home joints put the flange (deg): looking straight down over the table.
HOME_JOINTS_DEG = (0.0, 0.0, -90.0, 0.0, 90.0, 0.0)


def _rotation_zy(turn_z_deg: float, tilt_y_deg: float) -> np.ndarray:
    cz, sz = math.cos(math.radians(turn_z_deg)), math.sin(math.radians(turn_z_deg))
    cy, sy = math.cos(math.radians(tilt_y_deg)), math.sin(math.radians(tilt_y_deg))
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    return Rz @ Ry


def base_in_world() -> np.ndarray:
    """Pose of ``base_link`` in the generator's world frame."""
    return make_transform(np.eye(3), BASE_IN_WORLD)


def camera_in_tool() -> np.ndarray:
    """The eye-in-hand mount: camera optical frame in the flange frame (what easy_handeye2 stores)."""
    # Optical z ~ flange z (both point at the table when the flange looks down), tipped 8 deg towards the
    # flange axis: it crosses the axis about 0.35 m out, where the objects are.
    return make_transform(_rotation_zy(90.0, -8.0), (0.0, 0.065, 0.030))
