"""Grasp -> tool pose mapping (yaw, 180° symmetry) and the checked pick plan."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geolang_core.transforms import matrix_to_quaternion
from geolang_ros.dobot.grasp_pose import grasp_rotation_to_tool_euler, nearest_symmetric_yaw, tool_yaw_deg
from geolang_ros.dobot.pick_sequence import PickConfig, PickRefusedError, plan_pick

HOME = (0.0, 0.0, -90.0, 0.0, 90.0, 0.0)
HOME_POSE = (345.01, -117.5, 415.39, 180.0, 0.0, -90.0)


def top_down_quaternion(closing_yaw_deg: float) -> np.ndarray:
    """Grasp frame with z (approach) straight down and x (closing) at ``closing_yaw_deg`` in the base."""
    c, s = math.cos(math.radians(closing_yaw_deg)), math.sin(math.radians(closing_yaw_deg))
    x, z = np.array([c, s, 0.0]), np.array([0.0, 0.0, -1.0])
    return matrix_to_quaternion(np.column_stack([x, np.cross(z, x), z]))


@pytest.mark.parametrize(
    ('closing_yaw', 'current_yaw', 'expected'),
    [
        (30, 0, 30),
        (30, 180, -150),
        (-100, 0, 80),
        (-100, -90, -100),
        (179, 0, -1),
        (90, 90, 90),
        (90, -80, -90),
    ],
)
def test_yaw_is_the_closing_axis_or_its_half_turn_nearest_the_current_yaw(closing_yaw, current_yaw, expected):
    euler = grasp_rotation_to_tool_euler(top_down_quaternion(closing_yaw), (0, 0, 0, 180, 0, current_yaw))
    assert euler[:2] == (180.0, 0.0)
    assert math.isclose(euler[2], expected, abs_tol=1e-6)


def test_yaw_helpers():
    assert math.isclose(tool_yaw_deg(HOME_POSE), -90.0, abs_tol=1e-6)
    assert nearest_symmetric_yaw(170, -170) == -10 or nearest_symmetric_yaw(170, -170) == 170


def test_tilted_or_vertical_closing_grasps_are_refused():
    tilted = matrix_to_quaternion(np.eye(3))  # approach straight up
    with pytest.raises(ValueError, match='deg from straight down'):
        grasp_rotation_to_tool_euler(tilted, HOME_POSE)


def test_plan_has_the_seven_steps_with_expected_coordinates():
    config = PickConfig(approach_distance=0.1, lift_distance=0.15, tcp_offset=0.02)
    steps = plan_pick((0.35, 0.05, 0.03), top_down_quaternion(0.0), 0.05, HOME, HOME_POSE, config)
    assert [s.name for s in steps] == ['pre_grasp', 'open', 'descend', 'close', 'lift', 'drop_off', 'home']
    # current yaw -90: the closing yaw 0 is turned to its half turn? |0 - -90| = |180 - -90| -> keeps 0
    assert steps[0].command_text == 'MovJ(pose={350,50,150,180,0,0},user=0,tool=0,a=50,v=50)'
    assert steps[2].command_text == 'MovL(pose={350,50,50,180,0,0},user=0,tool=0,a=50,v=50)'
    assert steps[3].command_text == 'ToolDO(1,1)'
    assert steps[4].command_text == 'MovL(pose={350,50,200,180,0,0},user=0,tool=0,a=50,v=50)'
    assert steps[5].command_text == 'MovJ(pose={250,-300,250,180,0,0},user=0,tool=0,a=50,v=50); ToolDO(1,0)'
    assert steps[6].command_text == 'MovJ(joint={0,0,-90,0,90,0},a=50,v=50)'


@pytest.mark.parametrize(
    ('position', 'width', 'message'),
    [
        ((0.80, 0.0, 0.05), 0.05, r'grasp x = 0.800 m is outside the workspace \[0.150, 0.550\] m'),
        ((0.30, 0.0, -0.01), 0.05, 'grasp z = -0.010 m is outside the workspace'),
        ((0.30, 0.0, 0.002), 0.05, 'below the table limit 0.005 m'),
        ((0.30, 0.0, 0.05), 0.20, 'exceeds the gripper opening'),
        ((float('nan'), 0.0, 0.05), 0.05, 'outside the workspace'),
    ],
)
def test_plan_refuses_before_sending_anything(position, width, message):
    with pytest.raises(PickRefusedError, match=message):
        plan_pick(position, top_down_quaternion(0.0), width, HOME, HOME_POSE, PickConfig())


def test_plan_refuses_a_pose_out_of_reach():
    config = PickConfig(workspace_max=(0.9, 0.35, 0.4))
    with pytest.raises(
        PickRefusedError,
        match=r'descend pose \(620.0, 0.0, 100.0, 180.0, 0.0, 0.0\) is out of reach: .*625 mm',
    ):
        plan_pick((0.62, 0.0, 0.1), top_down_quaternion(0.0), 0.05, HOME, HOME_POSE, config)
