"""Reading RealSense recordings and writing rosbag2 with pure rosbags (no rclpy).

``open_recording(path)`` reads librealsense ROS 1 ``.bag`` and SDK >= 2.58 ``.db3`` recordings and
realsense-ros rosbag2 bags (sqlite3 / mcap), and yields ``RgbdFrame``s in the realsense-ros D405 layout:
colour rgb8, depth uint16 mm aligned to colour, colour intrinsics.
"""

from .errors import BagReplayError
from .frames import RawMessage, RgbdFrame
from .recording import Recording, open_recording
from .writer import BagWriter, write_rgbd_bag

__all__ = [
    'BagReplayError',
    'BagWriter',
    'RawMessage',
    'Recording',
    'RgbdFrame',
    'open_recording',
    'write_rgbd_bag',
]
