"""The paper's case studies as data: parameter sets, initial condition, connections.

Standard library only (ssp.py imports it to write the parameter sets).
SI units throughout; kgf appears only in names ending in ``_kgf``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

G = 9.80665  # m/s², 1 kgf = G newton


def to_kgf(newton):
    return newton / G


def from_kgf(kgf):
    return kgf * G


# MODEL.md §4: the friction the observer cases compensate ("C_hat = C", "b_hat = b").
C_NOMINAL = 0.034323  # N·m, Coulomb friction of the unwind roll
B_NOMINAL = 4.9033e-4  # N·m·s/rad, bearing friction

T_REF_KGF = (0.3, 0.5, 0.8)  # the paper's three set points
T_REF_DEFAULT = from_kgf(0.5)  # 4.903 N

#: Controller parameter sets of the cases (INTERFACE.md, MODEL.md §5).
CASES = {
    "Case1": {"feedback": 1, "inertia_compensation": False, "b_hat": 0.0, "C_hat": 0.0},
    "Case2": {"feedback": 1, "inertia_compensation": False, "b_hat": 0.0, "C_hat": C_NOMINAL},
    "Case3": {"feedback": 1, "inertia_compensation": False, "b_hat": B_NOMINAL, "C_hat": C_NOMINAL},
    "Case4": {"feedback": 1, "inertia_compensation": True, "b_hat": B_NOMINAL, "C_hat": C_NOMINAL},
    # classical load-cell feedback; C_hat = C stands in for the static friction at the start
    "LC": {"feedback": 3, "C_hat": C_NOMINAL},
}

CASE_TITLES = {
    "Case1": "Case 1: no compensation",
    "Case2": "Case 2: Coulomb friction",
    "Case3": "Case 3: bearing + Coulomb friction",
    "Case4": "Case 4: inertia + bearing + Coulomb",
    "LC": "load-cell feedback",
}

LOAD_CELL = 3  # value of the controller's `feedback` for load-cell feedback

#: INTERFACE.md "Coupling and timing": connections by name.
PLANT_CONTROLLER = (
    ("plant.omega_u", "controller.omega_u"),
    ("plant.omega_r", "controller.omega_r"),
    ("plant.theta_u", "controller.theta_u"),
    ("plant.theta_r", "controller.theta_r"),
    ("plant.tension", "controller.tension_meas"),
    ("controller.u_u", "plant.u_u"),
    ("controller.u_r", "plant.u_r"),
)

#: What a start-up run records (all outputs of both FMUs that the study uses).
RECORD = (
    "plant.tension", "plant.omega_u", "plant.omega_r", "plant.theta_u", "plant.theta_r",
    "plant.v_u", "plant.v_r", "plant.R_u", "plant.R_r",
    "controller.u_u", "controller.u_r", "controller.tension_est", "controller.v_ref",
    "controller.R_u_est", "controller.R_r_est", "controller.J_u_est",
)

#: The interface every plant must offer (INTERFACE.md: the minimum a third-party roll model provides).
PLANT_MINIMUM = ("plant.tension", "plant.omega_u", "plant.omega_r", "plant.theta_u", "plant.theta_r")


@dataclass(frozen=True)
class Scenario:
    """One start-up run: a case, a set point, a communication step and parameter overrides."""

    case: str = "Case4"
    t_ref: float = T_REF_DEFAULT  # N
    step_size: float = 1e-3  # s, a multiple of the controller's sample period
    stop_time: float = 10.0  # s
    plant: tuple = ()  # (name, value) overrides of plant parameters, e.g. (("e_u", 1e-3),)
    controller: tuple = ()  # (name, value) overrides of controller parameters

    def __post_init__(self):
        if self.case not in CASES:
            raise ValueError(f"unknown case {self.case!r}; known: {', '.join(CASES)}")

    @property
    def t_ref_kgf(self):
        return to_kgf(self.t_ref)

    def with_(self, **changes) -> "Scenario":
        return replace(self, **changes)

    def label(self) -> str:
        extra = "".join(f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in self.plant + self.controller)
        return f"{self.case} at {self.t_ref_kgf:.1f} kgf, h = {self.step_size * 1e3:g} ms{extra}"


def initial_tension(t_ref: float, C_s: float, C_hat: float, R_u0: float, load_cell: bool) -> float:
    """MODEL.md §5: the plant's t(0) for the controller's bumpless start.

    Observer feedback: the unwind is on the verge of slip with the controller's
    u_u(0) = (R_u0 t_ref - C_hat)/K_u, so R_u0 t(0) = K_u u_u(0) + C_s.
    Load-cell feedback starts at the measured tension, t(0) = t_ref.
    """
    if load_cell:
        return t_ref
    return t_ref + (C_s - C_hat) / R_u0


def start_values(scenario: Scenario, plant_defaults, controller_defaults) -> dict:
    """Start values per FMU instance for ``scenario``.

    ``plant_defaults`` / ``controller_defaults`` map a parameter name to the FMU's
    default (its modelDescription start value); the initial condition uses the
    plant's own static friction ``C_su`` and radius ``R_u0`` unless overridden.
    """
    plant = dict(scenario.plant)
    controller = dict(CASES[scenario.case])
    controller.update(scenario.controller)
    controller["tension_ref"] = scenario.t_ref

    def value(name, overrides, defaults):
        return overrides[name] if name in overrides else defaults[name]

    C_s = value("C_su", plant, plant_defaults)
    R_u0 = value("R_u0", plant, plant_defaults)
    C_hat = value("C_hat", controller, controller_defaults)
    feedback = value("feedback", controller, controller_defaults)
    t0 = initial_tension(scenario.t_ref, C_s, C_hat, R_u0, load_cell=feedback == LOAD_CELL)
    plant["tension_0"] = t0
    # The controller's inputs at the start, for masters that do not propagate
    # outputs during initialization (rolls at rest, load cell reading t(0)).
    controller.setdefault("tension_meas", t0)
    return {"plant": plant, "controller": controller}


def all_cases(t_ref: float = T_REF_DEFAULT, step_size: float = 1e-3):
    return [Scenario(case=c, t_ref=t_ref, step_size=step_size) for c in CASES]

#: MODEL.md §5 reference table (independent nonlinear simulation), tension in kgf at t_ref = 0.5 kgf.
REFERENCE_TIMES = (1.9, 4.5, 6.9, 9.9)
REFERENCE_KGF = {
    "Case1": (0.600, 0.721, 0.814, 0.802),
    "Case2": (0.500, 0.620, 0.709, 0.690),
    "Case3": (0.500, 0.567, 0.579, 0.516),
    "Case4": (0.500, 0.524, 0.530, 0.509),
    "LC": (0.500, 0.524, 0.530, 0.509),
}
REFERENCE_TOLERANCE_KGF = 0.01  # MODEL.md §5 / the issue: "within 0.01 kgf"

#: The eccentricity scenario: Case 4 with an eccentric unwind roll (MODEL.md §1, (32)).
#: W_u is the weight of a full 70 mm roll of web (rho * g * pi * w * (R_u0^2 - R_core^2)) plus
#: an assumed 1 kg hub; e_u = 1 mm.  Values are assumptions for the demonstration.
ECCENTRIC_W_U = 1390.0 * G * 3.141592653589793 * 0.01775 * (0.035 ** 2 - 0.0125 ** 2) + 1.0 * G
ECCENTRIC = Scenario(case="Case4", plant=(("W_u", ECCENTRIC_W_U), ("e_u", 1e-3)))
