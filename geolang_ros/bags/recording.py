"""``open_recording``: one entry point for every supported recording format."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from . import librealsense, realsense_ros, topics
from .errors import BagReplayError
from .frames import RawMessage, RgbdFrame
from .source import open_reader

LIBREALSENSE_BAG = 'librealsense-bag'  # ROS 1, SDK <= 2.57
LIBREALSENSE_DB3 = 'librealsense-db3'  # rosbag2 sqlite3, SDK >= 2.58
ROSBAG2 = 'rosbag2'  # realsense-ros topics, sqlite3 or mcap


class Recording:
    """An opened recording: ``frames()`` (numpy), or ``raw_messages()`` (CDR) when ``passthrough``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.warnings: list[str] = []
        self._reader = open_reader(self.path)
        try:
            self._classify()
        except BaseException:
            self.close()
            raise

    def _classify(self) -> None:
        conns = list(self._reader.connections)
        names = [c.topic for c in conns]
        if librealsense.is_librealsense(names):
            self.kind = LIBREALSENSE_BAG if self.path.suffix == '.bag' else LIBREALSENSE_DB3
            self._tmap = None
            self.passthrough = False
            depth = [c for c in conns if (m := topics.RS_IMAGE.match(c.topic)) and m['stream'] == 'Depth']
            self.frame_count = sum(c.msgcount for c in depth)
        elif realsense_ros.is_realsense_ros(conns):
            self.kind = ROSBAG2
            self._tmap = realsense_ros.TopicMap(conns, self.path, self.warnings)
            self.passthrough = realsense_ros.can_pass_through(self._reader, self.path, self._tmap)
            color = self._tmap.conn(topics.COLOR_IMAGE)
            self.frame_count = color.msgcount
        else:
            shown = ', '.join(sorted(set(names))[:8]) or 'none'
            msg = (
                f'{self.path}: neither a librealsense recording (/device_0/sensor_N/...) nor realsense-ros '
                f'topics (.../color/image_raw); topics: {shown}'
            )
            raise BagReplayError(msg)

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time)

    @property
    def duration_ns(self) -> int:
        return int(self._reader.end_time - self._reader.start_time)

    def frames(self) -> Iterator[RgbdFrame]:
        """``RgbdFrame``s in time order: colour rgb8, depth uint16 mm aligned to colour, colour intrinsics."""
        if self._tmap is None:
            yield from librealsense.read_frames(self._reader, self.path, self.warnings)
        else:
            yield from realsense_ros.read_frames(self._reader, self.path, self._tmap)

    def raw_messages(self) -> Iterator[RawMessage]:
        """The recorded CDR messages of the four output topics, when ``passthrough`` is true."""
        if not self.passthrough:
            raise BagReplayError(f'{self.path}: {self.kind} recording cannot be passed through; use frames()')
        yield from realsense_ros.read_raw_messages(self._reader, self.path, self._tmap)

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_recording(path: str | Path) -> Recording:
    """Open a librealsense ``.bag`` / ``.db3``, or a realsense-ros rosbag2 (directory, .db3, .mcap)."""
    return Recording(path)
