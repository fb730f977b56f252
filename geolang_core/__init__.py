"""GeoLanG core library: model, data, metrics, grasp geometry, hand-eye calibration, predictor.

This package never imports ROS; everything in it runs and tests without rclpy.
"""

__version__ = '0.1.0'
