"""NED -> ENU conversion for the Foxglove display."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvform.recording.frames import ned_euler_to_enu_quaternion, ned_to_enu
from auvform.ros.conventions import quaternion_from_rpy

NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _ned_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Fossen's R_b^n = Rz(psi) Ry(theta) Rx(phi)."""
    c, s = math.cos, math.sin
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    return rz @ ry @ rx


def test_position_swaps_north_east_and_flips_down() -> None:
    assert ned_to_enu(10.0, 3.0, 5.0) == (3.0, 10.0, -5.0)
    assert math.copysign(1.0, ned_to_enu(1.0, 2.0, 0.0)[2]) == 1.0  # no -0.0 in the output


def test_ned_quaternion_matches_the_zyx_rotation_matrix() -> None:
    rng = np.random.default_rng(4)
    for phi, theta, psi in rng.uniform(-3.0, 3.0, size=(20, 3)):
        assert _matrix(quaternion_from_rpy(phi, theta, psi)) == pytest.approx(
            _ned_rotation(phi, theta, psi), abs=1e-12)


def test_enu_quaternion_is_the_ned_rotation_seen_from_enu_with_an_flu_body() -> None:
    rng = np.random.default_rng(5)
    for phi, theta, psi in rng.uniform(-3.0, 3.0, size=(20, 3)):
        q = ned_euler_to_enu_quaternion(phi, theta, psi)
        assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12) and q[3] >= 0.0
        expected = NED_TO_ENU @ _ned_rotation(phi, theta, psi) @ FLU_TO_FRD
        assert _matrix(q) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("psi", [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.7])
def test_the_nose_points_along_the_heading(psi: float) -> None:
    # Heading psi from north, clockwise: east component sin(psi), north component cos(psi).
    nose = _matrix(ned_euler_to_enu_quaternion(0.0, 0.0, psi)) @ np.array([1.0, 0.0, 0.0])
    assert nose == pytest.approx([math.sin(psi), math.cos(psi), 0.0], abs=1e-12)


def test_heading_north_is_a_quarter_turn_about_enu_up() -> None:
    h = math.sqrt(0.5)
    assert ned_euler_to_enu_quaternion(0.0, 0.0, 0.0) == pytest.approx((0.0, 0.0, h, h), abs=1e-15)


def test_nose_up_pitch_points_the_nose_up_in_enu() -> None:
    nose = _matrix(ned_euler_to_enu_quaternion(0.0, 0.2, 0.0)) @ np.array([1.0, 0.0, 0.0])
    assert nose == pytest.approx([0.0, math.cos(0.2), math.sin(0.2)], abs=1e-12)
    # Roll to starboard (phi > 0) lowers the starboard side: the FLU left axis tilts up.
    left = _matrix(ned_euler_to_enu_quaternion(0.3, 0.0, 0.0)) @ np.array([0.0, 1.0, 0.0])
    assert left[2] == pytest.approx(math.sin(0.3), abs=1e-12)
