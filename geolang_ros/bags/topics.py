"""Topic names: the realsense-ros D405 layout we publish, and the patterns we recognise in recordings."""

from __future__ import annotations

import re

# realsense-ros >= 4.57.4 names with the default camera_namespace:=camera camera_name:=camera.
COLOR_IMAGE = '/camera/camera/color/image_raw'
COLOR_INFO = '/camera/camera/color/camera_info'
DEPTH_IMAGE = '/camera/camera/aligned_depth_to_color/image_raw'
DEPTH_INFO = '/camera/camera/aligned_depth_to_color/camera_info'
OUTPUT_TOPICS = (COLOR_IMAGE, DEPTH_IMAGE, COLOR_INFO, DEPTH_INFO)
OPTICAL_FRAME = 'camera_color_optical_frame'  # aligned depth is published in the colour optical frame

# realsense-ros topics in a rosbag2, under any namespace; color/image_rect_raw is the <= 4.57.3 D405 name.
REALSENSE_ROS_PATTERNS = {
    COLOR_IMAGE: re.compile(r'/color/image_(rect_)?raw$'),
    COLOR_INFO: re.compile(r'/color/camera_info$'),
    DEPTH_IMAGE: re.compile(r'/aligned_depth_to_color/image_raw$'),
    DEPTH_INFO: re.compile(r'/aligned_depth_to_color/camera_info$'),
}

# librealsense recordings (ROS 1 .bag and SDK >= 2.58 .db3 share this tree; the sensor index varies).
_STREAM = r'^/device_\d+/sensor_\d+/(?P<stream>Depth|Color)_0'
RS_IMAGE = re.compile(_STREAM + r'/image/data(?P<compressed>/compressed(Depth)?)?$')
RS_CAMERA_INFO = re.compile(_STREAM + r'/(info/)?camera_info$')  # .bag: info/camera_info, .db3: camera_info
RS_EXTRINSICS = re.compile(_STREAM + r'/tf/(ref_)?\d+$')
RS_DEPTH_UNITS = re.compile(r'^/device_\d+/sensor_\d+/option/Depth[ _]Units/value$')
RS_DEVICE_INFO = re.compile(r'^/device_\d+/info$')
# Everything else librealsense writes that we knowingly ignore (no warning for these).
RS_IGNORED = re.compile(
    r'^/file_version$|^/tf_static$|^/device_\d+/sensor_\d+/(info|option/.*)$'
    r'|^/device_\d+/sensor_\d+/\w+_\d+/(info|image/metadata|image/camera_info|tf/.*)$'
)
