"""The package's exceptions (the core module raises them with its own messages)."""

from __future__ import annotations


class StudyError(ValueError):
    """A study that cannot run: every problem found, each naming the axis and the value."""

    def __init__(self, problems: str | list[str]):
        self.problems: list[str] = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


class PlantError(StudyError):
    """A plant that does not meet the plant contract: every problem, each naming the variable."""


class UnitError(ValueError):
    """A value whose unit is unknown or does not fit the variable's."""


class MasterError(RuntimeError):
    """An FMI call failed (with the FMU's own message) or the system is ill-formed."""


class ResumeError(RuntimeError):
    """A result table that belongs to another study (or another version of its FMUs)."""
