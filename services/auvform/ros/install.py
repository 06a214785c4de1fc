"""Whether ROS 2's Python client library is there (the `ros2` extra), checked without importing it."""

from __future__ import annotations

import importlib.util

from auvform.errors import ConfigError

INSTALL_HINT = "pip install -e '.[ros2]' (docs/ros2.md)"


def require_rclpy(where: str) -> None:
    """ConfigError naming `where` when rclpy is not installed."""
    if importlib.util.find_spec("rclpy") is None:
        raise ConfigError(where, f"needs ROS 2's rclpy, which is not installed: {INSTALL_HINT}")
