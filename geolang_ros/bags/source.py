"""Opening and iterating a bag with rosbags; every rosbags failure becomes a ``BagReplayError``."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import BagReplayError


def open_reader(path: Path):  # -> rosbags.highlevel.AnyReader (opened)
    """An opened ``AnyReader`` for a ROS 1 ``.bag``, a rosbag2 directory, or a bare ``.db3`` / ``.mcap``."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise BagReplayError(f'{path}: no such bag')
    store = get_typestore(Stores.ROS1_NOETIC if path.suffix == '.bag' else Stores.ROS2_JAZZY)
    reader = AnyReader([path], default_typestore=store)
    try:
        reader.open()
    except Exception as err:  # rosbags raises several types (ReaderError, AnyReaderError, sqlite3, mcap ...)
        raise BagReplayError(f'{path}: cannot open bag: {_describe(err)}') from None
    return reader


def iter_messages(reader, path: Path, connections: Iterable | None = None) -> Iterator[tuple]:
    """``reader.messages()`` in time order; a failure names the file, message index and last good time."""
    index, last_t, last_topic = 0, None, None
    iterator = reader.messages(connections=list(connections) if connections is not None else None)
    while True:
        try:
            conn, t, raw = next(iterator)
        except StopIteration:
            return
        except Exception as err:
            after = (
                f' after {last_topic} at t={last_t} ns' if last_t is not None else ' before the first message'
            )
            msg = f'{path}: bag is truncated or corrupt at message #{index}{after}: {_describe(err)}'
            raise BagReplayError(msg) from None
        yield conn, t, raw
        index, last_t, last_topic = index + 1, t, conn.topic


def deserialize(reader, conn, raw: bytes, where: str):
    """Deserialize one message; a payload that does not parse is a ``BagReplayError`` naming ``where``."""
    try:
        return reader.deserialize(raw, conn.msgtype)
    except Exception as err:
        raise BagReplayError(f'{where}: cannot deserialize {conn.msgtype}: {_describe(err)}') from None


def deserialize_ros1_image(reader, conn, raw: bytes, where: str) -> tuple[object, float | None]:
    """A librealsense ROS 1 Image; SDK >= 2.49 appends a float32 ``depth_units`` after ``data`` (returned)."""
    try:
        msgdef = reader.typestore.get_msgdef(conn.msgtype)
        msg, pos = msgdef.deserialize_ros1(raw, 0, msgdef.cls, reader.typestore)
    except Exception as err:
        raise BagReplayError(f'{where}: cannot deserialize {conn.msgtype}: {_describe(err)}') from None
    extra = len(raw) - pos
    if extra == 0:
        return msg, None
    if extra == 4:
        return msg, struct.unpack('<f', bytes(raw[pos:]))[0]
    raise BagReplayError(f'{where}: {extra} unexpected bytes after the Image payload')


def _describe(err: BaseException) -> str:
    return f'{type(err).__name__}: {err}'
