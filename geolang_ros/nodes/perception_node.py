"""perception_node: D405 colour + aligned depth + a language query in; target mask and grasps out.

Thin wiring only: the work is in ``geolang_ros.perception`` (queue, frames, decoding, results),
``geolang_ros.markers`` and ``geolang_core.predictor``. Inference runs on the worker thread, so the
image subscriptions keep flowing on the executor while a query is served.

Subscribes: colour, aligned depth, camera_info (sensor-data QoS), ``/grasp_query`` (std_msgs/String,
reliable, KEEP_ALL: every query is answered) and, for eye-in-hand calibrations, the tool pose:
base_frame -> tool_frame on /tf and/or a PoseStamped topic (``tool_pose_topic``).
Publishes: /geolang/result, /geolang/mask, /geolang/grasp, /geolang/grasp_base, /geolang/markers,
/geolang/overlay, /diagnostics, and with a calibration /tf_static (the hand-eye transform) and /tf (the
best valid base grasp as ``grasp_frame``). Service: /geolang/query_grasp (geolang_msgs/srv/QueryGrasp).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geolang_msgs.msg import GraspResult
from geolang_msgs.srv import QueryGrasp
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from geolang_core.overlay import render_overlay
from geolang_ros import qos
from geolang_ros.image_conversions import numpy_to_image
from geolang_ros.markers import result_markers
from geolang_ros.node_main import run_node
from geolang_ros.perception.base_frame import BaseFrameResolver
from geolang_ros.perception.base_grasp_checks import BaseGraspLimits
from geolang_ros.perception.diagnostics import InputCounters, build_diagnostics
from geolang_ros.perception.frame_buffer import FrameBuffer
from geolang_ros.perception.inference_worker import InferenceWorker
from geolang_ros.perception.parameters import PerceptionParameters, declare_and_read
from geolang_ros.perception.query_ids import QueryIdAssigner
from geolang_ros.perception.query_processor import QueryOutcome, QueryProcessor
from geolang_ros.perception.result_building import matrix_from_pose, rect_values
from geolang_ros.perception.tf_frames import grasp_message, hand_eye_message, tool_poses_in
from geolang_ros.perception.tool_pose_buffer import ToolPoseBuffer
from geolang_ros.sync import ApproximateTimeSynchronizer, stamp_ns


def build_predictor(params: PerceptionParameters) -> Any:
    """The GeoLanG predictor the parameters ask for (in a child process by default), warmed up."""
    options = {'config': params.postprocess}
    if params.inference_process:
        from geolang_core.predictor_process import PredictorProcess

        predictor = PredictorProcess(
            params.checkpoint or None,
            params.device,
            threads=params.inference_threads,
            nice=params.inference_nice,
            **options,
        )
    else:
        import torch

        from geolang_core.predictor import GeoLanGPredictor

        if params.inference_threads:
            torch.set_num_threads(params.inference_threads)
        predictor = GeoLanGPredictor(params.checkpoint or None, params.device, **options)
    predictor.warmup()
    return predictor


def load_calibration(params: PerceptionParameters) -> Any | None:
    if not params.uses_calibration:
        return None
    from geolang_core.handeye import load_calibration as load

    return load(params.calibration_file, params.calibration_type)


class PerceptionNode(Node):
    """``predictor`` may be passed in (tests share one); otherwise it is built from the parameters."""

    def __init__(self, predictor: Any | None = None, **node_kwargs: Any) -> None:
        super().__init__('perception_node', **node_kwargs)
        self.params = p = declare_and_read(self)
        calibration = load_calibration(p)
        self._owns_predictor = predictor is None
        self.predictor = predictor if predictor is not None else build_predictor(p)
        self.counters = InputCounters()
        self.frames = FrameBuffer()
        self.tool_poses = ToolPoseBuffer(p.tool_pose_history)
        self.base = BaseFrameResolver(
            calibration, self.tool_poses, p.tool_pose_max_gap, BaseGraspLimits.from_parameters(p)
        )
        # drop_older: sets come out in time order, so the buffer always holds the newest pair.
        self.sync = ApproximateTimeSynchronizer(
            p.sync_queue_size, p.sync_slop, self.frames.add_pair, drop_older=True
        )
        processor = QueryProcessor(
            self.predictor,
            self.frames,
            self.base,
            max_frame_age_s=p.max_frame_age,
            depth_scale=p.depth_scale,
            camera_frame=p.camera_frame,
            base_frame=p.base_frame,
        )
        self.worker = InferenceWorker(processor, p.queue_size)
        self.ids = QueryIdAssigner()

        self.result_pub = self.create_publisher(GraspResult, '/geolang/result', qos.RESULT_PUBLISHER_QOS)
        self.mask_pub = self.create_publisher(Image, '/geolang/mask', qos.OUTPUT_QOS)
        self.grasp_pub = self.create_publisher(PoseStamped, '/geolang/grasp', qos.OUTPUT_QOS)
        self.grasp_base_pub = self.create_publisher(PoseStamped, '/geolang/grasp_base', qos.OUTPUT_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, '/geolang/markers', qos.OUTPUT_QOS)
        self.overlay_pub = self.create_publisher(Image, '/geolang/overlay', qos.OUTPUT_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', qos.STATUS_QOS)
        self.tf_pub = None
        if calibration is not None and p.publish_tf:
            self.tf_pub = self.create_publisher(TFMessage, '/tf', qos.TF_QOS)
            self.tf_static_pub = self.create_publisher(TFMessage, '/tf_static', qos.TF_STATIC_QOS)
            self.tf_static_pub.publish(
                hand_eye_message(
                    calibration, p.base_frame, p.tool_frame, p.camera_frame, self.get_clock().now().to_msg()
                )
            )

        # One exclusive group per input: each stream's callbacks run in order, and none waits for
        # another input's callback to finish (the executor's pool runs them side by side).
        def own_group() -> MutuallyExclusiveCallbackGroup:
            return MutuallyExclusiveCallbackGroup()

        image_qos = qos.image_qos(p.image_queue_depth)
        self.create_subscription(Image, p.color_topic, self._on_color, image_qos, callback_group=own_group())
        self.create_subscription(Image, p.depth_topic, self._on_depth, image_qos, callback_group=own_group())
        self.create_subscription(
            CameraInfo,
            p.camera_info_topic,
            self._on_camera_info,
            qos.CAMERA_INFO_QOS,
            callback_group=own_group(),
        )
        self.create_subscription(
            String, p.query_topic, self._on_query, qos.QUERY_QOS, callback_group=own_group()
        )
        if self.base.eye_in_hand and p.tool_pose_from_tf:
            self.create_subscription(TFMessage, '/tf', self._on_tf, qos.TF_QOS, callback_group=own_group())
        if self.base.eye_in_hand and p.tool_pose_topic:
            self.create_subscription(
                PoseStamped, p.tool_pose_topic, self._on_tool_pose, qos.STATUS_QOS, callback_group=own_group()
            )
        # Reentrant: each service call blocks its own executor thread until its result is ready.
        self.create_service(
            QueryGrasp,
            '/geolang/query_grasp',
            self._on_query_service,
            callback_group=ReentrantCallbackGroup(),
        )
        self.create_timer(p.diagnostics_period, self._publish_diagnostics, callback_group=own_group())
        self.worker.start()
        mode = calibration.mode if calibration is not None else 'none (camera-frame results only)'
        if self.base.eye_in_hand:
            sources = [f'/tf {p.base_frame} -> {p.tool_frame}'] if p.tool_pose_from_tf else []
            sources += [p.tool_pose_topic] if p.tool_pose_topic else []
            mode += f' (tool pose from {" and ".join(sources) or "nowhere: no base grasps"})'
        self.get_logger().info(
            f'ready: colour {p.color_topic}, depth {p.depth_topic}, camera_info {p.camera_info_topic}, '
            f'queries {p.query_topic}; calibration {mode}; '
            + ('mirror test-time augmentation on; ' if p.postprocess.mirror_tta else '')
            + (
                f'inference in child process {self.predictor.pid}'
                if getattr(self.predictor, 'pid', None)
                else 'inference in this process'
            )
        )

    def destroy_node(self) -> None:
        self.worker.stop()
        if self._owns_predictor and hasattr(self.predictor, 'close'):
            self.predictor.close()  # the inference child process
        super().destroy_node()

    # -- inputs

    def _on_color(self, msg: Image) -> None:
        self.counters.color += 1
        self.sync.add(0, msg)

    def _on_depth(self, msg: Image) -> None:
        self.counters.depth += 1
        self.sync.add(1, msg)

    def _on_camera_info(self, msg: CameraInfo) -> None:
        self.counters.camera_info += 1
        self.frames.set_camera_info(msg)

    def _on_tf(self, msg: TFMessage) -> None:
        for stamp, T_base_tool in tool_poses_in(msg, self.params.base_frame, self.params.tool_frame):
            self.counters.tool_poses += 1
            self.tool_poses.add(stamp, T_base_tool)

    def _on_tool_pose(self, msg: PoseStamped) -> None:
        self.counters.tool_poses += 1
        if msg.header.frame_id and msg.header.frame_id != self.params.base_frame:
            self.get_logger().warn(
                f'tool pose is in {msg.header.frame_id!r}, expected {self.params.base_frame!r}; ignored',
                throttle_duration_sec=5.0,
            )
            return
        self.tool_poses.add(stamp_ns(msg), matrix_from_pose(msg.pose))

    def _on_query(self, msg: String) -> None:
        self.counters.queries += 1
        text, query_id = self.ids.for_topic(msg.data)
        self.worker.submit(text, query_id, self.params.query_timeout, self._publish_outcome)

    def _on_query_service(
        self, request: QueryGrasp.Request, response: QueryGrasp.Response
    ) -> QueryGrasp.Response:
        self.counters.queries += 1
        done = threading.Event()
        results: list[GraspResult] = []

        def reply(outcome: QueryOutcome) -> None:
            results.append(outcome.result)
            done.set()
            self._publish_outcome(outcome)

        timeout = request.timeout if request.timeout > 0 else self.params.query_timeout
        self.worker.submit(request.query, self.ids.for_service(request.query_id), timeout, reply)
        # The worker answers every query (even at shutdown), so this wait ends.
        while not done.wait(0.5) and self.context.ok():
            pass
        response.result = results[0] if results else GraspResult(success=False, message='node shutting down')
        return response

    # -- outputs

    def _publish_outcome(self, outcome: QueryOutcome) -> None:
        result = outcome.result
        self.result_pub.publish(result)  # first: the result's latency must not include debug outputs
        level = self.get_logger().info if result.success else self.get_logger().warn
        level(
            f'[{result.query_id}] {result.query!r}: success={result.success} '
            f'code={result.error_code} {result.message}'
        )
        if outcome.prediction is None:
            return
        self.mask_pub.publish(result.mask)
        if result.candidates:
            self.grasp_pub.publish(result.candidates[0].pose)
        if result.base_grasp_valid:
            self.grasp_base_pub.publish(result.base_grasp.pose)
            if self.tf_pub is not None:
                self.tf_pub.publish(grasp_message(result.base_grasp.pose, self.params.grasp_frame))
        valid = [g for g in outcome.prediction.grasps if g.valid]
        self.markers_pub.publish(
            result_markers(
                result.header,
                [(np.asarray(g.pose), float(g.width_m)) for g in valid],
                outcome.prediction.mask,
                outcome.depth_m,
                outcome.intrinsics,
            )
        )
        if self.params.publish_overlay and self.overlay_pub.get_subscription_count() > 0:
            self.overlay_pub.publish(self._overlay(outcome, valid))

    def _overlay(self, outcome: QueryOutcome, valid: list[Any]) -> Image:
        rects = []
        for g in valid:
            cx, cy, w, h, angle = rect_values(g.rect)
            rects.append([cx, cy, w, h, float(np.degrees(angle))])
        caption = f'{outcome.result.query[:60]} ({outcome.result.mask_score:.2f})'
        image = render_overlay(outcome.rgb, outcome.prediction.mask, rects, caption=caption)
        return numpy_to_image(image, 'rgb8', outcome.result.header)

    def _publish_diagnostics(self) -> None:
        latest = self.frames.latest()
        self.diagnostics_pub.publish(
            build_diagnostics(
                self.get_name(),
                self.get_clock().now().to_msg(),
                self.counters,
                frames_synced=self.frames.frames_synced,
                queue_length=len(self.worker.queue),
                queue_capacity=self.worker.queue.capacity,
                busy=self.worker.busy,
                served=self.worker.served,
                errors_by_code=dict(self.worker.errors_by_code),
                last_inference_ms=self.worker.last_inference_ms,
                last_total_ms=self.worker.last_total_ms,
                newest_frame_age_s=None if latest is None else latest.age_s(),
                max_frame_age_s=self.params.max_frame_age,
                camera_info_seen=self.frames.camera_info is not None,
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(PerceptionNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
