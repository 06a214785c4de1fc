"""KinAuv (see KinAuv.py) that also feels an ocean current: inputs for the water's speed and the
direction it flows towards in degrees counter-clockwise from east (ENU), as a third-party FMU might
name them. Built with PythonFMU, an exporter independent of this project."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class DriftAuv(Fmi2Slave):
    author = "auvform tests"
    description = "Kinematic AUV in ENU with degrees, carried by a current given as speed and direction"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.speed_set = 0.0
        self.turn_set = 0.0
        self.up_set = 0.0
        self.water_speed = 0.0
        self.water_towards_deg = 0.0
        self.east = self.north = self.up = self.yaw_deg = self.speed = 0.0
        self.east0 = self.north0 = self.up0 = self.yaw0 = self.speed0 = 0.0
        for name in ("speed_set", "turn_set", "up_set", "water_speed", "water_towards_deg"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("east", "north", "up", "yaw_deg", "speed"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        for name in ("east0", "north0", "up0", "yaw0", "speed0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def exit_initialization_mode(self):
        self.east, self.north, self.up = self.east0, self.north0, self.up0
        self.yaw_deg, self.speed = self.yaw0, self.speed0

    def do_step(self, current_time, step_size):
        target = max(0.0, min(2.0, self.speed_set))
        self.speed += (target - self.speed) * min(1.0, step_size / 0.5)
        self.yaw_deg += max(-10.0, min(10.0, self.turn_set)) * step_size
        self.yaw_deg = (self.yaw_deg + 180.0) % 360.0 - 180.0
        yaw = math.radians(self.yaw_deg)
        towards = math.radians(self.water_towards_deg)
        self.east += (self.speed * math.cos(yaw) + self.water_speed * math.cos(towards)) * step_size
        self.north += (self.speed * math.sin(yaw) + self.water_speed * math.sin(towards)) * step_size
        self.up += max(-0.5 * step_size, min(0.5 * step_size, self.up_set - self.up))
        return True
