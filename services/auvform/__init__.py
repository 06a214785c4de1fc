"""auvform: leader-follower AUV formation co-simulation (the `auvsim` command).

Each AUV is an FMU-packaged dynamics model plus its onboard controller, run as its own process;
vehicles exchange only pose over a modelled acoustic link carried by Zenoh.
"""

__version__ = "0.1.0"
