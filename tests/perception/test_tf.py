"""TF: tf2_msgs is wire-compatible with ROS 2 Jazzy's; the node publishes the hand-eye transform on
/tf_static, takes the tool pose from /tf and publishes its valid base grasps as a TF frame."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tf2_msgs.msg import TFMessage

from geolang_ros import qos
from geolang_ros.perception.result_building import matrix_from_pose
from geolang_ros.perception.tf_frames import matrix_from_transform, tool_poses_in, transform_msg
from tests.perception.test_perception_node import K, _scene, _transform

REPO = Path(__file__).resolve().parents[2]
CALIBRATION = REPO / 'bags' / 'nova2_d405_eye_in_hand.calib'
# The RIHS01 hash of the real Jazzy tf2_msgs/msg/TFMessage, the same from rosidl (share/tf2_msgs/msg/
# TFMessage.json) and from rosbags' Jazzy type store; a different field or type name changes it.
TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def _sample() -> TFMessage:
    header_T = _transform(0.4, [0.1, -0.2, 0.3], looking_down=True)
    msg = TFMessage(transforms=[transform_msg(header_T, 'base_link', 'Link6')])
    msg.transforms[0].header.stamp.sec, msg.transforms[0].header.stamp.nanosec = 17, 250
    return msg


def test_tf2_msgs_has_the_real_type_and_hash():
    import tf2_msgs
    from rosbags.typesys import Stores, get_typestore

    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'
    }
    # <prefix>/lib/pythonX.Y/site-packages/tf2_msgs -> <prefix>/share/tf2_msgs (venv or /opt/ros).
    description = Path(tf2_msgs.__file__).resolve().parents[4] / 'share/tf2_msgs/msg/TFMessage.json'
    hashes = json.loads(description.read_text())['type_hashes']
    assert hashes[0] == {'type_name': 'tf2_msgs/msg/TFMessage', 'hash_string': TFMESSAGE_HASH}
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01('tf2_msgs/msg/TFMessage') == TFMESSAGE_HASH


def test_tf2_msgs_cdr_reads_both_ways_with_rosbags_jazzy():
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore

    store, sample = get_typestore(Stores.ROS2_JAZZY), _sample()
    raw = serialize_message(sample)
    decoded = store.deserialize_cdr(raw, 'tf2_msgs/msg/TFMessage')
    first = decoded.transforms[0]
    assert (first.header.frame_id, first.child_frame_id, first.header.stamp.nanosec) == (
        'base_link',
        'Link6',
        250,
    )
    # Same layout: rosbags' encoding of what it decoded has rclpy's length (padding bytes may differ)
    # and decodes in rclpy to the message sent.
    theirs = bytes(store.serialize_cdr(decoded, 'tf2_msgs/msg/TFMessage'))
    assert len(theirs) == len(raw)
    back = deserialize_message(theirs, TFMessage)
    assert back.transforms[0].header == sample.transforms[0].header
    assert np.allclose(matrix_from_transform(back.transforms[0]), matrix_from_transform(sample.transforms[0]))


def test_tool_poses_are_read_from_the_base_to_tool_edge_only():
    msg = _sample()
    msg.transforms.append(transform_msg(np.eye(4), 'Link6', 'camera_color_optical_frame'))
    msg.transforms.append(transform_msg(np.eye(4), 'world', 'Link6'))
    poses = tool_poses_in(msg, '/base_link', 'Link6')
    assert len(poses) == 1 and poses[0][0] == 17 * 10**9 + 250
    assert np.allclose(poses[0][1], matrix_from_transform(msg.transforms[0]))


def test_the_bundled_calibration_is_on_tf_static_and_grasps_on_tf(predictor, graph):
    from geolang_core.handeye import load_calibration

    rgb, depth = _scene()
    graph.camera.set_frame(rgb, depth, K)
    graph.start_node(predictor, calibration_file=str(CALIBRATION), calibration_type='easy_handeye2')
    # A late joiner, as RViz would be: /tf_static is transient-local, so the transform is still there.
    static: list[TFMessage] = []
    listener = graph.helper.create_subscription(
        TFMessage, '/tf_static', static.append, qos.TF_STATIC_LISTENER_QOS
    )
    try:
        graph.wait_for(lambda: static, 10, '/tf_static')
    finally:
        graph.helper.destroy_subscription(listener)
    infos = graph.helper.get_publishers_info_by_topic('/tf_static')
    mine = [i for i in infos if i.node_name == 'perception_node']
    assert mine and mine[0].topic_type == 'tf2_msgs/msg/TFMessage'
    assert str(mine[0].topic_type_hash) == TFMESSAGE_HASH
    [hand_eye] = static[0].transforms
    assert (hand_eye.header.frame_id, hand_eye.child_frame_id) == ('Link6', 'camera_color_optical_frame')
    calibration = load_calibration(str(CALIBRATION), 'easy_handeye2')
    assert np.allclose(matrix_from_transform(hand_eye), calibration.transform, atol=1e-9)

    # The tool pose comes from base_link -> Link6 on /tf, as the driver publishes it.
    T_base_tool = _transform(0.7, [0.35, 0.05, 0.75], looking_down=True)
    graph.feed_tool_pose(T_base_tool, via='tf')
    graph.streaming = True
    try:
        graph.wait_for(lambda: graph.node.counters.tool_poses > 2, 5, 'tool poses from /tf')
        result = graph.query('the red box', 'tf')
    finally:
        graph.streaming = False
    assert result.base_grasp_valid, result.message
    T_cam_grasp = matrix_from_pose(result.candidates[0].pose.pose)
    expected = T_base_tool @ calibration.transform @ T_cam_grasp
    assert np.allclose(matrix_from_pose(result.base_grasp.pose.pose), expected, atol=1e-5)

    def grasp_frames():
        return [t for m in graph.messages('tf') for t in m.transforms if t.child_frame_id == 'geolang_grasp']

    graph.wait_for(grasp_frames, 5, 'the grasp frame on /tf')
    [grasp] = grasp_frames()
    assert grasp.header.frame_id == 'base_link' and grasp.header.stamp == result.header.stamp
    assert np.allclose(matrix_from_transform(grasp), expected, atol=1e-5)


def test_the_hand_eye_transform_hangs_from_the_tool_or_the_base():
    from builtin_interfaces.msg import Time

    from geolang_core.handeye import HandEyeCalibration
    from geolang_ros.perception.tf_frames import hand_eye_message

    T = _transform(0.2, [0.01, 0.06, 0.03])
    for mode, parent in (('eye_in_hand', 'Link6'), ('eye_to_hand', 'base_link')):
        msg = hand_eye_message(
            HandEyeCalibration(mode, T), 'base_link', 'Link6', 'camera_color_optical_frame', Time()
        )
        [edge] = msg.transforms
        assert (edge.header.frame_id, edge.child_frame_id) == (parent, 'camera_color_optical_frame')
        assert np.allclose(matrix_from_transform(edge), T)
