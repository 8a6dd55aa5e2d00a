"""A batch study as data: its description (TOML or inline), its runs, their ids, and the checks.

A study is a base scenario (a paper case, optionally with fixed values and .ssv parameter
files), axes over any plant or controller parameter or input (a grid of values, explicit
points, or seeded Latin-hypercube / Monte Carlo samples between two bounds), the stop
time, the communication step, and what to record.  docs/studies.md is the reference for
the format, the order of the runs, the sampling algorithm and the run-id algorithm; the
Rust master implements the same from that document.

    study = load_study("mismatch.toml")            # or Study.grid(...), Study.from_cli(...)
    runs = plan(study, plant_info, controller_info)  # validated: StudyError before any run
    runs[0].run_id, runs[0].values                 # '3c0f...', {'controller.C_hat': 0.0274...}
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import struct
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from .scenarios import CASES, PLANT_CONTROLLER, Nominal
from .units import UnitError, from_declared, parse, si_value, to_declared

FORMAT = 1
INSTANCES = ("plant", "controller")
_NAME = re.compile(r"^(plant|controller)\.[A-Za-z_][A-Za-z0-9_]*$")
_CONNECTED = {dst: src for src, dst in PLANT_CONTROLLER}


class StudyError(ValueError):
    """A study that cannot run: every problem found, each naming the axis and the value."""

    def __init__(self, problems):
        self.problems = list(problems) if not isinstance(problems, str) else [problems]
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class Axis:
    """One swept variable: ``values`` (a grid axis) or ``low``/``high`` (a sampled axis).

    Values are what a person typed: numbers (SI), ``"0.5 kgf"``, ``"1.2x"``, ``true``.
    """

    name: str
    values: tuple = ()
    low: object = None
    high: object = None

    @property
    def sampled(self) -> bool:
        return self.low is not None


@dataclass(frozen=True)
class Study:
    case: str = "Case4"
    axes: tuple = ()  # Axis, in order: grid axes combine as a product, sampled axes are sampled together
    points: tuple = ()  # explicit points: ({name: value}, ...), combined with the grid
    set: dict = field(default_factory=dict)  # fixed values of every run {name: value}
    ssv: dict = field(default_factory=dict)  # {instance: path of an .ssv parameter set}
    samples: int = 0  # number of samples of the sampled axes
    method: str = "lhs"  # "lhs" (Latin hypercube) or "mc" (Monte Carlo)
    seed: int = 0
    stop_time: float = 10.0
    step_size: float = 1e-3
    record: tuple = ()  # trajectories to store per run ("<instance>.<variable>"); () = none
    settle_band: float = 0.3  # N, the band of the settling times
    name: str = "study"
    plant: str | None = None  # FMU paths (None: the default dist/ folder)
    controller: str | None = None
    plant_map: str | None = None  # the plant's mapping file (docs/plant-contract.md), if it needs one
    assume_no_feedthrough: bool = False  # take the plant's outputs as free of its inputs

    @classmethod
    def grid(cls, case="Case4", axes: dict | None = None, **kw) -> Study:
        """A grid study: ``{"controller.C_hat": ["0.8x", "1.2x"], ...}`` (a product over the axes)."""
        return cls(case=case, axes=tuple(Axis(n, tuple(v)) for n, v in (axes or {}).items()), **kw)

    def with_(self, **changes) -> Study:
        return replace(self, **changes)


@dataclass(frozen=True)
class Run:
    """One run of a study: its position, its id and every value it sets (SI, typed)."""

    index: int
    run_id: str
    values: dict  # name -> float | int | bool, SI: the study's fixed values and this run's axis values
    axes: dict  # name -> value: the axis values only (the result table's axis columns)


# ---------------------------------------------------------------------------- reading


def _time(value, what) -> float:
    q = parse(value)
    if q.relative:
        raise StudyError(f"{what}: {value!r} cannot be a factor")
    return si_value(q, dims_unit("s"))


def dims_unit(name):
    from .units import unit

    return unit(name)


def _split_list(text: str) -> list[str]:
    return [p.strip() for p in text.split(",") if p.strip()]


def load_study(path) -> Study:
    """A study from a TOML file (docs/studies.md, "The study file")."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: {e}") from None
    return study_from_dict(data, base_dir=path.parent, name=path.stem)


