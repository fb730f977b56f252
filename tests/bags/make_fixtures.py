"""Make the librealsense recordings under tests/bags/fixtures/ (run by hand; tests only read the results).

The fixtures are recorded by librealsense itself, through pyrealsense2's ``software_device`` + ``recorder``,
from a known synthetic D405 scene: a table plane at 0.50 m with an 80x80 px box top at 0.42 m (depth in the
D405's native 0.0001 m units), and a depth->colour extrinsic of +1 cm in x so alignment is exercised.

* pyrealsense2 2.59 (the SDK >= 2.58 default) writes ``d405_sdk259.db3`` (rosbag2 sqlite3, PNG frames);
* pyrealsense2 2.55 writes ``d405_sdk255.bag`` (ROS 1, Images with the >= 2.49 trailing depth_units).

    pip install --target /tmp/rs259 pyrealsense2==2.59.1.11053
    pip install --target /tmp/rs255 pyrealsense2==2.55.1.6486
    # libusb-1.0.so.0: apt-get download libusb-1.0-0 && dpkg-deb -x libusb-1.0-0_*.deb /tmp/usb
    export LD_LIBRARY_PATH=/tmp/usb/usr/lib/x86_64-linux-gnu
    PYTHONPATH=/tmp/rs259 .venv/bin/python tests/bags/make_fixtures.py tests/bags/fixtures/d405_sdk259.db3
    PYTHONPATH=/tmp/rs255 .venv/bin/python tests/bags/make_fixtures.py tests/bags/fixtures/d405_sdk255.bag

``make_trailing_bytes_bag`` (rosbags only) turns a pre-2.49 ROS 1 recording into the >= 2.49 layout; the
tests call it on the shared real recording.
"""

from __future__ import annotations

import struct
import sys
import time
from pathlib import Path

import numpy as np

WIDTH, HEIGHT, FPS, FRAMES = 848, 480, 30, 3
DEPTH_UNITS = 0.0001  # D405 native
COLOR_K = (430.0, 430.0, 424.0, 240.0)  # fx, fy, cx, cy
DEPTH_K = (425.0, 425.0, 423.0, 239.0)
DEPTH_TO_COLOR_T = (0.01, 0.0, 0.0)  # metres, identity rotation
PLANE_M, BOX_M = 0.50, 0.42
BOX_SIZE, BOX_STEP_PX = 80, 4  # the box moves 4 depth pixels right per frame


def box_origin(i: int) -> tuple[int, int]:
    """Top-left depth pixel (u, v) of the box in frame ``i``."""
    return WIDTH // 2 - BOX_SIZE // 2 + BOX_STEP_PX * i, HEIGHT // 2 - BOX_SIZE // 2


def scene(i: int) -> tuple[np.ndarray, np.ndarray]:
    """(colour HxWx3 uint8 RGB, depth HxW uint16 in DEPTH_UNITS) of frame ``i``."""
    u0, v0 = box_origin(i)
    depth = np.full((HEIGHT, WIDTH), round(PLANE_M / DEPTH_UNITS), np.uint16)
    depth[v0 : v0 + BOX_SIZE, u0 : u0 + BOX_SIZE] = round(BOX_M / DEPTH_UNITS)
    depth[:8, :8] = 0  # a hole: invalid depth stays 0
    color = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    color[..., 1] = (np.arange(WIDTH) * 255 // WIDTH).astype(np.uint8)[None, :]
    color[..., 2] = 60 + i
    color[v0 : v0 + BOX_SIZE, u0 : u0 + BOX_SIZE] = (200, 30, 30)
    return color, depth


def record_with_pyrealsense(path: Path) -> None:
    """Record FRAMES frames of ``scene`` to ``path`` (.db3 with SDK >= 2.58, .bag before) via librealsense."""
    import pyrealsense2 as rs

    dev = rs.software_device()
    dev.register_info(rs.camera_info.name, 'Intel RealSense D405')
    dev.register_info(rs.camera_info.product_id, '0B5B')
    dev.register_info(rs.camera_info.serial_number, '000000000405')
    sensor = dev.add_sensor('Stereo Module')  # the D405's colour comes from its depth module: one sensor

    def stream(kind, uid, fmt, bpp, k):
        intr = rs.intrinsics()
        intr.width, intr.height = WIDTH, HEIGHT
        intr.fx, intr.fy, intr.ppx, intr.ppy = k
        intr.model, intr.coeffs = rs.distortion.brown_conrady, [0.0] * 5
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid = kind, 0, uid
        vs.width, vs.height, vs.fps, vs.bpp, vs.fmt, vs.intrinsics = WIDTH, HEIGHT, FPS, bpp, fmt, intr
        return sensor.add_video_stream(vs)

    depth_profile = stream(rs.stream.depth, 0, rs.format.z16, 2, DEPTH_K)
    color_profile = stream(rs.stream.color, 1, rs.format.rgb8, 3, COLOR_K)
    sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNITS)
    extrinsics = rs.extrinsics()
    extrinsics.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    extrinsics.translation = list(DEPTH_TO_COLOR_T)
    depth_profile.register_extrinsics_to(color_profile, extrinsics)

    recorder = rs.recorder(str(path), dev)
    recording_sensor = recorder.query_sensors()[0]
    recording_sensor.open([depth_profile, color_profile])
    recording_sensor.start(lambda frame: None)
    for i in range(FRAMES):
        color, depth = scene(i)
        for profile, pixels, bpp in ((depth_profile, depth, 2), (color_profile, color, 3)):
            frame = rs.software_video_frame()
            frame.pixels, frame.bpp, frame.stride = pixels, bpp, WIDTH * bpp
            frame.timestamp, frame.frame_number = 1000.0 + i * 1000.0 / FPS, i
            frame.domain = rs.timestamp_domain.hardware_clock
            frame.profile = profile.as_video_stream_profile()
            if bpp == 2:
                frame.depth_units = DEPTH_UNITS
            sensor.on_video_frame(frame)
        time.sleep(1.0 / FPS)
    recording_sensor.stop()
    recording_sensor.close()
    del recording_sensor, recorder  # the recorder finishes the file when released


def make_trailing_bytes_bag(src: Path, dst: Path, depth_units: float = 0.001) -> None:
    """Copy a librealsense ROS 1 bag, writing Images the SDK >= 2.49 way: frame_id "1" + float32 trailer."""
    from rosbags.rosbag1 import Reader, Writer

    with Reader(src) as reader, Writer(dst) as writer:
        conns = {}
        for c in reader.connections:
            conns[c.id] = writer.add_connection(
                c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest, callerid=c.ext.callerid
            )
        for c, t, raw in reader.messages():
            data = bytes(raw)
            if c.msgtype == 'sensor_msgs/msg/Image':
                data = _set_frame_id_one(data) + struct.pack('<f', depth_units)
            writer.write(conns[c.id], t, data)


def _set_frame_id_one(data: bytes) -> bytes:
    # ROS 1 Header: uint32 seq, time stamp (8 bytes), string frame_id (uint32 length + bytes).
    (length,) = struct.unpack_from('<I', data, 12)
    return data[:12] + struct.pack('<I', 1) + b'1' + data[16 + length :]


if __name__ == '__main__':
    out = Path(sys.argv[1])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.unlink(missing_ok=True)
    record_with_pyrealsense(out)
    print(f'wrote {out} ({out.stat().st_size} bytes)')
