"""Nova 2 kinematics from the URDF against the spec's derived FK table (§7), and IK round trips."""

from __future__ import annotations

import numpy as np
import pytest

from geolang_ros.dobot.euler import euler_to_matrix, pose_to_transform, transform_to_pose
from geolang_ros.dobot.kinematics import NOVA2, IKError, forward_kinematics, reach_distance_mm, solve_ik


@pytest.mark.parametrize(
    ('joints', 'pose'),
    [
        ((0, 0, 0, 0, 0, 0), (0.00, -205.50, 848.41, -90, 0, 180)),
        ((0, 0, -90, 0, 90, 0), (345.01, -117.50, 415.39, 180, 0, -90)),
        ((0, 0, 90, 0, -90, 0), (-345.01, -117.50, 415.40, -180, 0, 90)),
        ((0, -30, -60, 0, 90, 0), (485.01, -117.50, 377.88, 180, 0, -90)),
        ((90, 0, -90, 0, 90, 0), (117.50, 345.01, 415.39, 180, 0, 0)),
    ],
)
def test_forward_kinematics_matches_the_spec_table(joints, pose):
    got = transform_to_pose(forward_kinematics(joints))
    assert np.allclose(got[:3], pose[:3], atol=0.01)
    assert np.allclose(euler_to_matrix(*got[3:]), euler_to_matrix(*pose[3:]), atol=1e-4)


@pytest.mark.parametrize(
    'pose',
    [
        (300, 0, 200, 180, 0, 0),
        (-500, 100, 200, 150, 0, 90),
        (250, -300, 250, 180, 0, 0),
        (400, 150, 60, 180, 0, 45),
    ],
)
def test_inverse_kinematics_round_trips(pose):
    T = pose_to_transform(pose)
    joints = solve_ik(T, (0, 0, -90, 0, 90, 0))
    assert np.allclose(forward_kinematics(joints), T, atol=1e-4)


def test_targets_beyond_the_625_mm_reach_are_refused():
    assert NOVA2.reach_mm == 625.0
    with pytest.raises(IKError, match='beyond the nova2 reach of 625 mm'):
        solve_ik(pose_to_transform((700, 0, 223.4, 180, 0, 0)), (0, 0, -90, 0, 90, 0))
    assert reach_distance_mm((0, 0, 223.4)) == 0.0
