"""GeoLanG-ROS rclpy nodes and ROS plumbing.

Nodes are thin: they wire topics and parameters and call into ``geolang_core``.
``geolang_ros.dobot`` (protocol, client, simulator) and ``geolang_ros.bags`` readers do not import rclpy.
"""
