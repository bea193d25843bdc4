"""Reading YAML input files with line numbers, and validating their fields.

`load_yaml` keeps the line of every mapping key and sequence item, so that a
problem with a field can be reported as ``FILE:LINE: field: what (expected ...)``.
`FieldReader` validates one mapping, collecting every problem it finds instead of
stopping at the first, so that a user sees all mistakes of a file at once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import yaml

from envmanip_tamp.errors import InputError, InputProblem

NAME_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


def is_finite_number(value: Any) -> bool:
    """Whether ``value`` is an int or float (not a bool) that is a finite float: NaN, the
    infinities and integers too large for a float (``10**400``) are not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


class LinedDict(dict):
    """A mapping read from YAML that remembers the 1-based line of each key."""

    line: int | None = None
    key_lines: dict[str, int]


class LinedList(list):
    """A sequence read from YAML that remembers the 1-based line of each item."""

    line: int | None = None
    item_lines: list[int]


class _LineLoader(yaml.SafeLoader):
    """A safe loader whose mappings and sequences carry line numbers."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> LinedDict:
    loader.flatten_mapping(node)
    result = LinedDict()
    result.line = node.start_mark.line + 1
    result.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if not isinstance(key, (str, int, float, bool)) or key is None:
            raise yaml.constructor.ConstructorError(
                None, None, "mapping keys must be plain scalars", key_node.start_mark
            )
        if key in result:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        result[key] = loader.construct_object(value_node, deep=True)
        result.key_lines[str(key)] = key_node.start_mark.line + 1
    return result


def _construct_sequence(loader: _LineLoader, node: yaml.SequenceNode) -> LinedList:
    result = LinedList(loader.construct_object(child, deep=True) for child in node.value)
    result.line = node.start_mark.line + 1
    result.item_lines = [child.start_mark.line + 1 for child in node.value]
    return result


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def load_yaml(path: Path) -> Any:
    """Parse a YAML file; syntax errors become an `InputError` with the line."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError.at(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(path, f"cannot read file: {exc}") from None
    try:
        return yaml.load(text, Loader=_LineLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "invalid YAML"
        raise InputError.at(path, f"YAML syntax error: {what}", line=line) from None
    except yaml.reader.ReaderError as exc:  # a control character: its message spans lines
        line = text.count("\n", 0, exc.position) + 1
        char = chr(exc.character) if isinstance(exc.character, int) else exc.character
        raise InputError.at(path, f"YAML syntax error: character {char!r} is not allowed", line=line,
                            expected="printable text") from None
    except yaml.YAMLError as exc:
        raise InputError.at(path, f"YAML syntax error: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise InputError.at(path, "YAML nested too deeply to read",
                            expected="a scene of mappings and lists a few levels deep") from None


def describe(value: Any) -> str:
    """A short description of a value found in a file, for error messages."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class FieldReader:
    """Validates the fields of one YAML mapping, collecting problems.

    Each accessor returns the converted value, or ``None`` after recording a
    problem; the caller calls `raise_if_problems` (or lets its owner do so)
    once everything was read.

    Args:
        file: the file the mapping came from (for messages).
        data: the mapping.
        prefix: the field path of the mapping itself, e.g. ``movable[2] (red_chair_2)``.
        problems: a shared list that collects problems (a new one if omitted).
    """

    def __init__(
        self,
        file: Path,
        data: Any,
        prefix: str = "",
        problems: list[InputProblem] | None = None,
        line: int | None = None,
    ):
        self.file = file
        self.prefix = prefix
        self.problems = problems if problems is not None else []
        self._missing: set[str] = set()
        if isinstance(data, dict):
            self.data = data
            self.line = getattr(data, "line", None) or line
        else:
            self.line = line
            self.add(None, f"must be a mapping, found {describe(data)}", "a mapping of fields")
            self.data = {}

    # --- bookkeeping -----------------------------------------------------------
    def field_name(self, key: str | None) -> str | None:
        if key is None:
            return self.prefix or None
        return f"{self.prefix}.{key}" if self.prefix else key

    def line_of(self, key: str | None) -> int | None:
        """The line of field ``key``; a dotted key (``robot.start``) looks inside
        nested mappings."""
        if key is None:
            return self.line
        data, line = self.data, self.line
        for part in key.split("."):
            lines = getattr(data, "key_lines", {})
            if not isinstance(data, dict) or part not in lines:
                break
            line = lines[part]
            data = data[part]
        return line

    def missing(self, key: str, expected: str) -> None:
        """Record that required field ``key`` is absent (once per key)."""
        if key not in self._missing:
            self._missing.add(key)
            self.add(None, f"missing field '{key}'", expected)

    def add(self, key: str | None, what: str, expected: str | None = None) -> None:
        """Record a problem with field ``key`` (or with the mapping itself)."""
        self.problems.append(
            InputProblem(str(self.file), what, self.line_of(key), self.field_name(key), expected)
        )

    def raise_if_problems(self) -> None:
        if self.problems:
            raise InputError(self.problems)

    def child(self, key: str, data: Any, index: int | None = None) -> FieldReader:
        """A reader for a nested mapping sharing this reader's problem list."""
        name = key if index is None else f"{key}[{index}]"
        prefix = f"{self.prefix}.{name}" if self.prefix else name
        line = self.line_of(key)
        seq = self.data.get(key)
        if index is not None and isinstance(seq, LinedList) and index < len(seq.item_lines):
            line = seq.item_lines[index]
        return FieldReader(self.file, data, prefix, self.problems, line)

    def check_keys(self, required: Iterable[str], optional: Iterable[str] = ()) -> bool:
        """Report missing required keys and unknown keys; True if all is well."""
        required = list(required)
        known = required + [k for k in optional if k not in required]
        ok = True
        for key in required:
            if key not in self.data:
                self.missing(key, f"fields {', '.join(required)}")
                ok = False
        for key in self.data:
            if str(key) not in known:
                self.add(str(key), "unknown field", f"one of {', '.join(sorted(known))}")
                ok = False
        return ok

    def has(self, key: str) -> bool:
        return key in self.data

    # --- typed accessors -------------------------------------------------------
    def number(
        self,
        key: str,
        *,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
        required: bool = True,
    ) -> float | None:
        """A finite real number, optionally > 0 or >= ``minimum``."""
        if key not in self.data:
            if default is None and required:
                self.missing(key, "a number")
            return default
        value = self.data[key]
        return self._check_number(key, value, minimum=minimum, positive=positive)

    def _check_number(
        self, key: str, value: Any, *, minimum: float | None = None, positive: bool = False
    ) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(key, f"not a number: {describe(value)}", "a finite number")
            return None
        if not is_finite_number(value):
            self.add(key, f"non-finite number {describe(value)}", "a finite number")
            return None
        value = float(value)
        if positive and value <= 0.0:
            self.add(key, f"must be positive, found {value:g}", "a number > 0")
            return None
        if minimum is not None and value < minimum:
            self.add(key, f"must be at least {minimum:g}, found {value:g}", f"a number >= {minimum:g}")
            return None
        return value

    def vector(
        self,
        key: str,
        lengths: Sequence[int],
        *,
        required: bool = True,
        positive: bool = False,
        what: str | None = None,
    ) -> tuple[float, ...] | None:
        """A list of finite numbers whose length is one of ``lengths``."""
        expected = what or " or ".join(f"a list of {n} numbers" for n in lengths)
        if key not in self.data:
            if required:
                self.missing(key, expected)
            return None
        value = self.data[key]
        if not isinstance(value, list):
            self.add(key, f"not a list: {describe(value)}", expected)
            return None
        if len(value) not in lengths:
            self.add(key, f"wrong length {len(value)}", expected)
            return None
        out = []
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                self.add(key, f"not a number: {describe(item)}", expected)
                return None
            if not is_finite_number(item):
                self.add(key, f"non-finite number {describe(item)}", "finite numbers")
                return None
            if positive and item <= 0:
                self.add(key, f"must be positive, found {item}", "numbers > 0")
                return None
            out.append(float(item))
        return tuple(out)

    def string(
        self,
        key: str,
        *,
        required: bool = True,
        default: str | None = None,
        choices: Sequence[str] | None = None,
        pattern: re.Pattern[str] | None = None,
    ) -> str | None:
        """A string, optionally one of ``choices`` or matching ``pattern``."""
        if key not in self.data:
            if required and default is None:
                expected = f"one of {', '.join(choices)}" if choices else "a string"
                self.missing(key, expected)
            return default
        value = self.data[key]
        if not isinstance(value, str):
            self.add(key, f"not a string: {describe(value)}", "a string")
            return None
        if choices is not None and value not in choices:
            self.add(key, f"unknown value '{value}'", f"one of {', '.join(choices)}")
            return None
        if pattern is not None and not pattern.match(value):
            kind = "name" if pattern is NAME_PATTERN else "value"
            self.add(key, f"invalid {kind} '{value}'", f"a {kind} matching {pattern.pattern}")
            return None
        return value

    def sequence(self, key: str, *, required: bool = True) -> list | None:
        """A YAML list (possibly empty)."""
        if key not in self.data:
            if required:
                self.missing(key, "a list")
            return None
        value = self.data[key]
        if value is None:
            return []
        if not isinstance(value, list):
            self.add(key, f"not a list: {describe(value)}", "a list")
            return None
        return value

    def mapping(self, key: str, *, required: bool = True) -> dict | None:
        if key not in self.data:
            if required:
                self.missing(key, "a mapping")
            return None
        value = self.data[key]
        if not isinstance(value, dict):
            self.add(key, f"not a mapping: {describe(value)}", "a mapping")
            return None
        return value

    def validate(self, key: str, check: Callable[[Any], str | None], expected: str) -> None:
        """Run ``check(value)``; a returned message is recorded as a problem."""
        if key in self.data:
            message = check(self.data[key])
            if message:
                self.add(key, message, expected)


def resolve_inside(
    base: Path, relative: str, allowed_roots: Sequence[Path]
) -> Path | None:
    """Resolve ``relative`` against ``base``; None if it escapes every allowed root."""
    candidate = Path(relative)
    if candidate.is_absolute():
        return None
    resolved = (base / candidate).resolve()
    for root in allowed_roots:
        try:
            resolved.relative_to(root.resolve())
            return resolved
        except ValueError:
            continue
    return None
