"""DOBOT Euler convention (rx, ry, rz in degrees, R = Rz·Ry·Rx) against worked examples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from geolang_ros.dobot.euler import (
    euler_to_matrix,
    euler_to_quaternion,
    matrix_to_euler,
    normalize_deg,
    pose_mm_deg_to_ros,
    quaternion_to_euler,
    quaternion_wxyz,
    ros_to_pose_mm_deg,
)

S = math.sqrt(0.5)


@pytest.mark.parametrize(
    ('euler', 'quaternion_xyzw'),
    [
        ((0, 0, 90), (0, 0, S, S)),
        ((90, 0, 0), (S, 0, 0, S)),
        ((0, 90, 0), (0, S, 0, S)),
        ((180, 0, 0), (1, 0, 0, 0)),
        ((180, 0, -90), (S, -S, 0, 0)),  # tool pointing down, the spec's PositiveKin example
        ((180, 0, 90), (S, S, 0, 0)),
    ],
)
def test_worked_quaternion_examples(euler, quaternion_xyzw):
    q = euler_to_quaternion(*euler)
    assert np.allclose(q, quaternion_xyzw, atol=1e-12) or np.allclose(
        q, -np.array(quaternion_xyzw), atol=1e-12
    )


def test_order_is_extrinsic_xyz_which_the_spec_example_discriminates():
    # §6: the CR5 PositiveKin(0,0,-90,0,90,0) orientation is tool z down with tool x along -y.
    R = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    rx, ry, rz = matrix_to_euler(R)
    assert abs(abs(rx) - 180) < 1e-9 and abs(ry) < 1e-9 and abs(rz + 90) < 1e-9
    # Rx·Ry·Rz instead would be a different matrix for the same numbers
    a, b, c = (math.radians(v) for v in (30, 20, 10))
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    assert np.allclose(euler_to_matrix(30, 20, 10), Rz @ Ry @ Rx)
    assert not np.allclose(euler_to_matrix(30, 20, 10), Rx @ Ry @ Rz)


def test_pose_conversions_to_and_from_ros_units():
    position, q = pose_mm_deg_to_ros((345.0, -117.5, 415.4, 180.0, 0.0, -90.0))
    assert np.allclose(position, (0.345, -0.1175, 0.4154))
    back = ros_to_pose_mm_deg(position, q)
    assert np.allclose(back[:3], (345.0, -117.5, 415.4))
    assert np.allclose(euler_to_matrix(*back[3:]), euler_to_matrix(180, 0, -90))
    assert np.allclose(quaternion_wxyz([1, 2, 3, 4]), [4, 1, 2, 3])


def test_gimbal_lock_keeps_the_rotation():
    for ry in (90.0, -90.0):
        R = euler_to_matrix(40.0, ry, 0.0)
        assert np.allclose(euler_to_matrix(*matrix_to_euler(R)), R, atol=1e-9)


angles = st.floats(-720, 720, allow_nan=False)


@given(angles, st.floats(-89.9, 89.9), angles)
def test_round_trip_matrix_and_quaternion(rx, ry, rz):
    R = euler_to_matrix(rx, ry, rz)
    assert np.allclose(euler_to_matrix(*matrix_to_euler(R)), R, atol=1e-9)
    assert np.allclose(euler_to_matrix(*quaternion_to_euler(euler_to_quaternion(rx, ry, rz))), R, atol=1e-9)
    assert -180 < normalize_deg(rx) <= 180
