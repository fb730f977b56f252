"""The perception node in-process with real rclpy: outputs, query ids, bad inputs and queue overflow."""

from __future__ import annotations

import time

import numpy as np
import pytest
from geolang_msgs.msg import GraspResult
from geolang_msgs.srv import QueryGrasp
from visualization_msgs.msg import Marker

from geolang_core.camera import CameraIntrinsics
from geolang_ros.camera_info import intrinsics_to_camera_info
from geolang_ros.image_conversions import numpy_to_image
from geolang_ros.perception.result_building import matrix_from_pose
from tests.perception.graph import Graph

# Square frames: the tiny model's letterbox then has no padding, so its (random) grasp peaks all land
# on the image and the happy path is deterministic without a trained checkpoint.
SIZE = 160
K = CameraIntrinsics(fx=150.0, fy=150.0, cx=79.5, cy=79.5, width=SIZE, height=SIZE)


def _scene() -> tuple[np.ndarray, np.ndarray]:
    rgb = np.full((SIZE, SIZE, 3), 90, np.uint8)
    rgb[50:110, 40:120] = (220, 40, 40)
    depth = np.full((SIZE, SIZE), 0.60, np.float32)
    depth[50:110, 40:120] = 0.55
    return rgb, depth


@pytest.fixture()
def streaming(graph):
    rgb, depth = _scene()
    graph.camera.set_frame(rgb, depth, K)
    graph.streaming = True
    yield graph
    graph.streaming = False


def test_query_publishes_result_mask_grasp_and_markers(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, max_frame_age=1.0)
    result = graph.query('the red box', 'ok1')
    assert result.query == 'the red box' and result.success, result.message
    assert result.error_code == GraspResult.ERROR_NONE
    assert result.header.frame_id == 'camera_color_optical_frame'
    assert (result.mask.width, result.mask.height, result.mask.encoding) == (SIZE, SIZE, 'mono8')
    assert result.candidates and result.candidates[0].pose.header.frame_id == 'camera_color_optical_frame'
    assert not result.base_grasp_valid and 'calibration' in result.message
    assert result.total_time_ms >= result.inference_time_ms > 0
    graph.wait_for(lambda: graph.messages('markers'), 5, 'markers')
    masks = graph.messages('mask')
    assert masks and masks[-1].header.stamp == result.header.stamp
    grasp = graph.messages('grasp')[-1]
    assert grasp.pose == result.candidates[0].pose.pose
    markers = graph.messages('markers')[-1].markers
    assert markers[0].action == Marker.DELETEALL
    assert {m.ns for m in markers[1:]} == {'geolang_grippers', 'geolang_target'}
    assert not graph.messages('grasp_base')  # no calibration: never published
    graph.wait_for(lambda: graph.messages('overlay'), 5, 'the overlay')
    overlay = graph.messages('overlay')[-1]
    assert (overlay.encoding, overlay.width, overlay.height) == ('rgb8', SIZE, SIZE)


def test_topic_queries_without_an_id_get_q_numbers_in_order(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, max_frame_age=1.0)
    graph.send('the red box')
    graph.send('   ')
    graph.wait_for(lambda: graph.results('q1') and graph.results('q2'), 10, 'q1 and q2')
    assert graph.results('q1')[0].success
    assert graph.results('q2')[0].error_code == GraspResult.ERROR_EMPTY_QUERY


def test_no_frame_within_the_timeout(predictor, graph):
    graph.start_node(predictor, query_timeout=0.3)
    result = graph.query('the red box', 'noframe')
    assert result.error_code == GraspResult.ERROR_NO_FRAME
    assert 'within 0.30 s' in result.message and 'no camera_info' in result.message


def _calibration_file(tmp_path, mode: str, T: np.ndarray) -> str:
    from geolang_core.handeye import HandEyeCalibration, save_calibration

    path = tmp_path / f'{mode}.yaml'
    save_calibration(HandEyeCalibration(mode=mode, transform=T), path, kind='geolang')
    return str(path)


