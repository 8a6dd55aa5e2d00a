"""The plant contract: what a roll model must offer to take WebPlant's place, and its checker.

docs/plant-contract.md is the reference for people who write roll models; this module is
the same contract as data (CONTRACT) and the check that ``webtension-cosim check-plant``
prints and that every run and study makes before it starts:

    report = check_plant("VendorRoll.fmu", mapping="vendor_roll.map.toml")
    print(report.text())            # per contract variable: found / mapped / missing, ...
    coupling = report.coupling      # None when report.problems is not empty

    coupling = couple("VendorRoll.fmu", "vendor_roll.map.toml")   # PlantError if it fails

A Coupling says, for each contract variable the plant offers, which of the model's
variables it is and the linear conversion of its value to the contract's SI unit
(``SI = factor * value + offset``, FMI 2.0's <BaseUnit> rule).  The master applies it to
the connections, the recorded outputs and the start values (master.System ``aliases``);
the rest of the package sees the plant through ``Coupling.view``: contract names, SI units.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, replace
from pathlib import Path

from .fmuinfo import ModelInfo, read_model_info
from .mapping import Mapping, MappingError, load_mapping
from .spec import StudyError, real_hex
from .units import Unit, describe_dims, table


@dataclass(frozen=True)
class Term:
    """One contract variable: its name, role, unit (a units.toml name) and meaning."""

    name: str
    kind: str  # "output", "input" or "parameter" (of the plant)
    required: bool
    unit: str
    meaning: str
    if_missing: str = ""  # what the package does without it (optional variables)


CONTRACT = (
    Term("tension", "output", True, "N", "web tension as the load cell reads it; >= 0, a slack web reads 0"),
    Term("omega_u", "output", True, "rad/s", "unwind roll speed; > 0 pays web out"),
    Term("omega_r", "output", True, "rad/s", "rewind roll speed; > 0 winds web on"),
    Term("theta_u", "output", True, "rad", "unwind roll angle, 0 at the start, counting with omega_u"),
    Term("theta_r", "output", True, "rad", "rewind roll angle, 0 at the start, counting with omega_r"),
    Term("u_u", "input", True, "V", "unwind drive voltage; > 0 brakes the unwind roll (more tension)"),
    Term("u_r", "input", True, "V", "rewind drive voltage; > 0 drives the rewind roll forward"),
    Term("v_u", "output", False, "m/s", "unwind surface speed R_u omega_u", "not recorded"),
    Term("v_r", "output", False, "m/s", "rewind surface speed R_r omega_r", "not recorded (no speed-tracking plot)"),
    Term("R_u", "output", False, "m", "unwind roll radius", "not recorded"),
    Term("R_r", "output", False, "m", "rewind roll radius", "not recorded"),
    Term(
        "tension_0",
        "parameter",
        False,
        "N",
        "initial web tension, rolls at rest",
        "the run starts from the model's own initial tension",
    ),
    Term(
        "R_u0",
        "parameter",
        False,
        "m",
        "initial unwind radius",
        "the initial tension is computed with the controller's R_u0",
    ),
    Term(
        "C_su",
        "parameter",
        False,
        "N.m",
        "unwind static friction",
        "the initial tension is computed with the controller's C_hat as the static friction",
    ),
    Term(
        "C_u",
        "parameter",
        False,
        "N.m",
        "unwind Coulomb friction (the cases' C_hat = C)",
        "the cases' C_hat = C is the controller's own default C_hat",
    ),
    Term(
        "b_u",
        "parameter",
        False,
        "N.m.s/rad",
        "unwind bearing friction (the cases' b_hat = b)",
        "the cases' b_hat = b is the controller's own default b_hat",
    ),
)
TERMS = {t.name: t for t in CONTRACT}
#: The plant outputs the controller reads (scenarios.PLANT_CONTROLLER): they must not feed through.
CONNECTED = ("tension", "omega_u", "omega_r", "theta_u", "theta_r")
INPUTS = ("u_u", "u_r")
_CAUSALITY = {
    "output": ("continuous", "discrete"),
    "input": ("continuous", "discrete"),
    "parameter": ("fixed", "tunable"),
}


class PlantError(StudyError):
    """A plant that does not meet the contract: every problem, each naming the variable."""


@dataclass(frozen=True)
class Alias:
    """The model's variable behind a contract name, and its value in SI: factor * value + offset."""

    name: str
    factor: float = 1.0
    offset: float = 0.0
    unit: str = field(default="", compare=False)  # where the conversion comes from, for people

    @property
    def converts(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0


@dataclass(frozen=True)
class Coupling:
    """How the master couples a plant: contract name -> Alias, for each contract variable it offers."""

    aliases: dict = field(default_factory=dict)
    no_feedthrough: bool = False  # --assume-no-feedthrough: the plant's outputs taken as free of its inputs

    def nontrivial(self) -> dict:
        """The aliases that rename or convert (the others are the model's variable as it is)."""
        return {c: a for c, a in self.aliases.items() if a.name != c or a.converts}

    def master_aliases(self) -> dict:
        """{contract name: (model's name, factor, offset)} for master.System(aliases={"plant": ...})."""
        return {c: (a.name, a.factor, a.offset) for c, a in self.nontrivial().items()}

    def system_options(self) -> dict:
        """The keyword arguments of master.System that couple the instance "plant" this way."""
        return {
            "aliases": {"plant": self.master_aliases()},
            "no_feedthrough": ("plant",) if self.no_feedthrough else (),
        }

    def canonical(self) -> dict:
        """The plant's entry of a run document's ``coupling`` (docs/studies.md, "Run ids")."""
        return {
            c: {"factor": real_hex(a.factor), "name": a.name, "offset": real_hex(a.offset)}
            for c, a in self.nontrivial().items()
        }

    def key(self) -> tuple:
        return (tuple(sorted(self.master_aliases().items())), self.no_feedthrough)

    def view(self, info: ModelInfo) -> ModelInfo:
        """``info`` as the package sees the plant: contract names with SI units and values."""
        aliases = self.nontrivial()
        if not aliases:
            return info
        variables = {n: v for n, v in info.variables.items() if n not in {a.name for a in aliases.values()}}
        for contract, a in aliases.items():
            v = info.variables[a.name]
            lo, hi = (_si(v.min, a), _si(v.max, a)) if a.factor > 0 else (_si(v.max, a), _si(v.min, a))
            variables[contract] = replace(
                v, name=contract, unit=TERMS[contract].unit, start=_si(v.start, a), min=lo, max=hi, display_unit=None
            )
        renamed = {a.name: c for c, a in aliases.items() if a.name != c}
        fields = {f: getattr(info, f) for f in ModelInfo.__dataclass_fields__}
        return PlantView(**fields | {"variables": variables}, renamed=renamed, coupled=frozenset(aliases))


def _si(x, a: Alias):
    return None if x is None else x * a.factor + a.offset


@dataclass(frozen=True)
class PlantView(ModelInfo):
    """A plant's ModelInfo through its Coupling: contract variables by contract name, in SI."""

    renamed: dict = field(default_factory=dict)  # the model's name -> contract name
    coupled: frozenset = frozenset()  # the contract names whose values the master converts or renames

    def declared_unit(self, name: str) -> Unit | None:
        if name in self.coupled:
            return table()[TERMS[name].unit]
        return super().declared_unit(name)


# ------------------------------------------------------------------------------ the check


@dataclass
class Row:
    """One line of the report: a contract variable and what the model offers for it."""

    term: Term
    status: str  # found, mapped, missing, unusable
    name: str | None = None
    causality: str = ""
    variability: str = ""
    unit: str = ""
    conversion: str = ""
    depends: str = ""


@dataclass
class Report:
    fmu: str
    info: ModelInfo | None = None
    rows: list = field(default_factory=list)
    problems: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    hints: list = field(default_factory=list)
    trial: list = field(default_factory=list)  # lines of the trial (trial.py), if it ran
    coupling: Coupling | None = None

    @property
    def ok(self) -> bool:
        return not self.problems

    def text(self) -> str:
        """The report as check-plant prints it."""
        out = []
        if self.info is not None:
            i = self.info
            tool = f", made by {i.generation_tool}" if i.generation_tool else ""
            out.append(f"{self.fmu}: {i.model_name}, FMI {i.fmi_version} Co-Simulation, guid {i.guid}{tool}")
            out.append("")
            out.append(_table(self.rows))
        if self.trial:
            out.append("")
            out.append("trial: " + self.trial[0])
            out.extend(self.trial[1:])
        for title, items in (("problems", self.problems), ("warnings", self.warnings), ("notes", self.notes)):
            if items:
                out.append("")
                out.append(f"{title} ({len(items)}):")
                out.extend(_wrap(x) for x in items)
        if self.hints and self.problems:
            out.append("")
            out.append("how to fix:")
            out.extend(_wrap(x) for x in self.hints)
        out.append("")
        if self.problems:
            out.append(
                f"{self.fmu} does not meet the plant contract: {len(self.problems)} problem(s); a run is refused"
            )
        else:
            out.append(f"{self.fmu} meets the plant contract (docs/plant-contract.md)")
        return "\n".join(out)

    def summary(self) -> str:
        """What a run prints before it starts with a plant other than WebPlant ("" if nothing to say)."""
        conv = self.coupling.nontrivial() if self.coupling else {}
        if not (conv or self.warnings or self.notes):
            return ""
        lines = [f"plant {self.fmu}: meets the plant contract (webtension-cosim check-plant for the details)"]
        if conv:
            pairs = [f"{c} = {a.name}" + (f" [{a.unit}]" if a.converts else "") for c, a in conv.items()]
            lines.append(_wrap("coupled as: " + ", ".join(pairs)))
        lines += [_wrap(f"warning: {w}") for w in self.warnings] + [_wrap(f"note: {n}") for n in self.notes]
        return "\n".join(lines)


def _wrap(text: str) -> str:
    import textwrap

    return textwrap.fill(text, width=100, initial_indent="  ", subsequent_indent="    ", break_on_hyphens=False)


def _table(rows) -> str:
    head = ("contract", "model's variable", "status", "causality", "variability", "unit", "to ours", "depends on")
    lines = []
    cells = []
    for group, wanted in (("required", True), ("optional", False)):
        cells.append((group,))
        for r in rows:
            if r.term.required == wanted:
                cells.append(
                    (
                        f"  {r.term.name}",
                        r.name or "-",
                        r.status,
                        r.causality,
                        r.variability,
                        r.unit,
                        r.conversion,
                        r.depends,
                    )
                )
    widths = [max(len(head[i]), *(len(c[i]) for c in cells if len(c) > 1)) for i in range(len(head))]
    lines.append("  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip())
    for c in cells:
        lines.append(c[0] if len(c) == 1 else "  ".join(x.ljust(w) for x, w in zip(c, widths)).rstrip())
    return "\n".join(lines)


def _base_unit_xml(name: str) -> str:
    """The <Unit> element that defines units.toml's ``name`` in a model description."""
    u = table()[name]
    attrs = " ".join(f'{b}="{e}"' for b, e in zip(("kg", "m", "s", "A", "K", "mol", "cd", "rad"), u.dims) if e)
    factor = f' factor="{u.factor!r}"' if u.factor != 1.0 else ""
    return f'<Unit name="{name}"><BaseUnit {attrs}{factor}/></Unit>'


class _Checker:
    def __init__(self, report: Report, info: ModelInfo, mapping: Mapping | None, assume_no_feedthrough: bool):
        self.r = report
        self.info = info
        self.mapping = mapping
        self.assume = assume_no_feedthrough
        self.no_unit = []
        self.loop = []

    def problem(self, text):
        self.r.problems.append(text)

    def term(self, t: Term) -> Alias | None:
        info, entry = self.info, self.mapping.get(t.name) if self.mapping else None
        row = Row(t, "mapped" if entry else "found")
        self.r.rows.append(row)
        name = entry.name if entry else t.name
        if name not in info.variables:
            row.status = "missing"
            close = difflib.get_close_matches(name, list(info.variables), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            if entry:
                row.name = f"{name}?"
                self.problem(
                    f"{t.name}: the mapping names {name!r}, but {info.model_name} has no variable {name!r}{hint}"
                )
            elif t.required:
                among = self.candidates(t)
                self.problem(
                    f"{t.name}: missing: {info.model_name} has no variable {t.name!r}{hint} (a Real {t.kind} in "
                    f"{t.unit}: {t.meaning}). If it has one under another name"
                    + (f" (its {t.kind}s in a unit of this kind: {among})" if among else "")
                    + f', map it: {t.name} = "<its name>" in the [variables] of a mapping file (--map)'
                )
            else:
                self.r.notes.append(f"{t.name}: not in the model: {t.if_missing}")
            return None
        v = info.variables[name]
        row.name, row.causality, row.variability = name, v.causality, v.variability
        row.unit = v.unit or "-"
        label = t.name if name == t.name else f"{t.name} ({name})"
        bad = []
        if v.type != "Real":
            bad.append(f"is {v.type}, expected Real")
        if v.causality != t.kind or v.variability not in _CAUSALITY[t.kind]:
            bad.append(
                f"is a {v.variability} {v.causality}, expected {' or '.join(_CAUSALITY[t.kind])} {t.kind} ({t.meaning})"
            )
        if bad:
            row.status = "unusable"
            if t.required or entry:
                for b in bad:
                    self.problem(f"{label}: {b}")
            else:
                self.r.warnings.append(
                    f"{label} {' and '.join(bad)}: not used as the contract's {t.name}; {t.if_missing}"
                )
            return None
        conv = self.conversion(t, v, entry, label, row)
        if conv is None:
            return None
        alias = Alias(name, *conv, unit=row.unit if v.unit else (entry.unit or "factor/offset" if entry else ""))
        if t.name in CONNECTED:
            row.depends = self.dependencies(t, name, label)
        elif t.kind == "output":
            row.depends = "(not connected)"
        return alias

    def candidates(self, t: Term) -> str:
        """The model's variables that could be ``t`` by causality and unit ("" if none or too many)."""
        dims = table()[t.unit].dims
        mapped = {e.name for e in self.mapping.entries.values()} if self.mapping else set()
        found = []
        for n, v in self.info.variables.items():
            if v.causality != t.kind or v.type != "Real" or n in mapped or n in TERMS:
                continue
            u = self.info.units.get(v.unit) or table().get(v.unit)
            if u is not None and u.dims == dims:
                found.append(f"{n} [{v.unit}]")
        return ", ".join(found) if 0 < len(found) <= 6 else ""

    def conversion(self, t: Term, v, entry, label, row) -> tuple[float, float] | None:
        """(factor, offset) of the model's value to SI, None (with a problem noted) if there is none."""
        ours = table()[t.unit]
        declared = v.unit
        given = entry.unit if entry else None
        conv = entry.conversion if entry else None
        if declared is not None and declared in self.info.units:
            if (given is not None and given != declared) or conv is not None:
                self.problem(
                    f"{label}: the model declares unit {declared!r}; the mapping's "
                    f"{'unit' if given else 'factor/offset'} is for a variable that declares no unit: remove it"
                )
                return None
            u, source = self.info.units[declared], f"{declared!r} (<UnitDefinitions>)"
        elif declared is not None:
            if conv is not None:
                u, source = Unit("mapping", conv[0], ours.dims, conv[1]), "factor/offset of the mapping"
            elif given == declared:
                u, source = table()[given], f"{given!r} (units.toml, named by the mapping)"
            else:
                define = f" ({_base_unit_xml(declared)})" if declared in table() else ""
                say = f'{t.name} = {{ name = "{v.name}", unit = "{declared if declared in table() else "<unit>"}" }}'
                self.problem(
                    f"{label}: unit {declared!r} is not defined in the model description (no <Unit "
                    f'name="{declared}"> in <UnitDefinitions>): define it there{define}, or say what it is '
                    f"in the mapping: {say}"
                )
                return None
        elif conv is not None:
            u, source = Unit("mapping", conv[0], ours.dims, conv[1]), "factor/offset of the mapping"
        elif given is not None:
            u, source = table()[given], f"{given!r} (units.toml, named by the mapping)"
        else:
            self.no_unit.append(f"{t.name} [{t.unit}]")
            row.conversion = f"taken as {t.unit}"
            return (1.0, 0.0)
        if u.dims != ours.dims:
            self.problem(
                f"{label}: unit {source} is {describe_dims(u.dims)}, expected {t.unit} ({describe_dims(ours.dims)}): "
                f"not the same quantity ({t.meaning})"
            )
            return None
        if u.factor == 1.0 and u.offset == 0.0:
            row.conversion = f"= {t.unit}"
        else:
            off = f" + {u.offset!r}" if u.offset else ""
            row.conversion = f"x {u.factor!r}{off} = {t.unit}"
        return (u.factor, u.offset)

    def dependencies(self, t: Term, name: str, label: str) -> str:
        deps = self.info.output_dependencies
        inputs = [n for n, v in self.info.variables.items() if v.causality == "input"]
        if name not in deps:
            self.r.warnings.append(
                f"{label}: not listed in <ModelStructure><Outputs> (FMI 2.0 lists every output there); "
                "taken as depending on no input"
            )
            return "? (not listed)"
        declared = deps[name]
        if declared is None:
            on, how = inputs, "no dependencies attribute, FMI 2.0's default"
        else:
            on, how = [d for d in declared if d in inputs], "declared"
        if not on:
            return "nothing"
        text = f"{' '.join(on)} ({'FMI 2.0 default' if declared is None else 'declared'})"
        if self.assume:
            if declared is not None:
                self.r.warnings.append(
                    f"{label}: declares a direct dependency on {', '.join(on)}; --assume-no-feedthrough overrides "
                    "it, so its value at a communication point is read before that point's inputs are set"
                )
            return "none (assumed)"
        self.loop.append(t.name)
        self.problem(f"{label}: depends directly on {', '.join(on)} ({how}): an algebraic loop with the controller")
        return text

    def finish(self, aliases: dict):
        r, info = self.r, self.info
        if self.no_unit:
            r.warnings.append(
                "declare no unit, taken as the contract's: " + ", ".join(self.no_unit) + "; if one is in another "
                'unit, say so in a mapping file (e.g. omega_u = { name = "omega_u", unit = "rpm" })'
            )
        if self.loop:
            r.hints.append(
                "the controller's outputs depend directly on its inputs, so a plant output that depends directly "
                "on u_u or u_r closes an algebraic loop, which the master refuses. "
                "If the outputs depend on the model's state only (it integrates in doStep and its outputs "
                'return the state), declare that: dependencies="" on their <Unknown> in <ModelStructure><Outputs> '
                "(pythonfmu: see examples/third_party_plants/vendor_roll.py); or run with --assume-no-feedthrough"
            )
        if self.assume:
            said = [c for c in CONNECTED if c in aliases]
            r.notes.append(
                "--assume-no-feedthrough: " + ", ".join(said) + " are taken as depending on no input of the model"
            )
        connected = {aliases[c].name for c in INPUTS if c in aliases}
        for n, v in info.variables.items():
            if v.causality == "input" and n not in connected:
                r.notes.append(f"input {n} is not connected: it keeps its start value (a study may set it: plant.{n})")
        if self.mapping:
            for c, e in self.mapping.entries.items():
                if c in info.variables and e.name != c:
                    r.notes.append(f"the model's own {c!r} is hidden: through the mapping, plant.{c} is {e.name}")
        if info.needs_execution_tool:
            r.notes.append("needsExecutionTool: the model needs a tool in the host process (pythonfmu: Python)")
        if not info.can_vary_step:
            r.notes.append(
                "canHandleVariableCommunicationStepSize is false: use one step size (a stop time on its grid)"
            )


def _binary_problem(fmu: Path, info: ModelInfo) -> str | None:
    import zipfile

    from fmpy import platform, sharedLibraryExtension

    want = f"binaries/{platform}/{info.model_identifier}{sharedLibraryExtension}"
    with zipfile.ZipFile(fmu) as zf:
        if want not in zf.namelist():
            return f"the FMU has no binary for this platform ({want}): it cannot run here"
    return None


def check_plant(fmu, mapping=None, assume_no_feedthrough: bool = False, contract_check: bool = True) -> Report:
    """The contract check of the plant FMU ``fmu`` (a path), with an optional mapping (path or Mapping).

    Reads the model description only.  Never raises for what the model gets wrong: every
    problem is in ``report.problems``; ``report.coupling`` is set when there are none.
    """
    import zipfile

    fmu = Path(fmu)
    report = Report(str(fmu))
    if not fmu.is_file():
        raise FileNotFoundError(f"{fmu}: no such file")
    if isinstance(mapping, str | Path):
        try:
            mapping = load_mapping(mapping, list(TERMS))
        except MappingError as e:
            report.problems.extend(e.problems)
            mapping = None
    try:
        info = read_model_info(fmu)
    except (zipfile.BadZipFile, KeyError, ValueError) as e:
        report.problems.append(f"{fmu}: not an FMI 2.0 Co-Simulation FMU ({e})")
        return report
    if info.fmi_version != "2.0":
        report.problems.append(f"fmiVersion {info.fmi_version!r}: the master couples FMI 2.0 FMUs")
    report.info = info
    binary = _binary_problem(fmu, info)
    if binary:
        report.problems.append(binary)
    checker = _Checker(report, info, mapping, assume_no_feedthrough)
    aliases = {}
    for t in CONTRACT:
        a = checker.term(t)
        if a is not None:
            aliases[t.name] = a
    checker.finish(aliases)
    if not report.problems:
        report.coupling = Coupling(aliases, no_feedthrough=assume_no_feedthrough)
    return report


def couple(fmu, mapping=None, assume_no_feedthrough: bool = False) -> tuple[Coupling, Report]:
    """(Coupling, Report) of the plant ``fmu``; PlantError with every problem if it does not meet the contract."""
    report = check_plant(fmu, mapping, assume_no_feedthrough)
    if report.problems:
        hint = "; ".join(report.hints)
        raise PlantError(
            [f"plant {fmu}: {p}" for p in report.problems] + ([f"plant {fmu}: how to fix: {hint}"] if hint else [])
        )
    return report.coupling, report


def plant_view(fmu, coupling: Coupling | None) -> ModelInfo:
    """The plant's ModelInfo as the package sees it (through ``coupling``, if any)."""
    info = read_model_info(fmu)
    return coupling.view(info) if coupling is not None else info


__all__ = ["CONTRACT", "Alias", "Coupling", "PlantError", "Report", "Term", "check_plant", "couple", "plant_view"]
