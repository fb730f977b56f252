"""Writing rosbag2 (mcap or sqlite3, zstd optional) through rosbags: a small recorder-side writer, and
``write_rgbd_bag`` that stores frames in the realsense-ros D405 layout (test and CI bags)."""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

from .cdr import serialize_frame, typestore
from .errors import BagReplayError
from .frames import RgbdFrame

STORAGES = ('mcap', 'sqlite3')
COMPRESSIONS = (None, 'zstd')


class BagWriter:
    """A rosbag2 writer that adds connections by topic and flushes every ``flush_every_s`` seconds.

    Use it as a context manager (or call ``close`` in ``finally``): rosbag2 needs ``metadata.yaml``, and mcap
    its summary, which are written on close. zstd compresses mcap chunks, or each message with sqlite3.
    """

    def __init__(
        self,
        path: str | Path,
        storage: str = 'mcap',
        compression: str | None = None,
        flush_every_s: float = 1.0,
    ) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        if storage not in STORAGES:
            raise BagReplayError(f'unknown storage {storage!r}; expected one of {", ".join(STORAGES)}')
        if compression not in COMPRESSIONS:
            raise BagReplayError(f'unknown compression {compression!r}; expected zstd or none')
        self.path = Path(path)
        if self.path.exists():
            raise BagReplayError(f'{self.path} exists already; rosbag2 writers only create new bags')
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        if compression == 'zstd':
            mode = CompressionMode.STORAGE if storage == 'mcap' else CompressionMode.MESSAGE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)  # must precede open()
        self._writer.open()
        self._connections: dict[str, object] = {}
        self._flush_every_s = flush_every_s
        self._last_flush = time.monotonic()
        self.message_count = 0

    def add_topic(self, topic: str, msgtype: str, msgdef: str | None = None) -> None:
        """Register ``topic``; ``msgdef`` (.msg text) registers a type the Jazzy typestore does not know."""
        if topic in self._connections:
            return
        ts = typestore()
        if msgtype not in ts.types:
            if msgdef is None:
                raise BagReplayError(
                    f'{topic}: message type {msgtype} is unknown and no definition was given'
                )
            from rosbags.typesys import get_types_from_msg

            ts.register(get_types_from_msg(msgdef, msgtype))
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=ts)

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Write one CDR message (the topic must have been added)."""
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self.message_count += 1
        if time.monotonic() - self._last_flush > self._flush_every_s:
            self.flush()

    def flush(self) -> None:
        """Push buffered data to disk (sqlite3 commit / finished mcap chunk), so a crash loses little."""
        storage = self._writer.storage
        if hasattr(storage, 'conn'):
            storage.conn.commit()
        if hasattr(storage, 'close_chunk') and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_rgbd_bag(
    path: str | Path,
    frames: Iterable[RgbdFrame],
    storage: str = 'mcap',
    compression: str | None = None,
    start_ns: int = 1_700_000_000_000_000_000,
) -> int:
    """Write frames as realsense-ros topics (rgb8, 16UC1 mm, camera_info); stamps are ``start_ns + stamp_ns``.

    Returns the number of frames written.
    """
    count = 0
    with BagWriter(path, storage, compression) as writer:
        for frame in frames:
            stamp = start_ns + frame.stamp_ns
            for topic, msgtype, data in serialize_frame(frame, stamp):
                writer.add_topic(topic, msgtype)
                writer.write(topic, stamp, data)
            count += 1
    return count
