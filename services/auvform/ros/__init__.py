"""ROS 2 at the edge of the simulator: names, frames and units (`conventions`), shared by the live
ROS 2 gateway and vehicles, and by ROS 2 bags (analysis, export, replay)."""
