"""FleetPublisher: the ROS 2 messages it makes of the fleet stream's publications."""

from __future__ import annotations

from typing import Any

import pytest

from auvform.ros.fleet_stream import Odometry


def test_believed_odometry_has_the_filters_variance_on_the_horizontal_axes_only(
        ros_domain: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # The navigation filter estimates north and east (its sigma is per horizontal axis); depth comes
    # from the depth sensor. The exported bag's believed odometry says the same (docs/bags.md).
    from auvform.transport.ros2 import FleetPublisher

    fleet = FleetPublisher(["a"])
    sent: list[list[float]] = []

    class Capture:
        def publish(self, msg: Any) -> None:
            sent.append(list(msg.pose.covariance))

    monkeypatch.setattr(fleet.node, "create_publisher", lambda *args, **kwargs: Capture())
    try:
        fleet.publish([Odometry("a", 1.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0, 1.0), believed=True,
                                position_sigma=2.0)])
    finally:
        fleet.close()
    (cov,) = sent
    expected = [0.0] * 36
    expected[0] = expected[7] = 4.0
    assert cov == expected
