"""Base grasps that would lie are marked invalid with a reason: tool pose too far in time, arm moved
since the frame, below the table, outside the workspace. Unit checks first, then the node end to end."""

from __future__ import annotations

import time

import numpy as np
import pytest

from geolang_core.camera import D405_640x480
from geolang_core.postprocess.support_plane import fit_support_plane
from geolang_ros.perception.base_frame import BaseFrameResolver
from geolang_ros.perception.base_grasp_checks import (
    BaseGraspLimits,
    arm_moved_reason,
    table_reason,
    workspace_reason,
)
from geolang_ros.perception.parameters import PerceptionParameters
from geolang_ros.perception.tool_pose_buffer import ToolPoseBuffer
from tests.perception.test_perception_node import K, _calibration_file, _scene, _transform

LIMITS = BaseGraspLimits.from_parameters(PerceptionParameters())


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def _camera_over_table(height: float, tilt_deg: float = 0.0) -> np.ndarray:
    """T_base_cam of a camera ``height`` above the base's z = 0, looking down (optical z = -base z)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    a = np.radians(tilt_deg)
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    T[:3, :3] = Rx @ T[:3, :3]
    T[:3, 3] = [0.35, 0.0, height]
    return T


def _table_plane(distance: float):
    """The support plane fitted to a flat table ``distance`` in front of the camera."""
    K = D405_640x480
    return fit_support_plane(np.full((K.height, K.width), distance, np.float32), K)


def test_the_table_seen_at_its_height_in_the_base_frame_passes():
    plane = _table_plane(0.35)
    assert plane is not None
    assert table_reason(_camera_over_table(0.35), plane, (0.35, 0.0), LIMITS) == ''
    assert table_reason(_camera_over_table(0.36), plane, (0.35, 0.0), LIMITS) == ''  # 1 cm: noise


def test_a_tool_pose_that_does_not_match_the_frame_moves_the_table_and_is_named():
    plane = _table_plane(0.35)
    reason = table_reason(_camera_over_table(0.41), plane, (0.35, 0.0), LIMITS)
    assert 'lies at z 0.060 m' in reason and 'table_z 0.000' in reason
    tilted = table_reason(_camera_over_table(0.35, tilt_deg=40.0), plane, (0.35, 0.0), LIMITS)
    assert 'tilted 40 deg' in tilted


def test_the_table_check_is_off_without_a_plane_or_a_tolerance():
    plane = _table_plane(0.35)
    off = BaseGraspLimits(**{**LIMITS.__dict__, 'table_tolerance_m': 0.0})
    assert table_reason(_camera_over_table(0.6), plane, (0.35, 0.0), off) == ''
    assert table_reason(_camera_over_table(0.6), None, (0.35, 0.0), LIMITS) == ''


def test_workspace_accepts_a_grasp_on_the_table_in_reach():
    assert workspace_reason(_at(0.35, -0.1, 0.02), LIMITS) == ''
    assert workspace_reason(_at(0.35, -0.1, -0.005), LIMITS) == ''  # depth noise at the table top


def test_a_grasp_below_the_table_is_named_with_its_depth():
    reason = workspace_reason(_at(0.35, -0.1, -0.12), LIMITS)
    assert 'below the table plane' in reason and '11.0 cm' in reason and 'min_grasp_z -0.010' in reason


@pytest.mark.parametrize(
    ('position', 'words'),
    [
        ((0.95, 0.0, 0.1), 'x 0.950 not in [-0.700, 0.700]'),
        ((0.2, -0.8, 0.1), 'y -0.800 not in [-0.700, 0.700]'),
        ((0.2, 0.1, 0.9), 'z 0.900 not in [-0.010, 0.700]'),
    ],
)
def test_a_grasp_outside_the_workspace_names_the_axis(position, words):
    reason = workspace_reason(_at(*position), LIMITS)
    assert 'outside the workspace' in reason and words in reason


def test_a_non_finite_grasp_is_invalid():
    assert 'not finite' in workspace_reason(_at(np.nan, 0.0, 0.1), LIMITS)


def test_arm_motion_within_tolerance_is_fine_and_beyond_it_is_named():
    still = _transform(0.3, [0.3, 0.1, 0.4], looking_down=True)
    assert arm_moved_reason(still, still @ _at(0.003, 0.0, 0.0), 0.1, LIMITS) == ''
    reason = arm_moved_reason(still, still @ _at(0.0, 0.04, 0.0), 0.5, LIMITS)
    assert 'the arm has moved since the frame' in reason and '40.0 mm' in reason
    turned = still @ _transform(np.radians(5.0), [0.0, 0.0, 0.0])
    assert '5.0 deg' in arm_moved_reason(still, turned, 0.5, LIMITS)


def test_resolver_names_each_eye_in_hand_failure():
    poses = ToolPoseBuffer()
    from geolang_core.handeye import HandEyeCalibration

    resolver = BaseFrameResolver(HandEyeCalibration('eye_in_hand', np.eye(4)), poses, 0.2, LIMITS)
    assert 'no tool pose received yet' in resolver.resolve(10**9).invalid_reason
    T = _transform(0.0, [0.3, 0.0, 0.5], looking_down=True)
    poses.add(10**9, T)
    far = resolver.resolve(3 * 10**9)
    assert (
        far.T_base_cam is None and 'nearest tool pose is 2.000 s from the frame stamp' in far.invalid_reason
    )
    fine = resolver.resolve(10**9 + 50_000_000)
    assert fine.invalid_reason == '' and np.allclose(fine.T_base_cam, T)
    poses.add(2 * 10**9, T @ _at(0.05, 0.0, 0.0))  # the arm went on 5 cm
    moved = resolver.resolve(10**9)
    assert np.allclose(moved.T_base_cam, T)  # the pose at the frame is still the one used
    assert 'the arm has moved since the frame' in moved.invalid_reason and '+1.00 s' in moved.invalid_reason


# -- the node end to end: the reason travels in the result, and nothing is sent on /geolang/grasp_base


@pytest.fixture()
def streaming(graph):
    rgb, depth = _scene()
    graph.camera.set_frame(rgb, depth, K)
    graph.streaming = True
    yield graph
    graph.streaming = False


def _invalid(result, words: str) -> None:
    assert result.success and result.candidates, result.message
    assert not result.base_grasp_valid
    assert words in result.base_grasp_invalid_reason, result.base_grasp_invalid_reason
    assert 'base grasp invalid: ' + result.base_grasp_invalid_reason in result.message


def test_eye_to_hand_camera_below_the_table_gives_an_invalid_base_grasp(predictor, streaming, tmp_path):
    graph = streaming
    # A fixed camera 0.3 m above the base looking down at a scene 0.55 m away: 25 cm under the table.
    T_base_cam = _transform(0.0, [0.35, 0.0, 0.3], looking_down=True)
    graph.start_node(predictor, calibration_file=_calibration_file(tmp_path, 'eye_to_hand', T_base_cam))
    result = graph.query('the red box', 'below')
    _invalid(result, 'below the table plane')
    assert result.base_grasp.pose.header.frame_id == 'base_link'  # kept for inspection
    assert result.base_grasp.pose.pose.position.z < -0.2
    time.sleep(0.2)
    assert not graph.messages('grasp_base')


def test_eye_to_hand_camera_out_of_reach_gives_an_invalid_base_grasp(predictor, streaming, tmp_path):
    graph = streaming
    T_base_cam = _transform(0.0, [1.5, 0.0, 0.7], looking_down=True)
    graph.start_node(predictor, calibration_file=_calibration_file(tmp_path, 'eye_to_hand', T_base_cam))
    _invalid(graph.query('the red box', 'reach'), 'outside the workspace: x 1.')


def _eye_in_hand(graph, predictor, tmp_path, **params):
    T_tool_cam = _transform(-0.3, [0.05, 0.0, 0.08])
    path = _calibration_file(tmp_path, 'eye_in_hand', T_tool_cam)
    graph.start_node(predictor, calibration_file=path, calibration_type='geolang', **params)
    return _transform(1.2, [0.3, 0.2, 0.8], looking_down=True)


def test_a_tool_pose_too_far_in_time_from_the_frame_gives_an_invalid_base_grasp(
    predictor, streaming, tmp_path
):
    graph = streaming
    # Feedback stamped 3 s before each frame. A smaller lag can pass honestly: the query may use a
    # frame up to max_frame_age (0.5 s) old, and by the time it is resolved the feedback stamped at
    # that frame may have come in with a later one.
    graph.feed_tool_pose(_eye_in_hand(graph, predictor, tmp_path), lag_s=3.0)
    graph.wait_for(lambda: graph.node.counters.tool_poses > 2, 5, 'tool poses')
    result = graph.query('the red box', 'late')
    _invalid(result, 's from the frame stamp (limit 0.200 s)')


def test_the_arm_moving_after_the_frame_gives_an_invalid_base_grasp(predictor, streaming, tmp_path):
    graph = streaming
    T_base_tool = _eye_in_hand(graph, predictor, tmp_path, max_frame_age=10.0)
    graph.feed_tool_pose(T_base_tool)
    graph.wait_for(lambda: graph.node.counters.tool_poses > 2, 5, 'tool poses')
    assert graph.query('the red box', 'still').base_grasp_valid  # before: the same frames are fine
    # The camera stops (a replayed bag ends, a USB hiccup) while the arm goes on: the newest frame
    # was taken where the arm no longer is.
    graph.streaming = False
    time.sleep(0.3)
    frame_stamp_ns = graph.node.frames.latest().color.header.stamp
    later = frame_stamp_ns.sec * 1_000_000_000 + frame_stamp_ns.nanosec + 400_000_000
    graph.publish_tool_pose(T_base_tool @ _at(0.0, 0.08, 0.0), later)
    graph.wait_for(lambda: graph.node.tool_poses.newest()[0] == later, 5, 'the moved tool pose')
    result = graph.query('the red box', 'moved')
    _invalid(result, 'the arm has moved since the frame')
    assert '80.0 mm' in result.base_grasp_invalid_reason


def test_a_tool_pose_from_the_posestamped_topic_still_works(predictor, streaming, tmp_path):
    graph = streaming
    T_base_tool = _eye_in_hand(
        graph, predictor, tmp_path, tool_pose_topic='/dobot/tool_pose', tool_pose_from_tf=False
    )
    graph.feed_tool_pose(T_base_tool, via='topic')
    graph.wait_for(lambda: graph.node.counters.tool_poses > 2, 5, 'tool poses')
    result = graph.query('the red box', 'topic')
    assert result.base_grasp_valid and result.base_grasp_invalid_reason == '', result.message
