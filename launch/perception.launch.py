"""ros2 launch geolang_ros perception.launch.py: the perception node alone (launch/perception.yaml)."""

from __future__ import annotations

from pathlib import Path

from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    here = Path(__file__).resolve().parent
    return LaunchDescription(
        [
            IncludeLaunchDescription(
                PythonLaunchDescriptionSource(str(here / 'geolang.launch.py')),
                launch_arguments={'file': str(here / 'perception.yaml')}.items(),
            )
        ]
    )
