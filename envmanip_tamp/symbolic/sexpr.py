"""The syntax layer: PDDL text -> S-expressions with line numbers -> the sections of a file.

It knows parentheses, symbols, strings, comments, the ``(define (domain NAME) ...)`` frame, the
section keywords and ``(:include "file.pddl")``; what the sections mean is
:mod:`envmanip_tamp.symbolic.parser`'s business.

- A comment runs from ``;`` to the end of the line.
- A string is ``"..."`` on one line (used by ``(:include "file.pddl")``); it keeps its case.
- Every other token is a symbol and is lower-cased: PDDL names are case-insensitive.
- Each :class:`Symbol` and :class:`SList` carries the 1-based line where it starts.

Errors are :class:`~envmanip_tamp.errors.InputError` rendered ``FILE:LINE: what (expected ...)``:
an unclosed ``(`` is reported at the line of that ``(``, a stray ``)`` at its own line. A
section keyword opening a list inside a section, as in ``(:action a ... (and ... (:action b``,
means a missing ``)``: it is reported at the line of the innermost ``(`` that swallowed it.

Includes (our extension): ``(:include "other.pddl")`` names a file in the same folder as the
including file (a bare file name, not absolute, no directory part). Cycles are errors; a file
reached twice is read once. :func:`load_domain_files` returns the files included first.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError

__all__ = ["SECTIONS", "DomainFile", "SExpr", "SList", "Symbol", "load_domain_files",
           "read_sexprs", "show"]

SECTIONS = (":action", ":constants", ":derived", ":functions", ":include", ":predicates",
            ":requirements", ":sampler", ":test", ":types")
NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")  # a PDDL name, once lower-cased
MAX_DEPTH = 100
"""Deepest nesting of parentheses read (the shipped domain needs 8): deeper text is an
input error, never a recursion too deep for the parser."""


@dataclass(frozen=True, slots=True)
class Symbol:
    """An atom of the text: a name, variable, keyword, number or (if ``quoted``) a string."""

    text: str
    line: int
    quoted: bool = False

    def __str__(self) -> str:
        return f'"{self.text}"' if self.quoted else self.text


@dataclass(frozen=True, slots=True)
class SList:
    """A parenthesised list; ``line`` is the line of its ``(``."""

    items: tuple[SExpr, ...]
    line: int

    @property
    def head(self) -> str | None:
        """The first item's text if it is an unquoted symbol, else ``None``."""
        if self.items and isinstance(self.items[0], Symbol) and not self.items[0].quoted:
            return self.items[0].text
        return None

    def __str__(self) -> str:
        return "(" + " ".join(str(i) for i in self.items) + ")"


SExpr = Symbol | SList

_TOKEN = re.compile(
    r"(?P<space>[ \t\r\f\v]+)|(?P<newline>\n)|(?P<comment>;[^\n]*)"
    r"|(?P<open>\()|(?P<close>\))|(?P<string>\"[^\"\n]*\")|(?P<symbol>[^\s()\";]+)|(?P<bad>.)"
)


def read_sexprs(text: str, file: str | Path) -> tuple[SExpr, ...]:
    """Read every top-level S-expression of ``text``; ``file`` is only used in messages."""
    stack: list[tuple[int, list[SExpr]]] = []  # (line of '(', items so far)
    top: list[SExpr] = []
    line = 1
    for match in _TOKEN.finditer(text):
        kind, value = match.lastgroup, match.group()
        if kind == "newline":
            line += 1
            continue
        if kind in ("space", "comment"):
            continue
        if kind == "open":
            if len(stack) >= MAX_DEPTH:
                raise InputError.at(file, f"parentheses nested more than {MAX_DEPTH} deep", line=line,
                                    expected=f"at most {MAX_DEPTH} levels of '('")
            stack.append((line, []))
            continue
        if kind == "close":
            if not stack:
                raise InputError.at(file, "unexpected ')' with no matching '('", line=line,
                                    expected="'(' before it, or one ')' fewer")
            start, items = stack.pop()
            node: SExpr = SList(tuple(items), start)
        elif kind == "string":
            node = Symbol(value[1:-1], line, quoted=True)
        elif kind == "symbol":
            node = Symbol(value.lower(), line)
            if node.text in SECTIONS and len(stack) > 2 and not stack[-1][1]:
                raise InputError.at(file, f"'(' is never closed: section ({node.text} ...) at "
                                    f"line {line} is inside it", line=stack[-2][0],
                                    expected=f"a ')' before line {line}")
        elif value == '"':
            raise InputError.at(file, "unterminated string", line=line,
                                expected='a closing \'"\' on the same line')
        else:  # pragma: no cover - the symbol group accepts every other character
            raise InputError.at(file, f"unexpected character {value!r}", line=line)
        (stack[-1][1] if stack else top).append(node)
    if stack:
        start = stack[-1][0]
        raise InputError.at(file, "'(' is never closed", line=start,
                            expected="a matching ')' before the end of the file")
    return tuple(top)


# ------------------------------------------------------------------------- files, includes


@dataclass(frozen=True, slots=True)
class DomainFile:
    """One domain file: its ``(define (domain NAME) ...)`` split into sections."""

    path: str  # as shown in messages
    name: str  # the domain name it declares
    line: int  # line of its (define
    sections: tuple[SList, ...]


def load_domain_files(top: Path) -> list[DomainFile]:
    """The top file and everything it includes, included files first (post-order)."""
    out: list[DomainFile] = []
    done: set[Path] = set()

    def visit(path: Path, stack: tuple[tuple[Path, str], ...]) -> None:
        here = _read_define(path)
        key = path.resolve()
        for sec in here.sections:
            if sec.head != ":include":
                continue
            target = _include_target(here.path, sec)
            tkey = target.resolve()
            chain = [*stack, (key, here.path)]
            keys = [k for k, _ in chain]
            if tkey in keys:
                cycle = [shown for _, shown in chain[keys.index(tkey):]] + [str(target)]
                raise InputError.at(here.path, "include cycle: " + " -> ".join(cycle),
                                    line=sec.line, expected="includes that form no cycle")
            if tkey not in done:
                visit(target, tuple(chain))
        done.add(key)
        out.append(here)

    visit(top, ())
    return out


def _include_target(file: str, sec: SList) -> Path:
    args = sec.items[1:]
    if len(args) != 1 or not isinstance(args[0], Symbol) or not args[0].quoted:
        raise InputError.at(file, f"bad include {sec}", line=sec.line,
                            expected='(:include "file.pddl") with one quoted file name')
    name = args[0].text
    if Path(name).is_absolute() or Path(name).name != name or name in ("", ".", ".."):
        raise InputError.at(file, f"include \"{name}\" is not a file of this folder",
                            line=sec.line, expected='a bare file name such as "envmanip.pddl"')
    target = Path(file).parent / name
    if not target.is_file():
        raise InputError.at(file, f"included file \"{name}\" does not exist in "
                            f"{Path(file).parent}", line=sec.line,
                            expected="a domain file next to the including file")
    return target


def _read_define(path: Path) -> DomainFile:
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError.at(file, "domain file not found",
                            expected="an existing .pddl file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(file, f"cannot read the domain file: {exc}") from None
    exprs = read_sexprs(text, file)
    if not exprs:
        raise InputError.at(file, "the file is empty", line=1,
                            expected="(define (domain NAME) ...)")
    top = exprs[0]
    domain = top.items[1] if isinstance(top, SList) and len(top.items) > 1 else None
    if not (isinstance(top, SList) and top.head == "define" and isinstance(domain, SList)
            and domain.head == "domain" and len(domain.items) == 2
            and isinstance(domain.items[1], Symbol) and NAME.match(domain.items[1].text)):
        raise InputError.at(file, f"not a domain definition: {show(top)}", line=top.line,
                            expected="(define (domain NAME) ...)")
    if len(exprs) > 1:
        raise InputError.at(file, f"unexpected {show(exprs[1])} after the domain definition",
                            line=exprs[1].line, expected="one (define ...) per file")
    sections = []
    for item in top.items[2:]:
        if not isinstance(item, SList) or item.head is None:
            raise InputError.at(file, f"unexpected {show(item)} in the domain definition",
                                line=item.line, expected="a section such as (:action ...)")
        if item.head not in SECTIONS:
            raise InputError.at(file, f"unknown section '{item.head}'", line=item.line,
                                expected="one of " + ", ".join(SECTIONS))
        sections.append(item)
    return DomainFile(file, domain.items[1].text, top.line, tuple(sections))


def show(node: SExpr) -> str:
    """``node`` as quoted text for messages, cut at 40 characters."""
    text = str(node)
    return repr(text if len(text) <= 40 else text[:37] + "...")
