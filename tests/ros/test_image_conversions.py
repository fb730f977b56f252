"""numpy <-> sensor_msgs/Image and CameraInfo <-> CameraIntrinsics."""

from __future__ import annotations

import array

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from geolang_core.camera import CameraIntrinsics, D405_640x480
from geolang_ros.camera_info import camera_info_to_intrinsics, intrinsics_to_camera_info
from geolang_ros.image_conversions import (
    ENCODINGS,
    ImageEncodingError,
    image_to_numpy,
    numpy_to_image,
    to_depth_m,
    to_rgb8,
)


def random_image(encoding: str, height: int = 5, width: int = 7, seed: int = 0) -> np.ndarray:
    layout = ENCODINGS[encoding]
    shape = (height, width) if layout.channels == 1 else (height, width, layout.channels)
    rng = np.random.default_rng(seed)
    if layout.dtype.kind == 'f':
        return rng.normal(size=shape).astype(layout.dtype)
    return rng.integers(0, np.iinfo(layout.dtype).max, size=shape, endpoint=True).astype(layout.dtype)


def padded_message(a: np.ndarray, encoding: str, pad: int, big_endian: bool = False) -> Image:
    """A message built by hand: ``pad`` garbage bytes after each row, optionally big-endian."""
    stored = a.astype(a.dtype.newbyteorder('>' if big_endian else '<'))
    rows = stored.reshape(a.shape[0], -1).view(np.uint8)
    padded = np.concatenate([rows, np.full((a.shape[0], pad), 0xAB, np.uint8)], axis=1)
    msg = Image(height=a.shape[0], width=a.shape[1], encoding=encoding, is_bigendian=int(big_endian))
    msg.step = padded.shape[1]
    msg.data = array.array('B', padded.tobytes())
    return msg


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
def test_round_trip_every_encoding(encoding):
    a = random_image(encoding)
    header = Header(frame_id='camera_color_optical_frame')
    msg = numpy_to_image(a, encoding, header)
    assert (msg.encoding, msg.height, msg.width, msg.header.frame_id) == (encoding, 5, 7, header.frame_id)
    assert msg.step == 7 * a.itemsize * (a.shape[2] if a.ndim == 3 else 1)
    assert len(msg.data) == msg.step * msg.height
    # Through CDR, as another process would receive it.
    received = deserialize_message(serialize_message(msg), Image)
    np.testing.assert_array_equal(image_to_numpy(received), a)


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
@pytest.mark.parametrize('big_endian', [False, True])
def test_padded_rows_and_byte_order(encoding, big_endian):
    a = random_image(encoding, seed=1)
    msg = padded_message(a, encoding, pad=3, big_endian=big_endian)
    decoded = image_to_numpy(msg)
    assert decoded.dtype == a.dtype and decoded.dtype.isnative
    np.testing.assert_array_equal(decoded, a)


def test_native_decode_is_a_zero_copy_view():
    a = random_image('rgb8')
    msg = numpy_to_image(a, 'rgb8')
    view = image_to_numpy(msg)
    view[0, 0, 0] = 255 - view[0, 0, 0]
    assert msg.data[0] == view[0, 0, 0]
    assert to_rgb8(msg).base is not None  # rgb8 -> rgb8 does not copy either


@settings(max_examples=40, deadline=None)
@given(
    encoding=st.sampled_from(sorted(ENCODINGS)),
    height=st.integers(1, 6),
    width=st.integers(1, 6),
    pad=st.integers(0, 9),
    big_endian=st.booleans(),
    seed=st.integers(0, 1000),
)
def test_any_layout_decodes_exactly(encoding, height, width, pad, big_endian, seed):
    a = random_image(encoding, height, width, seed)
    np.testing.assert_array_equal(image_to_numpy(padded_message(a, encoding, pad, big_endian)), a)


def test_rosbags_style_message_with_numpy_data():
    a = random_image('16UC1')
    msg = numpy_to_image(a, '16UC1')

    class BagImage:  # rosbags messages carry data as a numpy uint8 array
        height, width, encoding, is_bigendian, step = msg.height, msg.width, msg.encoding, 0, msg.step
        data = np.frombuffer(bytes(msg.data), np.uint8)

    np.testing.assert_array_equal(image_to_numpy(BagImage), a)


def test_unsupported_encoding_is_named():
    msg = Image(height=1, width=1, encoding='bayer_rggb8', step=1, data=[0])
    with pytest.raises(ImageEncodingError, match="'bayer_rggb8'"):
        image_to_numpy(msg)
    with pytest.raises(ImageEncodingError, match="'yuv422'"):
        numpy_to_image(np.zeros((2, 2), np.uint8), 'yuv422')


