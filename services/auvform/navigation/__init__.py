"""Vehicle navigation: what a vehicle believes its pose is (dead reckoning, position fixes, ranging).

Pure code, no I/O: `params` (the mission schema of `vehicles[].navigation`), `navigator` (dead
reckoning and fixes, one object per vehicle), `filter` (the Kalman filter on position), `ranging`
(one-way-travel-time ranges), `streams` (the vehicle's seeded random streams).
"""

from auvform.navigation.filter import PositionFilter
from auvform.navigation.navigator import Navigator, usbl_sigma_m
from auvform.navigation.params import FixesSpec, GpsFixSpec, NavigationSpec, UsblFixSpec
from auvform.navigation.ranging import measured_range

__all__ = ["FixesSpec", "GpsFixSpec", "NavigationSpec", "Navigator", "PositionFilter",
           "UsblFixSpec", "measured_range", "usbl_sigma_m"]
