"""A roll model with its own names and units, declared in its model description: coupled through a mapping file.

The web transport of docs/model.md §1 as a vendor might ship it: the web force in kN, roll
speeds in rpm, angles in degrees, drive commands in mV, radii in mm, surface speeds in m/min,
and names of its own (``web_force``, ``unwind_speed``, ...).  Its model description says so:
``to_xml`` below adds the <UnitDefinitions> (FMI 2.0 <BaseUnit> factor and exponents), the
``unit`` of each variable, and ``dependencies=""`` on every output (its outputs are functions
of its state only).  pythonfmu 0.7 writes none of these itself; a Modelica or Simulink export
writes them for you.

    python -m pythonfmu build -f vendor_roll.py                  # -> VendorRoll.fmu
    webtension-cosim check-plant VendorRoll.fmu --map vendor_roll.map.toml
    webtension-cosim run --plant VendorRoll.fmu --map vendor_roll.map.toml --case Case4

vendor_roll.map.toml names the contract's variable for each of its own; the master converts
every value with the declared units, so the controller sees newtons and rad/s.  The physics is
that of py_web_plant.py (RK4 sub-steps, Karnopp stick-slip friction), computed in SI inside.
"""

import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

#: Units as FMI 2.0 <BaseUnit>: exponents of kg, m, s, A, rad, and factor (SI = factor * value)
UNITS = {
    "kN": {"kg": 1, "m": 1, "s": -2, "factor": 1000.0},
    "rpm": {"s": -1, "rad": 1, "factor": 0.10471975511965977},
    "deg": {"rad": 1, "factor": 0.017453292519943295},
    "mV": {"kg": 1, "m": 2, "s": -3, "A": -1, "factor": 0.001},
    "mm": {"m": 1, "factor": 0.001},
    "um": {"m": 1, "factor": 1e-6},
    "m": {"m": 1},
    "m/min": {"m": 1, "s": -1, "factor": 0.016666666666666666},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/V": {"s": 1, "A": 1},
    "N/m": {"kg": 1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "rad/s": {"s": -1, "rad": 1},
    "s": {"s": 1},
}

#: name: (SI attribute, unit, SI default, description)
PARAMETERS = {
    "web_force_start": ("t0", "kN", 4.903325, "initial web force"),
    "span_length": ("L", "m", 0.3, "free web length"),
    "web_stiffness": ("K", "N/m", 9468.5, "web spring constant"),
    "unwind_radius_start": ("R_u0", "mm", 0.035, "initial unwind radius"),
    "rewind_radius_start": ("R_r0", "mm", 0.0125, "initial rewind radius"),
    "core_radius": ("R_core", "mm", 0.0125, "core radius"),
    "web_thickness": ("h", "um", 40e-6, "web thickness"),
    "web_density": ("rho", "kg/m3", 1390.0, "web density"),
    "web_width": ("w", "mm", 0.01775, "web width"),
    "unwind_drive_inertia": ("J_fix_u", "kg.m2", 6.783e-4, "fixed inertia of the unwind drive"),
    "rewind_drive_inertia": ("J_fix_r", "kg.m2", 6.783e-4, "fixed inertia of the rewind drive"),
    "unwind_viscous": ("b_u", "N.m.s/rad", 4.9033e-4, "unwind bearing friction"),
    "rewind_viscous": ("b_r", "N.m.s/rad", 4.9033e-4, "rewind bearing friction"),
    "unwind_coulomb": ("C_u", "N.m", 0.034323, "unwind Coulomb friction"),
    "rewind_coulomb": ("C_r", "N.m", 0.034323, "rewind Coulomb friction"),
    "unwind_stiction": ("C_su", "N.m", 0.034323, "unwind static friction"),
    "rewind_stiction": ("C_sr", "N.m", 0.034323, "rewind static friction"),
    "unwind_torque_constant": ("K_u", "N.m/V", 0.0980665, "unwind torque constant"),
    "rewind_torque_constant": ("K_r", "N.m/V", 0.0980665, "rewind torque constant"),
    "stick_band": ("omega_eps", "rad/s", 1e-3, "stick band of the Karnopp friction"),
    "max_step": ("max_step", "s", 2.5e-4, "integration step"),
}
INPUTS = {"unwind_drive": ("u_u", "mV", "unwind drive command; positive brakes"), "rewind_drive": ("u_r", "mV", "")}
OUTPUTS = {
    "web_force": ("tension", "kN", "web force"),
    "unwind_speed": ("omega_u", "rpm", "unwind roll speed, positive paying out"),
    "rewind_speed": ("omega_r", "rpm", "rewind roll speed, positive winding on"),
    "unwind_angle": ("theta_u", "deg", "unwind roll angle since the start"),
    "rewind_angle": ("theta_r", "deg", "rewind roll angle since the start"),
    "unwind_surface_speed": ("v_u", "m/min", "unwind surface speed"),
    "rewind_surface_speed": ("v_r", "m/min", "rewind surface speed"),
    "unwind_radius": ("R_u", "mm", "unwind roll radius"),
    "rewind_radius": ("R_r", "mm", "rewind roll radius"),
}


def _factor(unit):
    return UNITS[unit].get("factor", 1.0)


class VendorRoll(Fmi2Slave):
    author = "webtension examples"
    description = "Unwind/rewind web transport with its own names and units (kN, rpm, deg, mV, mm)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.si = {attr: default for attr, _, default, _ in PARAMETERS.values()}
        self.si.update(u_u=0.0, u_r=0.0)
        self.x = None  # state: tension, omega_u, omega_r, theta_u, theta_r (SI)
        for name, (attr, unit, text) in INPUTS.items():
            self._register(name, attr, unit, text, causality=Fmi2Causality.input)
        for name, (attr, unit, _, text) in PARAMETERS.items():
            self._register(name, attr, unit, text, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name, (attr, unit, text) in OUTPUTS.items():
            f = _factor(unit)
            self.register_variable(
                Real(
                    name, causality=Fmi2Causality.output, description=text, getter=lambda a=attr, f=f: self._out(a) / f
                )
            )

    def _register(self, name, attr, unit, text, **kw):
        f = _factor(unit)
        self.register_variable(
            Real(
                name,
                description=text,
                getter=lambda: self.si[attr] / f,
                setter=lambda v: self.si.__setitem__(attr, v * f),
                **kw,
            )
        )

    # ---------------------------------------------------------------- the model description
    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        units = Element("UnitDefinitions")
        for name, base in UNITS.items():
            attrs = {k: repr(v) if k == "factor" else str(v) for k, v in base.items()}
            SubElement(SubElement(units, "Unit", name=name), "BaseUnit", attrs)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)  # FMI 2.0's element order
        unit_of = {n: u for n, (_, u, *_) in {**INPUTS, **PARAMETERS, **OUTPUTS}.items()}
        for sv in root.iter("ScalarVariable"):
            sv.find("Real").set("unit", unit_of[sv.get("name")])
        for unknown in root.find("ModelStructure/Outputs"):
            unknown.set("dependencies", "")  # the outputs depend on the state only
        return root

    # ---------------------------------------------------------------- physics (SI)
    def _radii(self, th_u, th_r):
        p = self.si
        return p["R_u0"] - p["h"] * th_u / (2 * math.pi), p["R_r0"] + p["h"] * th_r / (2 * math.pi)

    def _inertia(self, J_fix, R):
        p = self.si
        return J_fix + math.pi * p["rho"] * p["w"] / 2 * (R**4 - p["R_core"] ** 4)

    def _external(self, x):
        """The torques on the rolls other than friction: (unwind, rewind)."""
        p = self.si
        t, _, _, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        return R_u * t - p["K_u"] * p["u_u"], p["K_r"] * p["u_r"] - R_r * t

    def _accel(self, w, ext, b, C, J, stuck):
        if stuck:
            return 0.0
        s = math.copysign(1.0, w if abs(w) >= self.si["omega_eps"] else ext)
        return (ext - b * w - C * s) / J

    def _f(self, x, stuck):
        p = self.si
        t, w_u, w_r, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        if R_u <= p["R_core"]:
            raise RuntimeError("unwind roll ran out of web")
        ext_u, ext_r = self._external(x)
        a_u = self._accel(w_u, ext_u, p["b_u"], p["C_u"], self._inertia(p["J_fix_u"], R_u), stuck[0])
        a_r = self._accel(w_r, ext_r, p["b_r"], p["C_r"], self._inertia(p["J_fix_r"], R_r), stuck[1])
        V_u, V_r = R_u * w_u, R_r * w_r
        dt = p["K"] * (V_r - V_u) - t * V_r / p["L"]
        return (0.0 if t <= 0.0 and dt < 0.0 else dt, a_u, a_r, w_u, w_r)

    def _substep(self, x, dt):
        p = self.si
        ext_u, ext_r = self._external(x)
        stuck = (
            abs(x[1]) < p["omega_eps"] and abs(ext_u) <= p["C_su"],
            abs(x[2]) < p["omega_eps"] and abs(ext_r) <= p["C_sr"],
        )
        x = [x[0], 0.0 if stuck[0] else x[1], 0.0 if stuck[1] else x[2], x[3], x[4]]
        k1 = self._f(x, stuck)
        k2 = self._f([a + 0.5 * dt * b for a, b in zip(x, k1)], stuck)
        k3 = self._f([a + 0.5 * dt * b for a, b in zip(x, k2)], stuck)
        k4 = self._f([a + dt * b for a, b in zip(x, k3)], stuck)
        new = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        for i in (1, 2):  # a sliding roll whose speed crosses zero stops there
            if x[i] * new[i] < 0.0:
                new[i] = 0.0
        new[0] = max(new[0], 0.0)
        return new

    # ---------------------------------------------------------------- FMI
    def _out(self, attr):
        x = self.x if self.x is not None else [self.si["t0"], 0.0, 0.0, 0.0, 0.0]
        t, w_u, w_r, th_u, th_r = x
        R_u, R_r = self._radii(th_u, th_r)
        values = {"tension": t, "omega_u": w_u, "omega_r": w_r, "theta_u": th_u, "theta_r": th_r}
        values.update(v_u=R_u * w_u, v_r=R_r * w_r, R_u=R_u, R_r=R_r)
        return values[attr]

    def exit_initialization_mode(self):
        self.x = [self.si["t0"], 0.0, 0.0, 0.0, 0.0]

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / self.si["max_step"] - 1e-9))
        for _ in range(n):
            self.x = self._substep(self.x, step_size / n)
        return True
