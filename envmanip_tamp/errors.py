"""The package's exceptions: one root, and input errors users can act on.

Expected negative outcomes of planning (no stance, IK failed, no path) are statuses,
never exceptions. Exceptions are for bad input and for bugs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


class EnvmanipError(Exception):
    """Root of every exception this package raises on purpose."""


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing wrong with an input file.

    Rendered as ``FILE[:LINE]: [FIELD: ]what (expected ...)``.
    """

    file: str
    what: str
    line: int | None = None
    field: str | None = None
    expected: str | None = None

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        text = f"{where}: "
        if self.field:
            text += f"{self.field}: "
        text += self.what
        if self.expected:
            text += f" (expected {self.expected})"
        return text


class InputError(EnvmanipError):
    """Bad input: one or more problems, each naming file, line, field and expectation.

    The CLI prints ``error: <problem>`` for each and exits with status 2.
    """

    def __init__(self, problems: Problem | list[Problem]):
        self.problems: tuple[Problem, ...] = (
            (problems,) if isinstance(problems, Problem) else tuple(problems)
        )
        if not self.problems:
            raise ValueError("InputError needs at least one problem")
        super().__init__("\n".join(str(p) for p in self.problems))

    @classmethod
    def at(
        cls,
        file: str | Path,
        what: str,
        *,
        line: int | None = None,
        field: str | None = None,
        expected: str | None = None,
    ) -> InputError:
        """Build an error with a single problem."""
        return cls(Problem(str(file), what, line, field, expected))