def study_from_dict(data: dict, base_dir=Path("."), name="study") -> Study:
    problems = []
    known = {"study", "set", "axis", "point", "sampling", "fmus", "metrics", "ssv"}
    for key in data:
        if key not in known:
            problems.append(f"unknown table [{key}] (known: {', '.join(sorted(known))})")
    s = data.get("study", {})
    for key in s:
        if key not in ("name", "case", "stop_time", "step_size", "record"):
            problems.append(f"[study]: unknown key {key!r}")
    axes = []
    for i, a in enumerate(data.get("axis", [])):
        if "name" not in a:
            problems.append(f"[[axis]] #{i + 1}: no name")
            continue
        extra = set(a) - {"name", "values", "range"}
        if extra:
            problems.append(f"axis {a['name']}: unknown key(s) {', '.join(sorted(extra))}")
        if ("values" in a) == ("range" in a):
            problems.append(f"axis {a['name']}: give either values = [...] or range = [low, high]")
            continue
        if "values" in a:
            if not isinstance(a["values"], list) or not a["values"]:
                problems.append(f"axis {a['name']}: values must be a non-empty list")
                continue
            axes.append(Axis(a["name"], tuple(a["values"])))
        else:
            if not isinstance(a["range"], list) or len(a["range"]) != 2:
                problems.append(f"axis {a['name']}: range must be [low, high]")
                continue
            axes.append(Axis(a["name"], (), a["range"][0], a["range"][1]))
    sampling = data.get("sampling", {})
    for key in sampling:
        if key not in ("method", "samples", "seed"):
            problems.append(f"[sampling]: unknown key {key!r}")
    fmus = data.get("fmus", {})
    for key in fmus:
        if key not in ("plant", "controller", "plant_map", "assume_no_feedthrough"):
            problems.append(f"[fmus]: unknown key {key!r} (known: plant, controller, plant_map, assume_no_feedthrough)")
    if not isinstance(fmus.get("assume_no_feedthrough", False), bool):
        problems.append("[fmus] assume_no_feedthrough: give true or false")
    metrics = data.get("metrics", {})
    try:
        band = si_value(parse(metrics.get("settle_band", 0.3)), dims_unit("N"))
    except (ValueError, UnitError) as e:
        problems.append(f"[metrics] settle_band: {e}")
        band = 0.3
    kw = {}
    for key, conv in (("stop_time", _time), ("step_size", _time)):
        if key in s:
            try:
                kw[key] = conv(s[key], f"[study] {key}")
            except (ValueError, UnitError) as e:
                problems.append(f"[study] {key}: {e}")
    if problems:
        raise StudyError(problems)

    def rel(p):
        return None if p is None else str((Path(base_dir) / p) if not Path(p).is_absolute() else p)

    return Study(
        case=s.get("case", "Case4"),
        axes=tuple(axes),
        points=tuple(dict(p) for p in data.get("point", [])),
        set=dict(data.get("set", {})),
        ssv={k: rel(v) for k, v in data.get("ssv", {}).items()},
        samples=int(sampling.get("samples", 0)),
        method=str(sampling.get("method", "lhs")),
        seed=int(sampling.get("seed", 0)),
        record=tuple(s.get("record", ())),
        settle_band=band,
        name=str(s.get("name", name)),
        plant=rel(fmus.get("plant")),
        controller=rel(fmus.get("controller")),
        plant_map=rel(fmus.get("plant_map")),
        assume_no_feedthrough=fmus.get("assume_no_feedthrough", False),
        **kw,
    )


