"""Pure formation control: leader trajectories, follower controllers, leader estimators, guidance.

No I/O and no transport here: every class is driven by plain calls (observe a leader pose, step at a
time) so that it runs the same inside an agent process, a test or a sweep.

Modules: trajectory (quintic paths, section 4.1), lalpha (the paper's improved l-alpha controller),
estimators (what a follower believes about its leader), desai (the l-psi baseline), guidance (the
leader's own autopilot commands), shapes (formation slots), factory (controller by name).
"""

from auvform.control.base import ControllerInternals, ControlOutput, FormationParams, Gains, VehicleLimits
from auvform.control.desai import DesaiController, DesaiGains
from auvform.control.estimators import LeaderEstimate, LeaderEstimator, make_estimator
from auvform.control.factory import make_follower_controller
from auvform.control.lalpha import LAlphaController
from auvform.control.shapes import shape_slots

__all__ = [
    "ControlOutput",
    "ControllerInternals",
    "DesaiController",
    "DesaiGains",
    "FormationParams",
    "Gains",
    "LAlphaController",
    "LeaderEstimate",
    "LeaderEstimator",
    "VehicleLimits",
    "make_estimator",
    "make_follower_controller",
    "shape_slots",
]
