"""A PythonFMU vehicle that fails as third-party FMUs do: kinematic (NED, SI, roles by name) until
simulated time `fail_at`, where its doStep returns an error; a negative `fail_at` fails its
initialisation instead (the agent then exits before it joins the run)."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Failing(Fmi2Slave):
    author = "auvform tests"
    description = "Kinematic AUV whose doStep fails at time fail_at"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u_ref = self.r_ref = self.z_ref = 0.0
        self.x = self.y = self.z = self.psi = self.u = 0.0
        self.x0 = self.y0 = self.z0 = self.psi0 = self.u0 = 0.0
        self.plan_u_max = 2.0
        self.plan_r_max = 0.2
        self.fail_at = 1.0e9
        for name in ("u_ref", "r_ref", "z_ref"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("x", "y", "z", "psi", "u"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        for name in ("x0", "y0", "z0", "psi0", "u0", "plan_u_max", "plan_r_max", "fail_at"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def exit_initialization_mode(self):
        if self.fail_at < 0:
            raise RuntimeError("Failing: initialisation fails (fail_at < 0)")
        self.x, self.y, self.z, self.psi, self.u = self.x0, self.y0, self.z0, self.psi0, self.u0

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at:
            return False
        self.u += (max(0.0, min(self.plan_u_max, self.u_ref)) - self.u) * min(1.0, step_size / 0.5)
        self.psi += max(-self.plan_r_max, min(self.plan_r_max, self.r_ref)) * step_size
        self.x += self.u * math.cos(self.psi) * step_size
        self.y += self.u * math.sin(self.psi) * step_size
        self.z += max(-0.5 * step_size, min(0.5 * step_size, self.z_ref - self.z))
        return True