def test_bad_sizes_and_dtypes_are_refused():
    msg = numpy_to_image(random_image('rgb8'), 'rgb8')
    msg.data = msg.data[:-1]
    with pytest.raises(ImageEncodingError, match='expected step\\*height'):
        image_to_numpy(msg)
    short_step = numpy_to_image(random_image('mono16'), 'mono16')
    short_step.step = 7
    with pytest.raises(ImageEncodingError, match='smaller than width'):
        image_to_numpy(short_step)
    with pytest.raises(ImageEncodingError, match='needs dtype float32, got float64'):
        numpy_to_image(np.zeros((2, 2)), '32FC1')
    with pytest.raises(ImageEncodingError, match=r'shape \(H, W, 3\)'):
        numpy_to_image(np.zeros((2, 2, 4), np.uint8), 'rgb8')


@pytest.mark.parametrize('encoding', ['rgb8', 'bgr8', 'rgba8', 'bgra8', '8UC3', 'mono8'])
def test_to_rgb8(encoding):
    rgb = random_image('rgb8', seed=3)
    if encoding == 'mono8':
        source, expected = rgb[:, :, 0], np.repeat(rgb[:, :, :1], 3, axis=2)
    else:
        channels = ENCODINGS[encoding].channels
        order = {'bgr8': [2, 1, 0], 'bgra8': [2, 1, 0, 0]}.get(encoding, [0, 1, 2, 0][:channels])
        source, expected = np.ascontiguousarray(rgb[:, :, order]), rgb
    out = to_rgb8(numpy_to_image(source, encoding))
    assert out.dtype == np.uint8 and out.shape == (5, 7, 3) and out.flags.c_contiguous
    np.testing.assert_array_equal(out, expected)
    with pytest.raises(ImageEncodingError, match='not a colour encoding'):
        to_rgb8(numpy_to_image(random_image('16UC1'), '16UC1'))


def test_to_depth_m():
    mm = np.array([[0, 1000], [250, 65535]], np.uint16)
    for encoding in ('16UC1', 'mono16'):
        depth, invalid = to_depth_m(numpy_to_image(mm, encoding))
        assert depth.dtype == np.float32 and invalid == 0
        np.testing.assert_allclose(depth, [[0, 1.0], [0.25, 65.535]], rtol=1e-6)
    np.testing.assert_allclose(to_depth_m(numpy_to_image(mm, '16UC1'), depth_scale=1e-4).metres[0, 1], 0.1)
    metres = np.array([[0.5, np.nan], [np.inf, -1.0]], np.float32)
    msg = numpy_to_image(metres, '32FC1')
    depth, invalid = to_depth_m(msg)
    assert invalid == 3
    np.testing.assert_array_equal(depth, [[0.5, 0], [0, 0]])
    assert np.isnan(image_to_numpy(msg)[0, 1])  # the message itself is left alone
    with pytest.raises(ImageEncodingError, match="'rgb8'"):
        to_depth_m(numpy_to_image(random_image('rgb8'), 'rgb8'))
    with pytest.raises(ValueError, match='depth_scale'):
        to_depth_m(msg, depth_scale=0)


def test_camera_info_round_trip():
    distorted = CameraIntrinsics(600.5, 601.25, 317.1, 242.9, 848, 480, (0.1, -0.2, 0.0, 0.001, 0.05))
    for intrinsics in (D405_640x480, distorted):
        msg = intrinsics_to_camera_info(intrinsics, Header(frame_id='camera_color_optical_frame'))
        assert msg.distortion_model == 'plumb_bob' and len(msg.d) == 5
        assert list(msg.p)[:3] == [intrinsics.fx, 0.0, intrinsics.cx]
        received = deserialize_message(serialize_message(msg), CameraInfo)
        assert camera_info_to_intrinsics(received) == intrinsics


def test_camera_info_errors_are_named():
    with pytest.raises(ValueError, match='not calibrated'):
        camera_info_to_intrinsics(CameraInfo(width=640, height=480))
    msg = intrinsics_to_camera_info(D405_640x480)
    msg.binning_x = 2
    with pytest.raises(ValueError, match='binning'):
        camera_info_to_intrinsics(msg)
    msg = intrinsics_to_camera_info(D405_640x480)
    msg.width = 0
    with pytest.raises(ValueError, match='invalid CameraInfo'):
        camera_info_to_intrinsics(msg)
