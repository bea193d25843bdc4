"""The package's exceptions: one root, and input errors users can act on.

Expected negative outcomes of planning (no stance, IK failed, no path) are statuses,
never exceptions. Exceptions are for bad input and for bugs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


class EnvmanipError(Exception):
    """Root of every exception this package raises on purpose."""


_CONTROL = {c: f"\\x{c:02x}" for c in (*range(0x20), 0x7F)} | {ord("\n"): "\\n", ord("\r"): "\\r",
                                                                ord("\t"): "\\t"}
"""Control characters as escapes: a value quoted from a file cannot break a problem's line."""


def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters escaped (``\\n``, ``\\x1f``)."""
    return text.translate(_CONTROL)


@dataclass(frozen=True, slots=True)
class InputProblem:
    """One thing wrong with an input file.

    Rendered as ``FILE[:LINE]: [FIELD: ]what (expected ...)``, always on one line: control
    characters quoted from the file (a name holding a line break) are shown escaped.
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
        return one_line(text)


class InputError(EnvmanipError):
    """Bad input: one or more problems, each naming file, line, field and expectation.

    The CLI prints ``error: <problem>`` for each and exits with status 2.
    """

    def __init__(self, problems: InputProblem | list[InputProblem]):
        self.problems: tuple[InputProblem, ...] = (
            (problems,) if isinstance(problems, InputProblem) else tuple(problems)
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
        return cls(InputProblem(str(file), what, line, field, expected))
