"""A tiny real rclpy node answering ``/grasp_query`` (and ``/geolang/query_grasp``) with a GraspResult.

Test double for the perception node's query protocol (geolang_ros.query_client):
* text containing ``fail`` -> success False, ERROR_NO_TARGET;
* text containing ``silence`` -> no answer at all (for timeouts);
* before each real answer it publishes a decoy result for another caller, so clients must match ids.
Answers carry a 4x6 mono8 mask with 5 set pixels and two candidates.
Prints ``responder ready`` once its entities exist.
"""

from __future__ import annotations

import copy
import sys

import numpy as np
from geolang_msgs.msg import GraspCandidate, GraspResult
from geolang_msgs.srv import QueryGrasp
from rclpy.node import Node
from std_msgs.msg import Header, String

from geolang_ros.image_conversions import numpy_to_image
from geolang_ros.node_main import run_node
from geolang_ros.qos import QUERY_QOS, RESULT_PUBLISHER_QOS
from geolang_ros.query_client import QUERY_SERVICE, QUERY_TOPIC, RESULT_TOPIC, parse_query


def make_result(text: str, query_id: str, stamp) -> GraspResult:
    header = Header(frame_id='camera_color_optical_frame', stamp=stamp)
    result = GraspResult(header=header, query=text, query_id=query_id)
    if 'fail' in text:
        result.success = False
        result.error_code = GraspResult.ERROR_NO_TARGET
        result.message = f'no object matches {text!r}'
        return result
    mask = np.zeros((4, 6), np.uint8)
    mask[1, 1:4] = 255
    mask[2, 2:4] = 255
    result.mask = numpy_to_image(mask, 'mono8', copy.deepcopy(header))
    result.success = True
    result.message = 'ok'
    result.mask_score = 0.9
    for rank in range(2):
        c = GraspCandidate(yaw=0.5 - rank, width=0.04 + 0.01 * rank, quality=0.8 - 0.1 * rank, depth=0.3)
        c.pose.header = copy.deepcopy(header)
        c.pose.pose.position.x, c.pose.pose.position.y, c.pose.pose.position.z = 0.01 * rank, -0.02, 0.3
        c.pose.pose.orientation.w = 1.0
        c.center_u, c.center_v, c.rect_width, c.rect_height, c.angle = 3.0, 2.0, 20.0, 10.0, 0.5
        result.candidates.append(c)
    result.base_grasp = copy.deepcopy(result.candidates[0])
    result.base_grasp.pose.header.frame_id = 'base_link'
    result.base_grasp_valid = True
    result.inference_time_ms = 12.5
    result.total_time_ms = 15.0
    return result


class Responder(Node):
    def __init__(self) -> None:
        super().__init__('responder')
        self.count = 0
        self.publisher = self.create_publisher(GraspResult, RESULT_TOPIC, RESULT_PUBLISHER_QOS)
        self.create_subscription(String, QUERY_TOPIC, self.query_callback, QUERY_QOS)
        self.create_service(QueryGrasp, QUERY_SERVICE, self.query_grasp_callback)
        print('responder ready', flush=True)

    def next_id(self, caller_id: str | None) -> str:
        self.count += 1
        return caller_id or f'q{self.count}'

    def query_callback(self, msg: String) -> None:
        text, caller_id = parse_query(msg.data)
        if 'silence' in text:
            return
        stamp = self.get_clock().now().to_msg()
        self.publisher.publish(make_result('decoy', 'someone-else', stamp))
        self.publisher.publish(make_result(text, self.next_id(caller_id), stamp))

    def query_grasp_callback(self, request: QueryGrasp.Request, response: QueryGrasp.Response):
        stamp = self.get_clock().now().to_msg()
        response.result = make_result(request.query, self.next_id(request.query_id or None), stamp)
        return response


if __name__ == '__main__':
    sys.exit(run_node(Responder))