def _transform(yaw: float, t: list[float], looking_down: bool = False) -> np.ndarray:
    """Rotation about z by ``yaw``; ``looking_down`` turns z to point down first, as a camera above
    the table has it (its grasps then land inside the workspace, above the table)."""
    from geolang_core.transforms import make_transform, rotation_about_z

    R = rotation_about_z(yaw)
    if looking_down:
        R = R @ np.diag([1.0, -1.0, -1.0])
    return make_transform(R, t)


def test_eye_to_hand_base_grasp_uses_the_fixed_camera_pose(predictor, streaming, tmp_path):
    graph = streaming
    T_base_cam = _transform(0.5, [0.4, -0.1, 0.7], looking_down=True)
    graph.start_node(predictor, calibration_file=_calibration_file(tmp_path, 'eye_to_hand', T_base_cam))
    result = graph.query('the red box', 'e2h')
    assert result.success and result.base_grasp_valid, result.message
    T_cam_grasp = matrix_from_pose(result.candidates[0].pose.pose)
    T_base_grasp = matrix_from_pose(result.base_grasp.pose.pose)
    assert np.allclose(T_base_grasp, T_base_cam @ T_cam_grasp, atol=1e-5)
    assert result.base_grasp.pose.header.frame_id == 'base_link'
    graph.wait_for(lambda: graph.messages('grasp_base'), 5, '/geolang/grasp_base')
    assert graph.messages('grasp_base')[-1].pose == result.base_grasp.pose.pose


def test_eye_in_hand_composes_the_tool_pose_at_the_frame_stamp(predictor, streaming, tmp_path):
    graph = streaming
    T_tool_cam = _transform(-0.3, [0.05, 0.0, 0.08])
    path = _calibration_file(tmp_path, 'eye_in_hand', T_tool_cam)
    graph.start_node(predictor, calibration_file=path, calibration_type='geolang')
    missing = graph.query('the red box', 'eih-missing')
    assert missing.success and not missing.base_grasp_valid
    assert 'no tool pose received yet' in missing.message
    assert missing.candidates  # the camera-frame result is still there
    T_base_tool = _transform(1.2, [0.3, 0.2, 0.8], looking_down=True)
    graph.feed_tool_pose(T_base_tool)
    try:
        graph.wait_for(lambda: graph.node.counters.tool_poses > 2, 5, 'tool poses')
        result = graph.query('the red box', 'eih')
    finally:
        graph.feed_tool_pose(None)
    assert result.base_grasp_valid, result.message
    T_cam_grasp = matrix_from_pose(result.candidates[0].pose.pose)
    expected = T_base_tool @ T_tool_cam @ T_cam_grasp
    assert np.allclose(matrix_from_pose(result.base_grasp.pose.pose), expected, atol=1e-5)


def _broken(graph: Graph, color=None, depth=None, info=True) -> None:
    rgb, depth_m = _scene()
    color = numpy_to_image(rgb, 'rgb8') if color is None else color
    depth = numpy_to_image((depth_m * 1000).astype(np.uint16), '16UC1') if depth is None else depth
    for msg in (color, depth):
        msg.header.frame_id = 'camera_color_optical_frame'
    graph.camera.set_messages(color, depth, intrinsics_to_camera_info(K) if info else None)


def _yuv_colour():
    msg = numpy_to_image(np.zeros((SIZE, 2 * SIZE), np.uint8), 'mono8')
    msg.width, msg.encoding = SIZE, 'yuv422'
    return msg


def _nan_depth(fraction_rows: int) -> object:
    _, depth = _scene()
    depth[:fraction_rows] = np.nan
    depth[fraction_rows : fraction_rows + 2] = np.inf
    return numpy_to_image(depth, '32FC1')


