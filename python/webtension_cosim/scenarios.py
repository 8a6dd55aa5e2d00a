"""The paper's case studies as data: parameter sets, initial condition, connections.

Standard library only (ssp.py imports it to write the parameter sets).  SI units
throughout; kgf appears only in names ending in ``_kgf`` and in what is shown to a person.

Every model default comes from the FMUs' model descriptions, never from a copy here: the
cases' "C_hat = C" and "b_hat = b" are references to the plant's declared ``C_u`` and
``b_u`` (``Nominal``), resolved when a scenario's start values are made.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from .units import G, newton, parse, si_value


def to_kgf(newton_value):
    return newton_value / G


def from_kgf(kgf):
    return kgf * G


@dataclass(frozen=True)
class Nominal:
    """A case value that is the plant's declared start value of ``variable`` (docs/model.md §4).

    The observer cases compensate the nominal friction, "C_hat = C": the plant's own
    default ``C_u`` (and ``b_u``), read from WebPlant's model description.  A plant that
    does not declare the variable (a third-party roll model) leaves the controller's own
    default in place.
    """

    variable: str

    def __repr__(self):
        return f"plant.{self.variable}"


T_REF_KGF = (0.3, 0.5, 0.8)  # the paper's three set points
T_REF_DEFAULT = from_kgf(0.5)  # 4.903325 N

#: Controller parameter sets of the cases (docs/interface.md, docs/model.md §5).
CASES = {
    "Case1": {"feedback": 1, "inertia_compensation": False, "b_hat": 0.0, "C_hat": 0.0},
    "Case2": {"feedback": 1, "inertia_compensation": False, "b_hat": 0.0, "C_hat": Nominal("C_u")},
    "Case3": {"feedback": 1, "inertia_compensation": False, "b_hat": Nominal("b_u"), "C_hat": Nominal("C_u")},
    "Case4": {"feedback": 1, "inertia_compensation": True, "b_hat": Nominal("b_u"), "C_hat": Nominal("C_u")},
    # classical load-cell feedback; C_hat = C stands in for the static friction at the start
    "LC": {"feedback": 3, "C_hat": Nominal("C_u")},
    # beyond the paper (docs/model.md §6, docs/case5.md): Case 4 with b and C identified online
    # from b_hat = C_hat = 0; the plant starts as in Case 1, t(0) = t_ref + C_su/R_u0
    "Case5": {
        "feedback": 1,
        "inertia_compensation": True,
        "b_hat": 0.0,
        "C_hat": 0.0,
        "friction_adaptation": True,
    },
}

CASE_TITLES = {
    "Case1": "Case 1: no compensation",
    "Case2": "Case 2: Coulomb friction",
    "Case3": "Case 3: bearing + Coulomb friction",
    "Case4": "Case 4: inertia + bearing + Coulomb",
    "LC": "load-cell feedback",
    "Case5": "Case 5: friction identified online",
}

LOAD_CELL = 3  # value of the controller's `feedback` for load-cell feedback

#: docs/interface.md "Coupling and timing": connections by name.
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
    "plant.tension",
    "plant.omega_u",
    "plant.omega_r",
    "plant.theta_u",
    "plant.theta_r",
    "plant.v_u",
    "plant.v_r",
    "plant.R_u",
    "plant.R_r",
    "controller.u_u",
    "controller.u_r",
    "controller.tension_est",
    "controller.v_ref",
    "controller.R_u_est",
    "controller.R_r_est",
    "controller.J_u_est",
)

#: The interface every plant must offer (docs/interface.md: the minimum a third-party roll model provides).
PLANT_MINIMUM = ("plant.tension", "plant.omega_u", "plant.omega_r", "plant.theta_u", "plant.theta_r")


def _as_pairs(overrides) -> tuple:
    """Overrides as a hashable, ordered tuple of (name, value) pairs (a dict is fine too)."""
    if isinstance(overrides, Mapping):
        return tuple(overrides.items())
    return tuple(tuple(p) for p in overrides)


@dataclass(frozen=True)
class Scenario:
    """One start-up run: a case, a set point, a communication step and parameter overrides.

    ``t_ref`` is a tension: a bare number is newtons, a string may carry a unit
    (``"0.5 kgf"``, ``"4.9 N"``).  ``plant`` / ``controller`` are overrides by variable name,
    as a dict or (name, value) pairs; values are SI numbers or strings with a unit or a
    factor (``"1 mm"``, ``"0.8x"``), resolved against the FMU's declared unit.
    """

    case: str = "Case4"
    t_ref: float = T_REF_DEFAULT  # N
    step_size: float = 1e-3  # s
    stop_time: float = 10.0  # s
    plant: tuple = ()  # (name, value) overrides of plant parameters, e.g. (("e_u", 1e-3),)
    controller: tuple = ()  # (name, value) overrides of controller parameters

    def __post_init__(self):
        if self.case not in CASES:
            raise ValueError(f"unknown case {self.case!r}; known: {', '.join(CASES)}")
        object.__setattr__(self, "t_ref", newton(self.t_ref))
        object.__setattr__(self, "plant", _as_pairs(self.plant))
        object.__setattr__(self, "controller", _as_pairs(self.controller))

    @property
    def t_ref_kgf(self):
        return to_kgf(self.t_ref)

    def with_(self, **changes) -> Scenario:
        return replace(self, **changes)

    def label(self) -> str:
        extra = "".join(
            f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in self.plant + self.controller
        )
        return f"{self.case} at {self.t_ref_kgf:.1f} kgf, h = {self.step_size * 1e3:g} ms{extra}"


def initial_tension(t_ref: float, C_s: float, C_hat: float, R_u0: float, load_cell: bool) -> float:
    """docs/model.md §5: the plant's t(0) for the controller's bumpless start.

    Observer feedback: the unwind is on the verge of slip with the controller's
    u_u(0) = (R_u0 t_ref - C_hat)/K_u, so R_u0 t(0) = K_u u_u(0) + C_s.
    Load-cell feedback starts at the measured tension, t(0) = t_ref.
    """
    if load_cell:
        return t_ref
    return t_ref + (C_s - C_hat) / R_u0


def _defaults(info) -> dict:
    return info.defaults() if hasattr(info, "defaults") else dict(info)


def case_values(case: str, plant_info, controller_info) -> dict:
    """The controller values of ``case`` with every Nominal resolved from the plant's description."""
    plant_defaults = _defaults(plant_info)
    values = {}
    for name, value in CASES[case].items():
        if isinstance(value, Nominal):
            if value.variable not in plant_defaults:
                continue  # the plant does not declare it: the controller keeps its own default
            value = plant_defaults[value.variable]
        values[name] = value
    return values