def study_from_cli(case="Case4", sets=(), samples_spec=(), samples=0, method="lhs", seed=0, **kw) -> Study:
    """The inline form: ``--set NAME=V`` (one value: fixed; ``V1,V2,...``: a grid axis) and
    ``--sample NAME=LOW..HIGH`` (a sampled axis)."""
    fixed, axes, problems = {}, [], []
    for item in sets:
        name, sep, text = item.partition("=")
        if not sep:
            problems.append(f"--set {item!r}: expected NAME=VALUE[,VALUE...]")
            continue
        values = _split_list(text)
        if not values:
            problems.append(f"--set {item!r}: no value")
        elif len(values) == 1:
            fixed[name.strip()] = values[0]
        else:
            axes.append(Axis(name.strip(), tuple(values)))
    for item in samples_spec:
        name, sep, text = item.partition("=")
        low, dots, high = text.partition("..")
        if not sep or not dots:
            problems.append(f"--sample {item!r}: expected NAME=LOW..HIGH")
            continue
        axes.append(Axis(name.strip(), (), low.strip(), high.strip()))
    if problems:
        raise StudyError(problems)
    return Study(case=case, axes=tuple(axes), set=fixed, samples=samples, method=method, seed=seed, **kw)


# ---------------------------------------------------------------------------- sampling


class SplitMix64:
    """The study's random numbers (docs/studies.md, "Sampling"): SplitMix64, doubles in [0, 1)."""

    MASK = (1 << 64) - 1

    def __init__(self, seed: int):
        self.state = seed & self.MASK

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & self.MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self.MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self.MASK
        return z ^ (z >> 31)

    def next_double(self) -> float:
        return (self.next_u64() >> 11) * (1.0 / 9007199254740992.0)


def unit_samples(method: str, n: int, dims: int, seed: int) -> list[list[float]]:
    """n points in [0, 1)^dims: rows are samples, columns the sampled axes in order."""
    rng = SplitMix64(seed)
    if method == "mc":
        return [[rng.next_double() for _ in range(dims)] for _ in range(n)]
    if method != "lhs":
        raise StudyError(f"sampling method {method!r}: use 'lhs' or 'mc'")
    cols = []
    for _ in range(dims):
        perm = list(range(n))
        for i in range(n - 1, 0, -1):
            k = int(rng.next_double() * (i + 1))
            perm[i], perm[k] = perm[k], perm[i]
        cols.append([(perm[i] + rng.next_double()) / n for i in range(n)])
    return [[cols[j][i] for j in range(dims)] for i in range(n)]


# ---------------------------------------------------------------------------- resolving