@pytest.mark.parametrize(
    ('case', 'make', 'code', 'words'),
    [
        ('encoding', lambda: {'color': _yuv_colour()}, GraspResult.ERROR_UNSUPPORTED_ENCODING, "'yuv422'"),
        (
            'size',
            lambda: {'depth': numpy_to_image(np.full((120, 80), 550, np.uint16), '16UC1')},
            GraspResult.ERROR_SIZE_MISMATCH,
            'depth is 80x120 but colour is 160x160',
        ),
        ('camera_info', lambda: {'info': False}, GraspResult.ERROR_NO_CAMERA_INFO, 'no camera_info'),
        ('all_nan', lambda: {'depth': _nan_depth(SIZE)}, GraspResult.ERROR_INVALID_DEPTH, 'no valid pixel'),
        (
            'no_depth_at_grasp',
            lambda: {'depth': _depth_only_at_corner()},
            GraspResult.ERROR_INVALID_DEPTH,
            'depth',
        ),
    ],
)
def test_bad_inputs_get_one_coded_result(predictor, graph, case, make, code, words):
    _broken(graph, **make())
    graph.streaming = True
    try:
        graph.start_node(predictor, max_frame_age=1.0)
        result = graph.query('the red box', f'bad-{case}')
    finally:
        graph.streaming = False
    assert not result.success
    assert result.error_code == code, result.message
    assert words in result.message
    assert result.header.frame_id == 'camera_color_optical_frame'


def _depth_only_at_corner():
    depth = np.zeros((SIZE, SIZE), np.uint16)
    depth[0, 0] = 550  # valid depth exists, but not at any grasp centre
    return numpy_to_image(depth, '16UC1')


def test_nan_depth_pixels_are_invalid_with_a_warning(predictor, graph):
    _broken(graph, depth=_nan_depth(10))
    graph.streaming = True
    try:
        graph.start_node(predictor, max_frame_age=1.0)
        result = graph.query('the red box', 'some-nan')
    finally:
        graph.streaming = False
    assert result.success, result.message
    assert '1920 NaN/inf/negative depth pixels treated as invalid' in result.message


def test_an_over_long_query_is_truncated_with_a_warning(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, max_frame_age=1.0)
    text = ' '.join(['the very small red box left of the blue bowl'] * 12)
    result = graph.query(text, 'long')
    assert result.query == text
    assert 'truncated' in result.message


def test_queue_overflow_gets_explicit_errors_and_fifo_service(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, queue_size=1, max_frame_age=1.0)
    ids = [f'burst{i}' for i in range(5)]
    for query_id in ids:
        graph.send(f'[id={query_id}] the red box')
    graph.wait_for(lambda: all(graph.results(i) for i in ids), 30, 'every burst result')
    time.sleep(0.1)
    results = [r for r in graph.messages('result') if r.query_id in ids]
    assert sorted(r.query_id for r in results) == ids  # exactly one each
    full = [r for r in results if r.error_code == GraspResult.ERROR_QUEUE_FULL]
    served = [r.query_id for r in results if r.error_code != GraspResult.ERROR_QUEUE_FULL]
    assert full and all('queue is full (1 waiting)' in r.message for r in full)
    assert served == sorted(served) and served[0] == 'burst0'  # first in, first out


def test_query_service_answers_with_the_callers_id(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, max_frame_age=1.0)
    assert graph.client.wait_for_service(timeout_sec=5)
    future = graph.client.call_async(QueryGrasp.Request(query='the red box', query_id='svc-1', timeout=1.0))
    graph.wait_for(future.done, 30, 'the service response')
    result = future.result().result
    assert result.query_id == 'svc-1' and result.success, result.message
    graph.wait_for(lambda: graph.results('svc-1'), 5, 'the published copy')
    future = graph.client.call_async(QueryGrasp.Request(query='  '))
    graph.wait_for(future.done, 30, 'the service response')
    assert future.result().result.query_id == 's1'
    assert future.result().result.error_code == GraspResult.ERROR_EMPTY_QUERY


def test_diagnostics_report_inputs_and_results(predictor, streaming):
    graph = streaming
    graph.start_node(predictor, diagnostics_period=0.2, max_frame_age=1.0)
    graph.query('the red box', 'diag')
    graph.wait_for(
        lambda: any(
            dict((kv.key, kv.value) for kv in d.status[0].values).get('results_published') == '1'
            for d in graph.messages('diagnostics')
        ),
        5,
        'diagnostics after the result',
    )
    values = {kv.key: kv.value for kv in graph.messages('diagnostics')[-1].status[0].values}
    assert int(values['color_received']) > 0 and int(values['frames_synced']) > 0
