"""Sending a language query and getting its ``GraspResult`` back; the query-id rule lives here.

The query-id rule (the perception node implements the other half with :func:`parse_query`):

* A ``std_msgs/String`` on ``/grasp_query`` may start with a caller id: ``"[id=XYZ] the red mug"``.
  ``XYZ`` is 1-64 characters from ``A-Z a-z 0-9 _ . : -``. The node strips the prefix, answers with
  ``result.query = "the red mug"`` and ``result.query_id = "XYZ"``.
* Without a (valid) prefix, the whole string is the query and the node assigns ``query_id = "q<N>"``
  (N counts queries from 1, in order of arrival).
* The service ``/geolang/query_grasp`` carries the id in ``request.query_id`` instead.
* A client waits for the ``GraspResult`` on ``/geolang/result`` whose ``query_id`` equals its id and
  ignores all others (other callers share the topic). It generates a unique id unless given one.
* It reads results with ``RESULT_CALLER_QOS`` (transient local; see ``geolang_ros.qos``), so an
  answer the node sent before its writer matched the client's reader still arrives. That history
  can hold an older answer to a reused id: a result the node published more than
  ``CLOCK_SKEW_TOLERANCE_S`` before the query went out is not the answer to it.
* A ROS string ends at its first NUL (rclpy copies it as a C string), so a client removes control
  characters before sending (:func:`geolang_core.query_text.clean_query`) and adds the warning to
  the result's message; the node strips and reports those that reach it the same way.
"""

from __future__ import annotations

import os
import re
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

from geolang_msgs.msg import GraspCandidate, GraspResult
from geolang_msgs.srv import QueryGrasp
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from geolang_core.query_text import clean_query
from geolang_ros.qos import QUERY_QOS, RESULT_CALLER_QOS

QUERY_TOPIC = '/grasp_query'
RESULT_TOPIC = '/geolang/result'
QUERY_SERVICE = '/geolang/query_grasp'
# How far the node's clock may lag the caller's before its answer looks older than the query (the
# result's DDS source timestamp is the node's clock); NTP keeps machines well within this.
CLOCK_SKEW_TOLERANCE_S = 1.0

_ID_CHARS = r'[A-Za-z0-9_.:\-]{1,64}'
_PREFIXED = re.compile(rf'^\s*\[id=({_ID_CHARS})\]\s*(.*)$', re.DOTALL)
_VALID_ID = re.compile(rf'^{_ID_CHARS}$')


def format_query(text: str, query_id: str) -> str:
    """The String payload carrying ``query_id``: ``"[id=<query_id>] <text>"``."""
    if not _VALID_ID.match(query_id):
        msg = f'query id {query_id!r} must be 1-64 characters from A-Z a-z 0-9 _ . : -'
        raise ValueError(msg)
    return f'[id={query_id}] {clean_query(text)[0]}'


def parse_query(raw: str) -> tuple[str, str | None]:
    """``(text, query_id)`` of a String query; ``query_id`` is None when the caller gave none."""
    match = _PREFIXED.match(raw)
    if match is None:
        return raw.strip(), None
    return match.group(2).strip(), match.group(1)


def new_query_id() -> str:
    """A caller id unique enough across concurrent clients."""
    return f'cli-{os.getpid()}-{secrets.token_hex(3)}'


def first_fresh(
    arrivals: list[tuple[int, GraspResult]], sent_ns: int, tolerance_s: float = CLOCK_SKEW_TOLERANCE_S
) -> GraspResult | None:
    """The first result, of ``(source timestamp ns, result)`` arrivals, not older than the query sent
    at ``sent_ns`` (less the clock-skew tolerance); None if there is none yet."""
    oldest = sent_ns - int(tolerance_s * 1e9)
    return next((msg for stamp, msg in arrivals if stamp >= oldest), None)


class QueryTimeoutError(TimeoutError):
    """No matching result (or no peer to talk to) within the timeout; the message says which."""


