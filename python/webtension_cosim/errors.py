"""The package's exceptions (the core module raises them with its own messages)."""

from __future__ import annotations

from collections.abc import Iterable


class StudyError(ValueError):
    """A study that cannot run: every problem found, each naming the axis and the value.

    The core checks a whole study before its first run (docs/studies.md, "Checks before any
    run") and raises this with every problem it found, not only the first; the message is
    the problems, one per line.

    Parameters
    ----------
    problems : str or iterable of str
        One problem, or every problem found.

    Attributes
    ----------
    problems : list of str
        The problems, each naming the axis (or ``set``, ``point``) and the value as given.

    Examples
    --------
    >>> e = StudyError(["axis plant.x: no such variable", "set: a bad value"])
    >>> e.problems
    ['axis plant.x: no such variable', 'set: a bad value']
    >>> print(e)
    axis plant.x: no such variable
    set: a bad value
    """

    def __init__(self, problems: str | Iterable[str]) -> None:
        self.problems: list[str] = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


class PlantError(StudyError):
    """A plant that does not meet the plant contract: every problem, each naming the variable.

    The contract is docs/plant-contract.md; the check is the core's, made before any run. A
    StudyError, so that one ``except StudyError`` catches every refusal of a study.

    Parameters
    ----------
    problems : str or iterable of str
        One problem, or every problem found.

    Attributes
    ----------
    problems : list of str
        The problems, each naming the contract variable.
    """


class UnitError(ValueError):
    """A value whose unit is unknown or does not fit the variable's.

    The message names the value and, for a unit of another dimension, the units that fit
    (docs/studies.md, "Values and units").
    """


class MasterError(RuntimeError):
    """An FMI call failed (with the FMU's own message) or the system is ill-formed.

    Raised by both engines: the FMPy engine (:class:`~webtension_cosim.master.System`) and
    the core's own (``engine="native"``).
    """


class ResumeError(RuntimeError):
    """A result table that belongs to another study (or another version of its FMUs)."""