def resolve_value(info, name: str, value, base):
    """A start value given by a person (number, bool, or text with unit/factor) as the FMU takes it.

    ``info`` is the FMU's ModelInfo (or a defaults dict, which allows plain numbers only);
    ``base`` is the SI value a factor ("1.2x") applies to.
    """
    variables = getattr(info, "variables", None)
    if variables is None or name not in variables:
        if isinstance(value, str):
            raise ValueError(f"{name}={value!r}: a value with a unit needs the FMU's model description")
        return value
    var = variables[name]
    if var.type == "Boolean":
        if isinstance(value, str):
            if value.strip().lower() not in ("true", "false", "1", "0"):
                raise ValueError(f"{name} is Boolean, got {value!r}")
            return value.strip().lower() in ("true", "1")
        return bool(value)
    if var.type in ("Integer", "Enumeration"):
        if isinstance(value, str):
            return int(value.strip())
        return value
    if var.type != "Real":
        return value
    from .units import to_declared

    declared = info.declared_unit(name)
    si = si_value(parse(value), declared, base) if isinstance(value, str) else float(value)
    return to_declared(si, declared)


def start_values(scenario: Scenario, plant_info, controller_info) -> dict:
    """Start values per FMU instance for ``scenario``.

    ``plant_info`` / ``controller_info`` are the FMUs' ModelInfo (fmuinfo.read_model_info),
    or dicts of their defaults.  The initial condition uses the plant's own static friction
    ``C_su`` and radius ``R_u0`` unless overridden; a plant that declares neither (a
    third-party roll model) is given ``tension_0`` only if it has such a parameter, and the
    controller's ``R_u0`` stands in for the radius.
    """
    plant_defaults = _defaults(plant_info)
    controller_defaults = _defaults(controller_info)
    controller = case_values(scenario.case, plant_info, controller_info)
    for name, value in scenario.controller:
        base = controller.get(name, controller_defaults.get(name))
        if name == "tension_ref":
            base = scenario.t_ref
        controller[name] = resolve_value(controller_info, name, value, base)
    plant = {}
    for name, value in scenario.plant:
        plant[name] = resolve_value(plant_info, name, value, plant_defaults.get(name))
    t_ref = float(controller.pop("tension_ref", scenario.t_ref))
    controller["tension_ref"] = t_ref

    def value(name, overrides, *defaults):
        if name in overrides:
            return overrides[name]
        for d in defaults:
            if name in d:
                return d[name]
        raise KeyError(name)

    C_hat = value("C_hat", controller, controller_defaults)
    C_s = value("C_su", plant, plant_defaults, {"C_su": C_hat})
    R_u0 = value("R_u0", plant, plant_defaults, controller_defaults)
    feedback = value("feedback", controller, controller_defaults)
    t0 = initial_tension(t_ref, C_s, C_hat, R_u0, load_cell=feedback == LOAD_CELL)
    if "tension_0" in plant:
        t0 = plant["tension_0"]  # given: the controller's first load-cell reading follows it
    elif "tension_0" in plant_defaults:
        plant["tension_0"] = t0
    # The controller's inputs at the start, for masters that do not propagate
    # outputs during initialization (rolls at rest, load cell reading t(0)).
    controller.setdefault("tension_meas", t0)
    return {"plant": plant, "controller": controller}


def all_cases(t_ref: float = T_REF_DEFAULT, step_size: float = 1e-3):
    return [Scenario(case=c, t_ref=t_ref, step_size=step_size) for c in CASES]


#: docs/model.md §5 reference table (independent nonlinear simulation), tension in kgf at t_ref = 0.5 kgf.
REFERENCE_TIMES = (1.9, 4.5, 6.9, 9.9)
REFERENCE_KGF = {
    "Case1": (0.600, 0.721, 0.814, 0.802),
    "Case2": (0.500, 0.620, 0.709, 0.690),
    "Case3": (0.500, 0.567, 0.579, 0.516),
    "Case4": (0.500, 0.524, 0.530, 0.509),
    "LC": (0.500, 0.524, 0.530, 0.509),
}
REFERENCE_TOLERANCE_KGF = 0.01  # docs/model.md §5.4: "within 0.01 kgf"

#: The eccentricity scenario: Case 4 with an eccentric unwind roll (docs/model.md §1, (32)).
#: W_u is the weight of a full 70 mm roll of web (rho * g * pi * w * (R_u0^2 - R_core^2)) plus
#: an assumed 1 kg hub; e_u = 1 mm.  Values are assumptions of the scenario, not model defaults.
ECCENTRIC_W_U = 1390.0 * G * 3.141592653589793 * 0.01775 * (0.035**2 - 0.0125**2) + 1.0 * G
ECCENTRIC = Scenario(case="Case4", plant=(("W_u", ECCENTRIC_W_U), ("e_u", 1e-3)))
