"""QoS profiles the GeoLanG nodes use, so publishers and subscribers agree everywhere.

* Images and camera info: sensor data (best effort, keep last 5, volatile). A best-effort reader
  matches both reliable and best-effort writers (realsense-ros publishes images reliable by default).
* Queries, results and robot status: reliable, keep last 10, volatile. A query is sent only after
  its reader matched, so nothing needs to be latched.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

SENSOR_DATA_QOS = qos_profile_sensor_data
RELIABLE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

IMAGE_QOS = SENSOR_DATA_QOS
CAMERA_INFO_QOS = SENSOR_DATA_QOS
QUERY_QOS = RELIABLE_QOS
RESULT_QOS = RELIABLE_QOS
STATUS_QOS = RELIABLE_QOS


def image_qos(depth: int) -> QoSProfile:
    """Sensor-data QoS with a history of ``depth`` frames (the subscriber side's burst buffer)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        reliability=IMAGE_QOS.reliability,
        durability=IMAGE_QOS.durability,
    )