class QueryClient:
    """Topic and service query client on an existing node.

    With ``spin=True`` (the CLI) the client spins the node itself while waiting; with ``spin=False``
    someone else spins it (e.g. a MultiThreadedExecutor in the demo) and the client only waits.
    """

    def __init__(
        self,
        node: Node,
        spin: bool = True,
        query_topic: str = QUERY_TOPIC,
        result_topic: str = RESULT_TOPIC,
        service: str = QUERY_SERVICE,
    ) -> None:
        self.node = node
        self._executor: SingleThreadedExecutor | None = None
        if spin:
            self._executor = SingleThreadedExecutor(context=node.context)
            self._executor.add_node(node)
        self._service_name = service
        self._client = None
        # pending query id -> every (DDS source timestamp in ns, result) with that id, in arrival order;
        # results for ids nobody here waits for are not kept
        self._results: dict[str, list[tuple[int, GraspResult]]] = {}
        self._lock = threading.Lock()
        self._publisher = node.create_publisher(String, query_topic, QUERY_QOS)
        self._subscription = node.create_subscription(
            GraspResult, result_topic, self._on_result, RESULT_CALLER_QOS
        )

    def _on_result(self, msg: GraspResult, info: dict[str, Any]) -> None:
        with self._lock:
            arrivals = self._results.get(msg.query_id)
            if arrivals is not None:
                arrivals.append((int(info['source_timestamp']), msg))

    def _answer(self, query_id: str, sent_ns: int) -> GraspResult | None:
        with self._lock:
            return first_fresh(self._results.get(query_id, []), sent_ns)

    def _wait_until(self, condition: Callable[[], bool], deadline: float) -> bool:
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            if self._executor is not None:
                self._executor.spin_once(timeout_sec=min(remaining, 0.05))
            else:
                time.sleep(min(remaining, 0.01))
        return True

    def query(self, text: str, timeout: float = 30.0, query_id: str | None = None) -> GraspResult:
        """Publish ``text`` on the query topic and return the matching result; raises QueryTimeoutError."""
        query_id = query_id or new_query_id()
        payload = format_query(text, query_id)
        notes = clean_query(text)[1]
        deadline = time.monotonic() + timeout
        # Both directions must be matched first, or a reliable-volatile message is simply not delivered.
        if not self._wait_until(lambda: self._publisher.get_subscription_count() > 0, deadline):
            msg = (
                f'no subscriber on {self._publisher.topic_name} within {timeout:g} s (is perception running?)'
            )
            raise QueryTimeoutError(msg)
        if not self._wait_until(lambda: self._subscription.get_publisher_count() > 0, deadline):
            msg = f'no publisher on {self._subscription.topic_name} within {timeout:g} s'
            raise QueryTimeoutError(msg)
        with self._lock:
            self._results[query_id] = []
        try:
            sent_ns = time.time_ns()
            self._publisher.publish(String(data=payload))
            if not self._wait_until(lambda: self._answer(query_id, sent_ns) is not None, deadline):
                topic = self._subscription.topic_name
                msg = f'no result for query id {query_id!r} on {topic} within {timeout:g} s'
                raise QueryTimeoutError(msg)
            return _with_notes(self._answer(query_id, sent_ns), notes)
        finally:
            with self._lock:
                self._results.pop(query_id, None)

    def call_service(
        self, text: str, timeout: float = 30.0, query_id: str | None = None, frame_timeout: float = 0.0
    ) -> GraspResult:
        """Call the QueryGrasp service and return its result; raises QueryTimeoutError."""
        if self._client is None:
            self._client = self.node.create_client(QueryGrasp, self._service_name)
        deadline = time.monotonic() + timeout
        if not self._wait_until(self._client.service_is_ready, deadline):
            msg = f'service {self._service_name} not available within {timeout:g} s'
            raise QueryTimeoutError(msg)
        text, notes = clean_query(text)
        request = QueryGrasp.Request(query=text, query_id=query_id or new_query_id(), timeout=frame_timeout)
        future = self._client.call_async(request)
        if not self._wait_until(future.done, deadline):
            self._client.remove_pending_request(future)
            msg = f'service {self._service_name} did not answer within {timeout:g} s'
            raise QueryTimeoutError(msg)
        return _with_notes(future.result().result, notes)

    def destroy(self) -> None:
        """Destroy this client's entities (not the node)."""
        if self._client is not None:
            self.node.destroy_client(self._client)
        self.node.destroy_subscription(self._subscription)
        self.node.destroy_publisher(self._publisher)
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=0.5)


def _with_notes(result: GraspResult, notes: list[str]) -> GraspResult:
    if notes:
        result.message = '; '.join([*filter(None, [result.message]), *(f'warning: {n}' for n in notes)])
    return result


def candidate_to_dict(candidate: GraspCandidate) -> dict[str, Any]:
    """A GraspCandidate as plain JSON-friendly values (metres, radians, pixels)."""
    p, q = candidate.pose.pose.position, candidate.pose.pose.orientation
    return {
        'frame_id': candidate.pose.header.frame_id,
        'position': [p.x, p.y, p.z],
        'orientation_xyzw': [q.x, q.y, q.z, q.w],
        'yaw': candidate.yaw,
        'width': candidate.width,
        'quality': candidate.quality,
        'depth': candidate.depth,
        'rect': {
            'center_u': candidate.center_u,
            'center_v': candidate.center_v,
            'width': candidate.rect_width,
            'height': candidate.rect_height,
            'angle': candidate.angle,
        },
    }


def result_to_dict(result: GraspResult) -> dict[str, Any]:
    """A GraspResult as plain JSON-friendly values; the mask is summarised (size, area), not dumped."""
    mask = result.mask
    area = 0
    if mask.height and mask.width and len(mask.data):
        from geolang_ros.image_conversions import image_to_numpy

        area = int((image_to_numpy(mask) > 0).sum())
    stamp = result.header.stamp
    return {
        'query': result.query,
        'query_id': result.query_id,
        'success': bool(result.success),
        'error_code': int(result.error_code),
        'message': result.message,
        'frame_id': result.header.frame_id,
        'stamp': stamp.sec + stamp.nanosec * 1e-9,
        'mask': {'width': int(mask.width), 'height': int(mask.height), 'area_px': area},
        'mask_score': result.mask_score,
        'candidates': [candidate_to_dict(c) for c in result.candidates],
        'base_grasp_valid': bool(result.base_grasp_valid),
        'base_grasp': candidate_to_dict(result.base_grasp) if result.base_grasp_valid else None,
        'base_grasp_invalid_reason': result.base_grasp_invalid_reason,
        'inference_time_ms': result.inference_time_ms,
        'total_time_ms': result.total_time_ms,
    }
