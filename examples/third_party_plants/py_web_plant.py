"""A roll model of your own, as a pythonfmu class: the web transport of docs/model.md §1 in plain Python.

It has the plant contract's names and units (docs/plant-contract.md) and declares nothing
beyond what pythonfmu writes: no units and no output dependencies.  Build, check and couple it
(README.md beside this file):

    python -m pythonfmu build -f py_web_plant.py            # -> PyWebPlant.fmu
    webtension-cosim check-plant PyWebPlant.fmu --assume-no-feedthrough
    webtension-cosim run --plant PyWebPlant.fmu --assume-no-feedthrough --case Case4

It shares no code with the Rust plant: fixed-step RK4 with the friction mode (stuck or
sliding, Karnopp) decided at the start of each sub-step.  Its outputs are functions of its
state only (do_step integrates, the getters return the state): that is what
--assume-no-feedthrough asserts.  Parameters have the docs/model.md §4 defaults.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class PyWebPlant(Fmi2Slave):
    author = "webtension examples"
    description = "Unwind/rewind web transport (docs/model.md section 1), independent Python implementation"

    PARAMETERS = {
        # name: (default, description)
        "L": (0.3, "free web length [m]"),
        "K": (9468.5, "web spring constant [N/m]"),
        "R_u0": (0.035, "initial unwind radius [m]"),
        "R_r0": (0.0125, "initial rewind radius [m]"),
        "R_core": (0.0125, "core radius [m]"),
        "h": (40e-6, "web thickness [m]"),
        "rho": (1390.0, "web density [kg/m3]"),
        "w": (0.01775, "web width [m]"),
        "J_fix_u": (6.783e-4, "fixed inertia of the unwind drive [kg m2]"),
        "J_fix_r": (6.783e-4, "fixed inertia of the rewind drive [kg m2]"),
        "b_u": (4.9033e-4, "unwind bearing friction [N m s/rad]"),
        "b_r": (4.9033e-4, "rewind bearing friction [N m s/rad]"),
        "C_u": (0.034323, "unwind Coulomb friction [N m]"),
        "C_r": (0.034323, "rewind Coulomb friction [N m]"),
        "C_su": (0.034323, "unwind static friction [N m]"),
        "C_sr": (0.034323, "rewind static friction [N m]"),
        "K_u": (0.0980665, "unwind torque constant [N m/V]"),
        "K_r": (0.0980665, "rewind torque constant [N m/V]"),
        "W_u": (0.0, "unwind roll weight [N]"),
        "e_u": (0.0, "unwind roll eccentricity [m]"),
        "phi_u": (0.0, "eccentricity phase [rad]"),
        "omega_eps": (1e-3, "stick band of the Karnopp friction [rad/s]"),
        "max_step": (2.5e-4, "integration step [s]"),
        "tension_0": (4.903325, "initial web tension [N]"),
    }
    OUTPUTS = ("omega_u", "omega_r", "theta_u", "theta_r", "tension", "v_u", "v_r", "R_u", "R_r")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u_u = 0.0
        self.u_r = 0.0
        for name, (default, _) in self.PARAMETERS.items():
            setattr(self, name, default)
        self.x = None  # state: tension, omega_u, omega_r, theta_u, theta_r
        self.register_variable(Real("u_u", causality=Fmi2Causality.input, description="unwind drive voltage [V]"))
        self.register_variable(Real("u_r", causality=Fmi2Causality.input, description="rewind drive voltage [V]"))
        for name, (_, text) in self.PARAMETERS.items():
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, description=text)
            )
        for _i, name in enumerate(self.OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, getter=(lambda n=name: self._output(n))))

    # ---------------------------------------------------------------- physics
    def _radii(self, theta_u, theta_r):
        R_u = self.R_u0 - self.h * theta_u / (2 * math.pi)
        R_r = self.R_r0 + self.h * theta_r / (2 * math.pi)
        return R_u, R_r

    def _inertia(self, J_fix, R):
        return J_fix + math.pi * self.rho * self.w / 2 * (R**4 - self.R_core**4)

    def _derivatives(self, x, stuck_u, stuck_r):
        t, w_u, w_r, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        if R_u <= self.R_core:
            raise RuntimeError("unwind roll ran out of web")
        ext_u = R_u * t - self.K_u * self.u_u - self.W_u * self.e_u * math.sin(th_u + self.phi_u)
        ext_r = self.K_r * self.u_r - R_r * t
        if stuck_u:
            a_u = 0.0
        else:
            s = math.copysign(1.0, w_u if abs(w_u) >= self.omega_eps else ext_u)
            a_u = (ext_u - self.b_u * w_u - self.C_u * s) / self._inertia(self.J_fix_u, R_u)
        if stuck_r:
            a_r = 0.0
        else:
            s = math.copysign(1.0, w_r if abs(w_r) >= self.omega_eps else ext_r)
            a_r = (ext_r - self.b_r * w_r - self.C_r * s) / self._inertia(self.J_fix_r, R_r)
        V_u, V_r = R_u * w_u, R_r * w_r
        dt = self.K * (V_r - V_u) - t * V_r / self.L
        if t <= 0.0 and dt < 0.0:
            dt = 0.0
        return (dt, a_u, a_r, w_u, w_r)

    def _stuck(self, x):
        t, w_u, w_r, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        ext_u = R_u * t - self.K_u * self.u_u - self.W_u * self.e_u * math.sin(th_u + self.phi_u)
        ext_r = self.K_r * self.u_r - R_r * t
        return (
            abs(w_u) < self.omega_eps and abs(ext_u) <= self.C_su,
            abs(w_r) < self.omega_eps and abs(ext_r) <= self.C_sr,
        )

    def _substep(self, x, dt):
        stuck_u, stuck_r = self._stuck(x)
        x = list(x)
        if stuck_u:
            x[1] = 0.0
        if stuck_r:
            x[2] = 0.0
        f = self._derivatives
        k1 = f(x, stuck_u, stuck_r)
        k2 = f([a + 0.5 * dt * b for a, b in zip(x, k1)], stuck_u, stuck_r)
        k3 = f([a + 0.5 * dt * b for a, b in zip(x, k2)], stuck_u, stuck_r)
        k4 = f([a + dt * b for a, b in zip(x, k3)], stuck_u, stuck_r)
        new = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        # a sliding roll whose speed crosses zero stops there (it never reverses in this process)
        for i in (1, 2):
            if x[i] * new[i] < 0.0:
                new[i] = 0.0
        new[0] = max(new[0], 0.0)
        return new

    # ---------------------------------------------------------------- FMI
    def _initial_state(self):
        return [self.tension_0, 0.0, 0.0, 0.0, 0.0]

    def _output(self, name):
        x = self.x if self.x is not None else self._initial_state()
        t, w_u, w_r, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        return {
            "omega_u": w_u,
            "omega_r": w_r,
            "theta_u": th_u,
            "theta_r": th_r,
            "tension": t,
            "v_u": R_u * w_u,
            "v_r": R_r * w_r,
            "R_u": R_u,
            "R_r": R_r,
        }[name]

    def exit_initialization_mode(self):
        self.x = self._initial_state()

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / self.max_step - 1e-9))
        dt = step_size / n
        x = self.x
        for _ in range(n):
            x = self._substep(x, dt)
        self.x = x
        return True
