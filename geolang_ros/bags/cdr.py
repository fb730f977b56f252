"""RgbdFrame -> CDR messages in the realsense-ros layout (rosbags typestore, no rclpy), and header restamping.

rclpy publishes these bytes as they are (``publisher.publish(bytes)``), and rosbags writes them to bags.
"""

from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np

from . import topics
from .frames import RgbdFrame

IMAGE = 'sensor_msgs/msg/Image'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
_LITTLE_ENDIAN_CDR = (0x00, 0x01)


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy rosbags typestore."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def serialize_frame(
    frame: RgbdFrame, stamp_ns: int, frame_id: str = topics.OPTICAL_FRAME
) -> list[tuple[str, str, bytes]]:
    """The four realsense-ros messages of one frame, all with one stamp: ``[(topic, msgtype, cdr), ...]``."""
    ts = typestore()
    header = _header(ts, stamp_ns, frame_id)
    color = _image(ts, header, frame.color, 'rgb8')
    depth = _image(ts, header, frame.depth_mm, '16UC1')
    info = bytes(ts.serialize_cdr(_camera_info(ts, header, frame), CAMERA_INFO))
    return [
        (topics.COLOR_IMAGE, IMAGE, color),
        (topics.DEPTH_IMAGE, IMAGE, depth),
        (topics.COLOR_INFO, CAMERA_INFO, info),
        (topics.DEPTH_INFO, CAMERA_INFO, info),
    ]


def set_header_stamp(data: bytes, stamp_ns: int) -> bytes:
    """A copy of a little-endian CDR message whose first field is a std_msgs/Header, with a new stamp."""
    if len(data) < 12 or (data[0], data[1]) != _LITTLE_ENDIAN_CDR:
        msg = 'not a little-endian CDR message with a header'
        raise ValueError(msg)
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    out = bytearray(data)  # one copy; slicing a memoryview would not concatenate
    struct.pack_into('<iI', out, 4, sec, nanosec)
    return bytes(out)


def header_stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of a little-endian CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def _header(ts, stamp_ns: int, frame_id: str):
    Time = ts.types['builtin_interfaces/msg/Time']
    Header = ts.types['std_msgs/msg/Header']
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def _image(ts, header, array: np.ndarray, encoding: str) -> bytes:
    array = np.ascontiguousarray(array)
    h, w = array.shape[:2]
    msg = ts.types[IMAGE](
        header=header,
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=array.nbytes // h,
        data=array.reshape(-1).view(np.uint8),
    )
    return bytes(ts.serialize_cdr(msg, IMAGE))


def _camera_info(ts, header, frame: RgbdFrame):
    intr = frame.intrinsics
    d = np.zeros(5) if not intr.distortion else np.asarray(intr.distortion, dtype=np.float64)
    ROI = ts.types['sensor_msgs/msg/RegionOfInterest']
    return ts.types[CAMERA_INFO](
        header=header,
        height=intr.height,
        width=intr.width,
        distortion_model='plumb_bob',
        d=d,
        k=intr.K.reshape(-1),
        r=np.eye(3).reshape(-1),
        p=np.array([intr.fx, 0, intr.cx, 0, 0, intr.fy, intr.cy, 0, 0, 0, 1, 0], dtype=np.float64),
        binning_x=0,
        binning_y=0,
        roi=ROI(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )
