"""Reading every supported recording format into realsense-ros D405 frames (no ROS needed)."""

from __future__ import annotations

import shutil
from pathlib import Path

import make_fixtures as fx
import numpy as np
import pytest

from geolang_core.camera import CameraIntrinsics
from geolang_ros.bags import BagReplayError, BagWriter, open_recording, write_rgbd_bag
from geolang_ros.bags.alignment import align_depth_to_color
from geolang_ros.bags.cdr import serialize_frame, typestore


def read_all(path: Path):
    with open_recording(path) as recording:
        return recording, list(recording.frames())


def test_shared_real_recording_reads_as_d405_layout(shared_bag: Path) -> None:
    recording, frames = read_all(shared_bag)
    assert recording.kind == 'librealsense-bag' and not recording.passthrough
    assert len(frames) == 2  # 2 depth frames, each paired with the one colour frame
    for frame in frames:
        assert frame.color.shape == (480, 640, 3) and frame.color.dtype == np.uint8
        assert frame.depth_mm.shape == (480, 640) and frame.depth_mm.dtype == np.uint16
        assert frame.intrinsics.fx == pytest.approx(613.2037, abs=1e-3)  # the colour stream's K
        valid = frame.depth_mm[frame.depth_mm > 0]
        assert valid.size > 0.8 * frame.depth_mm.size
        assert 1000 < np.median(valid) < 2500  # mm (Depth Units 0.001): a desk scene about 1.5 m away
    assert [f.stamp_ns for f in frames] == sorted(f.stamp_ns for f in frames)


def test_trailing_depth_units_bytes_are_read_and_used(shared_bag: Path, tmp_path: Path) -> None:
    _, original = read_all(shared_bag)
    same = tmp_path / 'post249.bag'
    fx.make_trailing_bytes_bag(shared_bag, same, depth_units=0.001)
    _, frames = read_all(same)
    for a, b in zip(original, frames, strict=True):
        np.testing.assert_array_equal(a.color, b.color)
        np.testing.assert_array_equal(a.depth_mm, b.depth_mm)
    # The per-image trailer wins over the Depth Units option: 0.002 m units double every depth.
    doubled = tmp_path / 'post249_2mm.bag'
    fx.make_trailing_bytes_bag(shared_bag, doubled, depth_units=0.002)
    _, frames = read_all(doubled)
    ratio = np.median(frames[0].depth_mm[frames[0].depth_mm > 0]) / np.median(
        original[0].depth_mm[original[0].depth_mm > 0]
    )
    assert 1.9 < ratio < 2.1  # not exactly 2: twice as far away, the 1.4 cm depth->colour offset shifts less


@pytest.mark.parametrize('name', ['d405_sdk259.db3', 'd405_sdk255.bag'])
def test_pyrealsense_recordings_give_aligned_depth_in_mm(name: str) -> None:
    recording, frames = read_all(fx.Path(__file__).parent / 'fixtures' / name)
    assert recording.kind == ('librealsense-db3' if name.endswith('.db3') else 'librealsense-bag')
    assert len(frames) == fx.FRAMES
    color_k = CameraIntrinsics(*fx.COLOR_K, fx.WIDTH, fx.HEIGHT)
    depth_k = CameraIntrinsics(*fx.DEPTH_K, fx.WIDTH, fx.HEIGHT)
    for i, frame in enumerate(frames):
        expected_color, _ = fx.scene(i)
        np.testing.assert_array_equal(frame.color, expected_color)  # PNG / raw, channel order kept
        assert frame.intrinsics.fx == pytest.approx(color_k.fx)
        assert set(np.unique(frame.depth_mm)) <= {0, 420, 500}  # 0.0001 m units -> mm
        # The box centre, moved through the +1 cm extrinsic into the colour camera, reads 420 mm.
        u0, v0 = fx.box_origin(i)
        centre = depth_k.backproject(u0 + 39.5, v0 + 39.5, fx.BOX_M) + np.array(fx.DEPTH_TO_COLOR_T)
        cu, cv = np.rint(color_k.project(centre)).astype(int)
        assert frame.depth_mm[cv, cu] == 420
        assert frame.depth_mm[cv, cu - 60] == 500 and frame.depth_mm[cv, cu + 60] == 500
        # Unaligned (depth grid) the box would start 9 px further left than it does.
        row = frame.depth_mm[cv]
        assert abs(int(np.argmax(row == 420)) - (u0 + 9)) <= 2


def test_alignment_is_identity_for_one_grid_and_shifts_with_extrinsics() -> None:
    k = CameraIntrinsics(400.0, 400.0, 160.0, 120.0, 320, 240)
    depth = np.full((240, 320), 800, np.uint16)
    depth[100:140, 150:170] = 400
    np.testing.assert_array_equal(align_depth_to_color(depth, k, k, np.eye(4)), depth)
    T = np.eye(4)
    T[0, 3] = 0.02  # colour camera 2 cm to the left: points move +x in it
    moved = align_depth_to_color(depth, k, k, T)
    assert moved[120, 150 + 20] == 400 and moved[120, 150 + 19 - 20] == 800  # 400 px * 0.02 m / 0.4 m = 20 px
    assert moved[120, 0:9].max() == 0  # nothing maps to the left edge any more


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('compression', [None, 'zstd'])
def test_rosbag2_written_by_our_writer_round_trips(
    tmp_path: Path, sdk259_db3: Path, storage: str, compression: str | None
) -> None:
    _, frames = read_all(sdk259_db3)
    bag = tmp_path / f'{storage}_{compression}'
    assert write_rgbd_bag(bag, frames, storage, compression) == len(frames)
    recording, back = read_all(bag)
    assert recording.kind == 'rosbag2' and recording.passthrough
    for a, b in zip(frames, back, strict=True):
        np.testing.assert_array_equal(a.color, b.color)
        np.testing.assert_array_equal(a.depth_mm, b.depth_mm)
        assert a.intrinsics.K.tolist() == b.intrinsics.K.tolist()
    with open_recording(bag) as recording:
        raw = list(recording.raw_messages())
    assert len(raw) == 4 * len(frames)
    assert {m.topic for m in raw} == {
        '/camera/camera/color/image_raw',
        '/camera/camera/aligned_depth_to_color/image_raw',
        '/camera/camera/color/camera_info',
        '/camera/camera/aligned_depth_to_color/camera_info',
    }


def test_older_namespace_bgr_and_unknown_topics(tmp_path: Path, sdk255_bag: Path) -> None:
    # realsense-ros <= 4.57.3 names (color/image_rect_raw under /camera), bgr8 colour, plus an unknown topic.
    _, frames = read_all(sdk255_bag)
    ts = typestore()
    bag = tmp_path / 'old_layout'
    names = {
        '/camera/camera/color/image_raw': '/camera/color/image_rect_raw',
        '/camera/camera/aligned_depth_to_color/image_raw': '/camera/aligned_depth_to_color/image_raw',
        '/camera/camera/color/camera_info': '/camera/color/camera_info',
        '/camera/camera/aligned_depth_to_color/camera_info': '/camera/aligned_depth_to_color/camera_info',
    }
    with BagWriter(bag, 'sqlite3') as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        for frame in frames:
            bgr = type(frame)(
                frame.index, frame.stamp_ns, frame.color[..., ::-1].copy(), frame.depth_mm, frame.intrinsics
            )
            for topic, msgtype, data in serialize_frame(bgr, frame.stamp_ns):
                if topic == '/camera/camera/color/image_raw':
                    msg = ts.deserialize_cdr(data, msgtype)
                    msg.encoding = 'bgr8'
                    data = bytes(ts.serialize_cdr(msg, msgtype))
                writer.add_topic(names[topic], msgtype)
                writer.write(names[topic], frame.stamp_ns, data)
            writer.write(
                '/chatter',
                frame.stamp_ns,
                bytes(ts.serialize_cdr(ts.types['std_msgs/msg/String'](data='hi'), 'std_msgs/msg/String')),
            )
    recording, back = read_all(bag)
    assert not recording.passthrough  # bgr8 must be converted, so no pass-through
    assert any('/chatter' in w and 'skipping unknown topic' in w for w in recording.warnings)
    for a, b in zip(frames, back, strict=True):
        np.testing.assert_array_equal(a.color, b.color)
        np.testing.assert_array_equal(a.depth_mm, b.depth_mm)


def test_truncated_and_corrupt_bags_give_a_clear_error(
    tmp_path: Path, shared_bag: Path, sdk259_db3: Path
) -> None:
    # ROS 1 bag cut in the middle of its chunks.
    data = shared_bag.read_bytes()
    cut = tmp_path / 'cut.bag'
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagReplayError, match=r'cut\.bag'):
        _, frames = read_all(cut)
    # mcap rosbag2 with its data damaged after the header.
    _, frames = read_all(sdk259_db3)
    bag = tmp_path / 'damaged'
    write_rgbd_bag(bag, frames, 'mcap')
    mcap = bag / 'damaged.mcap'
    blob = bytearray(mcap.read_bytes())
    blob[8:4096] = b'\xff' * 4088  # the header, schema and channel records
    mcap.write_bytes(bytes(blob))
    with pytest.raises(BagReplayError, match=r'damaged') as err:
        read_all(bag)
    assert 'Traceback' not in str(err.value)
    # An mcap whose writer never closed it (no summary, no footer).
    open_bag = tmp_path / 'unclosed'
    write_rgbd_bag(open_bag, frames, 'mcap')
    path = open_bag / 'unclosed.mcap'
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(BagReplayError, match=r'unclosed'):
        read_all(open_bag)
    # Not a bag at all, and a missing file.
    junk = tmp_path / 'junk.db3'
    junk.write_bytes(b'this is not sqlite' * 10)
    with pytest.raises(BagReplayError, match=r'junk\.db3: cannot open bag'):
        read_all(junk)
    with pytest.raises(BagReplayError, match='no such bag'):
        read_all(tmp_path / 'missing.bag')


def test_a_bag_without_camera_topics_is_rejected(tmp_path: Path) -> None:
    ts = typestore()
    bag = tmp_path / 'chatter'
    with BagWriter(bag) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.write(
            '/chatter',
            1,
            bytes(ts.serialize_cdr(ts.types['std_msgs/msg/String'](data='x'), 'std_msgs/msg/String')),
        )
    with pytest.raises(BagReplayError, match='neither a librealsense recording'):
        read_all(bag)
    shutil.rmtree(bag)
