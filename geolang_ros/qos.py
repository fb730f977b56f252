"""QoS profiles the GeoLanG nodes use, so publishers and subscribers agree everywhere.

* Images and camera info: sensor data (best effort, keep last 5, volatile). A best-effort reader
  matches both reliable and best-effort writers (realsense-ros publishes images reliable by default).
* Queries: reliable, KEEP_ALL, volatile. Every query must get exactly one result, and a burst (50
  queries back to back) arrives faster than the executor takes them: a keep-last history would
  overwrite the oldest unread ones without a trace. With KEEP_ALL nothing is overwritten; a reader
  that falls behind makes the reliable writer wait (up to its max_blocking_time) once the RMW's
  resource limits are reached (hundreds of samples), and publish() then raises: loud, not silent.
  The node answers each query at once with its result or an error (ERROR_QUEUE_FULL when the
  inference queue is full), so the history never grows long.
* Results: listeners (the driver, recorders, dashboards) read reliable, KEEP_ALL, volatile: each
  result published after they joined, and no older one (a restarted driver must not pick an old
  result). The node's writer is transient-local and keeps its last ``RESULT_HISTORY`` results for
  the caller that just sent a query: the caller sees its reader matched on its own side before it
  publishes, but the node's writer may match that reader only a moment later, and a volatile
  writer sends nothing to a reader it had not matched yet (the answer was lost, the caller timed
  out). A caller reads with ``RESULT_CALLER_QOS`` (transient local), gets those results late
  instead of never, and keeps the one with its id. Volatile readers get no history from it.
* Debug outputs (mask, grasp poses, markers, overlay) and robot status: reliable, keep last 10.
* TF: as tf2_ros: /tf reliable keep-last 100 volatile, /tf_static reliable transient-local (late
  joiners get the static transforms).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)


def _reliable(history: HistoryPolicy, depth: int, durability: DurabilityPolicy) -> QoSProfile:
    """A reliable profile; every one here but the sensor data's is."""
    return QoSProfile(
        history=history, depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability
    )


SENSOR_DATA_QOS = qos_profile_sensor_data
RELIABLE_QOS = _reliable(HistoryPolicy.KEEP_LAST, 10, DurabilityPolicy.VOLATILE)
# depth is ignored under KEEP_ALL; set for RMWs and tools that print it.
EVERY_MESSAGE_QOS = _reliable(HistoryPolicy.KEEP_ALL, 1000, DurabilityPolicy.VOLATILE)

IMAGE_QOS = SENSOR_DATA_QOS
CAMERA_INFO_QOS = SENSOR_DATA_QOS
QUERY_QOS = EVERY_MESSAGE_QOS
# What a result listener subscribes with: only results published after it joined.
RESULT_QOS = EVERY_MESSAGE_QOS
# Results a late-matched caller can still get back: a few seconds of answers at the node's rate, and
# a burst's ERROR_QUEUE_FULL answers; each holds a mask, so not hundreds.
RESULT_HISTORY = 20
RESULT_PUBLISHER_QOS = _reliable(HistoryPolicy.KEEP_LAST, RESULT_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
RESULT_CALLER_QOS = _reliable(HistoryPolicy.KEEP_ALL, 1000, DurabilityPolicy.TRANSIENT_LOCAL)
OUTPUT_QOS = RELIABLE_QOS
STATUS_QOS = RELIABLE_QOS
TF_QOS = _reliable(HistoryPolicy.KEEP_LAST, 100, DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = _reliable(HistoryPolicy.KEEP_LAST, 1, DurabilityPolicy.TRANSIENT_LOCAL)
# A /tf_static reader keeps one message per static publisher (tf2_ros uses 100).
TF_STATIC_LISTENER_QOS = _reliable(HistoryPolicy.KEEP_LAST, 100, DurabilityPolicy.TRANSIENT_LOCAL)


def image_qos(depth: int) -> QoSProfile:
    """Sensor-data QoS with a history of ``depth`` frames (the subscriber side's burst buffer)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        reliability=IMAGE_QOS.reliability,
        durability=IMAGE_QOS.durability,
    )
