"""ROS 2 names and the NED/FRD <-> ENU/FLU conversions, checked against SciPy's rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from auvform.ros import conventions as rc

angles = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
pitches = st.floats(min_value=-1.5, max_value=1.5, allow_nan=False)


@pytest.mark.parametrize(
    ("vid", "name"),
    [("leader", "leader"), ("f-1", "f_1"), ("a--b", "a_b"), ("2nd", "v2nd"), ("x_", "x"), ("__", "v")],
)
def test_ros_name_is_a_valid_token(vid: str, name: str) -> None:
    assert rc.ros_name(vid) == name


def test_ros_names_refuses_a_collision() -> None:
    with pytest.raises(ValueError, match="'a-b' and 'a_b'"):
        rc.ros_names(["a-b", "a_b"])


def test_topics() -> None:
    t = rc.topics_for("f-1")
    assert (t.odom, t.believed_odom, t.leader_pose, t.base_link) == (
        "/f_1/odom", "/f_1/believed/odom", "/f_1/leader_pose", "f_1/base_link")


@given(angles, pitches, angles)
def test_quaternion_matches_scipy_and_round_trips(roll: float, pitch: float, yaw: float) -> None:
    q = rc.quaternion_from_rpy(roll, pitch, yaw)
    expected = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()  # x, y, z, w
    assert np.allclose(q, expected) or np.allclose(q, -expected)
    back = rc.rpy_from_quaternion(*q)
    assert np.allclose(back, (roll, pitch, yaw), atol=1e-9)


@given(angles, pitches, angles)
def test_attitude_is_the_same_rotation_in_both_frames(phi: float, theta: float, psi: float) -> None:
    # A vector in FRD body axes, rotated into NED, must equal the same vector in FLU axes rotated
    # into ENU once both results are expressed in one frame.
    r_ned = Rotation.from_euler("ZYX", [psi, theta, phi])
    r_enu = Rotation.from_quat(rc.attitude_ned_to_enu(phi, theta, psi))
    v_frd = np.array([1.0, 0.3, -0.2])
    n, e, d = r_ned.apply(v_frd)
    assert np.allclose(r_enu.apply(rc.body_frd_to_flu(*v_frd)), rc.ned_to_enu(n, e, d))
    back = rc.attitude_enu_to_ned(*rc.attitude_ned_to_enu(phi, theta, psi))
    assert math.isclose(back[0], phi, abs_tol=1e-9) and math.isclose(back[1], theta, abs_tol=1e-9)
    assert math.isclose(math.remainder(back[2] - psi, 2 * math.pi), 0.0, abs_tol=1e-9)


def test_heading_east_is_enu_yaw_zero() -> None:
    assert rc.yaw_ned_to_enu(math.pi / 2) == 0.0
    assert rc.enu_to_ned(*rc.ned_to_enu(1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    x, y, z, w = rc.attitude_ned_to_enu(0.0, 0.0, 0.0)  # north in NED is +90 deg ENU yaw
    psi = rc.attitude_enu_to_ned_arrays(*map(np.array, (x, y, z, w)))[2]
    assert math.isclose(float(psi), 0.0, abs_tol=1e-12)


@given(angles, pitches, angles, st.floats(min_value=0.5, max_value=2.0))
def test_a_quaternion_off_unit_length_is_read_as_its_direction(roll: float, pitch: float, yaw: float,
                                                               scale: float) -> None:
    # tf2 reads a quaternion's rotation scaled by 2 / |q|^2: drivers' quaternions are often a little off.
    q = tuple(scale * c for c in rc.quaternion_from_rpy(roll, pitch, yaw))
    assert np.allclose(rc.rpy_from_quaternion(*q), (roll, pitch, yaw), atol=1e-9)
    arrays = rc.attitude_enu_to_ned_arrays(*(np.array([c]) for c in q))
    assert np.allclose([a[0] for a in arrays], rc.attitude_enu_to_ned(*q), atol=1e-12)


def test_a_zero_quaternion_is_not_a_rotation() -> None:
    with pytest.raises(ValueError, match=r"the quaternion \(0, 0, 0, 0\) is not a rotation"):
        rc.rpy_from_quaternion(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="is not a rotation"):
        rc.rpy_from_quaternion(0.0, 0.0, math.nan, 1.0)
    zeros = np.array([0.0, 0.0])
    phi, theta, psi = rc.attitude_enu_to_ned_arrays(zeros, zeros, zeros, np.array([0.0, 1.0]))
    assert np.isnan([phi[0], theta[0], psi[0]]).all()
    assert (phi[1], theta[1], psi[1]) == (0.0, 0.0, math.pi / 2)
