"""How frames and poses travel, and nothing of what runs a mission with them.

- The media behind the receiver's `Medium` (`comms.receiver`): `zenoh_medium`, one vehicle's frames
  over Zenoh (lost ones replayed through `frame_replay`), and `inproc_medium`, every frame of an
  in-process run as Python objects.
- Zenoh: the key layout of a run (`keys`), sessions and publishers (`zenoh_session`), liveliness
  (`presence`).
- ROS 2: `ros2`, the fleet's poses and markers on a ROS 2 wire (rclpy).

The two ways of running a mission stand above this: `auvform.in_process` (every agent in one process)
and `auvform.processes` (one OS process each, over Zenoh).
"""