class _Resolver:
    """Turns typed values into checked SI values for one study and its two FMUs."""

    def __init__(self, study: Study, infos: dict):
        self.study = study
        self.infos = infos
        self.problems = []
        self.bad_names = set()
        self.case_si = {}
        if study.case not in CASES:
            self.problems.append(f"case {study.case!r}: unknown; known: {', '.join(CASES)}")
            return
        plant = infos["plant"]
        for name, value in CASES[study.case].items():
            if isinstance(value, Nominal):
                if value.variable not in plant.variables:
                    continue
                value = from_declared(plant.start(value.variable), plant.declared_unit(value.variable))
            self.case_si[f"controller.{name}"] = value

    def variable(self, name: str, where: str):
        """The variable ``name`` may set, or None (its problem noted once, however many values it has)."""
        if name in self.bad_names:
            return None
        n_before = len(self.problems)
        v = self._variable(name, where.split(" (")[0])
        if v is None and len(self.problems) > n_before:
            self.bad_names.add(name)
        return v

    def _variable(self, name: str, where: str):
        if not isinstance(name, str) or not _NAME.match(name):
            self.problems.append(f"{where}: {name!r} is not '<plant|controller>.<variable>'")
            return None
        inst, var = name.split(".", 1)
        info = self.infos[inst]
        if var not in info.variables:
            import difflib

            close = difflib.get_close_matches(var, list(info.variables), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            renamed = getattr(info, "renamed", {})
            if var in renamed:
                hint = f" (the mapping file makes it the contract's {renamed[var]!r}: use {inst}.{renamed[var]})"
            self.problems.append(f"{where}: {info.model_name} has no variable {var!r}{hint}")
            return None
        v = info.variables[var]
        if v.causality not in ("parameter", "input") or v.variability == "constant":
            self.problems.append(
                f"{where}: {name} is {v.variability} {v.causality}; only parameters and inputs can be set"
            )
            return None
        if name in _CONNECTED:
            self.problems.append(f"{where}: {name} is connected to {_CONNECTED[name]}, which sets it")
            return None
        if v.type not in ("Real", "Integer", "Boolean"):
            self.problems.append(f"{where}: {name} is {v.type}; only Real, Integer and Boolean can be set")
            return None
        return v

    def base_si(self, name: str, fixed_si: dict):
        if name in fixed_si:
            return fixed_si[name]
        if name in self.case_si:
            return self.case_si[name]
        inst, var = name.split(".", 1)
        info = self.infos[inst]
        start = info.start(var)
        if start is None:
            return None
        return from_declared(start, info.declared_unit(var)) if info.variables[var].type == "Real" else start

    def value(self, name: str, text, where: str, fixed_si: dict):
        """The SI value of ``text`` for ``name``, checked; None (and a problem noted) if it fails."""
        v = self.variable(name, where)
        if v is None:
            return None
        inst, var = name.split(".", 1)
        info = self.infos[inst]
        label = f"{where}: {text!r}"
        if v.type == "Boolean":
            if isinstance(text, bool):
                return text
            if isinstance(text, str) and text.strip().lower() in ("true", "false"):
                return text.strip().lower() == "true"
            self.problems.append(f"{label}: {name} is Boolean; give true or false")
            return None
        if v.type == "Integer":
            if isinstance(text, bool) or not (
                isinstance(text, int) or (isinstance(text, str) and re.fullmatch(r"\s*[+-]?\d+\s*", text))
            ):
                self.problems.append(f"{label}: {name} is Integer; give a whole number")
                return None
            x = int(text)
            self._check_bounds(label, v, x, x, None)
            return x
        try:
            declared = info.declared_unit(var)
            q = parse(text)
            base = self.base_si(name, fixed_si) if q.relative else None
            x = si_value(q, declared, base)
        except (ValueError, UnitError) as e:
            self.problems.append(f"{label}: {e}")
            return None
        if not math.isfinite(x):
            self.problems.append(f"{label}: not a finite number")
            return None
        self._check_bounds(label, v, x, to_declared(x, declared), v.unit)
        return x

    def _check_bounds(self, label, v, x_si, x_declared, unit):
        u = f" {unit}" if unit else ""
        if v.min is not None and x_declared < v.min:
            self.problems.append(f"{label} is {x_si!r}{u}, below the FMU's min {v.min!r}{u}")
        if v.max is not None and x_declared > v.max:
            self.problems.append(f"{label} is {x_si!r}{u}, above the FMU's max {v.max!r}{u}")


def _ssv_values(path, instance, info) -> dict:
    """{"<instance>.<name>": typed value} of an SSP 1.0 parameter set file (.ssv)."""
    import xml.etree.ElementTree as ET

    ns = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    root = ET.parse(path).getroot()
    out = {}
    for p in root.iter(f"{ns}Parameter"):
        for kind in ("Real", "Integer", "Boolean"):
            el = p.find(f"{ns}{kind}")
            if el is not None:
                text = el.get("value")
                unit = el.get("unit")
                out[f"{instance}.{p.get('name')}"] = f"{text} {unit}" if unit and kind == "Real" else text
    return out


def plan(study: Study, plant_info, controller_info, coupling=None) -> list[Run]:
    """Every run of ``study``, in study order, each with its id; StudyError lists every problem.

    ``plant_info`` is the plant as the study sees it (through its mapping: contract.Coupling.view)
    and ``coupling`` that Coupling (None: the plant as it is), which the run ids include.
    """
    infos = {"plant": plant_info, "controller": controller_info}
    r = _Resolver(study, infos)
    if r.problems:
        raise StudyError(r.problems)
    problems = r.problems
    if study.stop_time <= 0 or not math.isfinite(study.stop_time):
        problems.append(f"stop time {study.stop_time!r} s: must be positive")
    if study.step_size <= 0 or not math.isfinite(study.step_size):
        problems.append(f"communication step {study.step_size!r} s: must be positive")
    else:
        n = study.stop_time / study.step_size
        if abs(n - round(n)) > 1e-6:
            problems.append(f"stop time {study.stop_time} s is not a whole number of steps of {study.step_size} s")
    for name in study.record:
        if not isinstance(name, str) or "." not in name or name.split(".", 1)[0] not in infos:
            problems.append(f"record: {name!r} is not '<plant|controller>.<variable>'")
        elif name.split(".", 1)[1] not in infos[name.split(".", 1)[0]].variables:
            problems.append(f"record: {name!r}: no such variable")

    # fixed values: the .ssv files, then [set] (which wins)
    fixed_text = {}
    for inst, path in study.ssv.items():
        if inst not in infos:
            problems.append(f"ssv: unknown instance {inst!r} (plant or controller)")
            continue
        try:
            fixed_text.update(_ssv_values(path, inst, infos[inst]))
        except Exception as e:  # noqa: BLE001 - a missing or unreadable file is a problem of the study
            problems.append(f"ssv {inst} = {path}: {e}")
    fixed_text.update(study.set)
    fixed_si = {}
    for name, text in fixed_text.items():
        x = r.value(name, text, f"set {name}", fixed_si)
        if x is not None:
            fixed_si[name] = x

    # the three kinds of axes; a name may appear in only one of them
    grid_axes = [a for a in study.axes if not a.sampled]
    sampled_axes = [a for a in study.axes if a.sampled]
    seen = {}
    for a in study.axes:
        if a.name in seen:
            problems.append(f"axis {a.name}: given twice")
        seen[a.name] = "axis"
    point_names = []
    for p in study.points:
        for name in p:
            if name in seen and seen[name] == "axis":
                problems.append(f"point {name}: also an axis")
            if name not in point_names:
                point_names.append(name)
    for p in study.points:
        missing = [n for n in point_names if n not in p]
        if missing:
            problems.append(f"point {p}: has no value for {', '.join(missing)} (every point sets the same names)")

    grid_values = []
    for a in grid_axes:
        vals = []
        for i, text in enumerate(a.values):
            x = r.value(a.name, text, f"axis {a.name} (value {i + 1})", fixed_si)
            vals.append(x)
        grid_values.append(vals)
    bounds = []
    for a in sampled_axes:
        lo = r.value(a.name, a.low, f"axis {a.name} (low)", fixed_si)
        hi = r.value(a.name, a.high, f"axis {a.name} (high)", fixed_si)
        v = infos[a.name.split(".", 1)[0]].variables.get(a.name.split(".", 1)[1])
        if v is not None and v.type != "Real":
            problems.append(f"axis {a.name}: a range needs a Real variable, {a.name} is {v.type}")
        elif lo is not None and hi is not None and not lo < hi:
            problems.append(f"axis {a.name}: range low {lo!r} is not below high {hi!r}")
        bounds.append((lo, hi))
    if sampled_axes and study.samples <= 0:
        problems.append("sampled axes need samples > 0 ([sampling] samples = N, or --samples N)")
    if study.samples > 0 and not sampled_axes:
        problems.append("samples given but no axis has a range")
    if study.method not in ("lhs", "mc"):
        problems.append(f"sampling method {study.method!r}: use 'lhs' or 'mc'")
    point_values = []
    for j, p in enumerate(study.points):
        pv = {}
        for name, text in p.items():
            pv[name] = r.value(name, text, f"point {j + 1} {name}", fixed_si)
        point_values.append(pv)
    for name in point_names:
        if name in fixed_si:
            problems.append(f"point {name}: also a fixed value in [set]")
    for a in study.axes:
        if a.name in study.set:  # (an axis over a value of an .ssv file is fine: the axis wins)
            problems.append(f"axis {a.name}: also a fixed value in [set]")
    if problems:
        raise StudyError(problems)

    samples = [{}]
    if sampled_axes:
        samples = []
        for u in unit_samples(study.method, study.samples, len(sampled_axes), study.seed):
            samples.append({a.name: lo + (hi - lo) * x for a, (lo, hi), x in zip(sampled_axes, bounds, u)})
    grid = [dict(zip([a.name for a in grid_axes], combo)) for combo in itertools.product(*grid_values)]
    points = point_values or [{}]
    guids = {"plant": plant_info.guid, "controller": controller_info.guid}
    couplings = {"plant": coupling.canonical()} if coupling is not None else {}
    runs, ids = [], set()
    for p, g, s in itertools.product(points, grid, samples):
        axes = {**p, **g, **s}
        values = {k: v for k, v in fixed_si.items() if k not in axes}
        values.update(axes)
        rid = run_id(study.case, values, study.stop_time, study.step_size, guids, couplings)
        if rid in ids:
            continue
        ids.add(rid)
        runs.append(Run(len(runs), rid, values, axes))
    return runs


def axis_names(study: Study) -> list[str]:
    """The axis columns of the result table, in study order (points, grid axes, sampled axes)."""
    names = []
    for p in study.points:
        for n in p:
            if n not in names:
                names.append(n)
    names += [a.name for a in study.axes if not a.sampled and a.name not in names]
    names += [a.name for a in study.axes if a.sampled and a.name not in names]
    return names


# ---------------------------------------------------------------------------- run ids


def real_hex(x: float) -> str:
    """The 16 lowercase hex digits of x's IEEE-754 binary64 bits, most significant first."""
    if not math.isfinite(x):
        raise ValueError(f"{x!r} cannot be part of a run id")
    return struct.pack(">d", float(x)).hex()


def _canonical_value(v):
    if isinstance(v, bool):
        return v
    if isinstance(v, int):
        return v
    return real_hex(v)


def run_document(
    case: str, values: dict, stop_time: float, step_size: float, guids: dict, couplings: dict | None = None
) -> str:
    """The canonical UTF-8 document a run id is the hash of (docs/studies.md, "Run ids").

    ``couplings``: {instance: {contract name: {"factor": hex, "name": ..., "offset": hex}}}, the
    renamings and conversions of a plant coupled through a mapping (contract.Coupling.canonical);
    an instance without any is left out, and so is the key when none has any.
    """
    doc = {
        "case": case,
        "fmus": dict(guids),
        "format": FORMAT,
        "step_size": real_hex(step_size),
        "stop_time": real_hex(stop_time),
        "values": {k: _canonical_value(v) for k, v in values.items()},
    }
    couplings = {k: v for k, v in (couplings or {}).items() if v}
    if couplings:
        doc["coupling"] = couplings
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def run_id(
    case: str, values: dict, stop_time: float, step_size: float, guids: dict, couplings: dict | None = None
) -> str:
    """The first 16 hex digits of the SHA-256 of the run's canonical document."""
    doc = run_document(case, values, stop_time, step_size, guids, couplings)
    return hashlib.sha256(doc.encode("utf-8")).hexdigest()[:16]


def describe(study: Study) -> dict:
    """What identifies the study's table beyond its runs (kept with the results, checked on resume)."""
    return {
        "format": FORMAT,
        "name": study.name,
        "case": study.case,
        "axes": axis_names(study),
        "stop_time": study.stop_time,
        "step_size": study.step_size,
        "settle_band": study.settle_band,
        "record": list(study.record),
    }


__all__ = [
    "Axis",
    "Run",
    "Study",
    "StudyError",
    "axis_names",
    "describe",
    "load_study",
    "plan",
    "run_document",
    "run_id",
    "study_from_cli",
    "study_from_dict",
    "unit_samples",
]
