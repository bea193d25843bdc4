"""Hypothesis strategies that corrupt the shipped input files structurally.

Three families, each a strategy of the corrupted file's bytes:

- `mutated_tree_text`: parse a YAML or JSON file to its data tree, then delete keys and
  list items, swap types (mapping <-> list <-> string), replace values with strings,
  negatives, NaN, infinities, huge numbers, nested and very deeply nested lists, add
  unknown keys, duplicate list items (duplicate names); dump it back.
- `mutated_text`: line and byte edits of any file: truncate, delete, duplicate (which
  makes duplicate keys) or swap lines, insert random text or bytes that are not UTF-8.
- `mutated_pddl`: token edits of a PDDL file: unbalanced parentheses, deleted,
  duplicated, swapped or deeply wrapped sub-expressions, unknown keywords and
  requirements, numbers and variables where names belong, includes.
"""

from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass
from typing import Any

import yaml
from hypothesis import strategies as st

Path_ = tuple[Any, ...]
"""Keys and indices from the root of a data tree to one of its nodes."""

HUGE_INT = 10**400
"""Bigger than any float: ``float(HUGE_INT)`` raises OverflowError."""


@dataclass(frozen=True, slots=True)
class Deep:
    """A placeholder for a list nested ``depth`` levels deep, written as text on dumping
    (building it as Python lists would make the dumpers themselves recurse too far)."""

    depth: int

    @property
    def marker(self) -> str:
        return f"DEEP_NESTING_{self.depth}_MARKER"

    def text(self) -> str:
        return "[" * self.depth + "1" + "]" * self.depth


def nodes(data: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every node's path in ``data`` (the root first), depth first."""
    out = [prefix]
    if isinstance(data, dict):
        for key, value in data.items():
            out += nodes(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += nodes(value, (*prefix, i))
    return out


def _get(data: Any, path: Path_) -> Any:
    for key in path:
        data = data[key]
    return data


def _set(data: Any, path: Path_, value: Any) -> Any:
    """``data`` with the node at ``path`` replaced (the root itself if ``path`` is empty)."""
    if not path:
        return value
    _get(data, path[:-1])[path[-1]] = value
    return data


SCALARS = st.one_of(
    st.text(max_size=12),
    st.sampled_from(["", " ", "nan", "inf", "-1", "1e400", "hrp2", "chair", "solved", "walk", "null", "yes"]),
    st.integers(-(10**6), -1),
    st.integers(0, 10**6),
    st.sampled_from([0, -0.0, -1e-9, 1e308, -1e308, 1e-320, HUGE_INT, -HUGE_INT]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float("nan"), float("inf"), float("-inf")]),
    st.booleans(),
    st.none(),
)
"""Replacement leaves: strings, negatives, NaN, infinities, huge and tiny numbers, ..."""

VALUES = st.one_of(
    SCALARS,
    st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4), max_leaves=12),
    st.dictionaries(st.text(max_size=6), SCALARS, max_size=3),
    st.integers(20, 3000).map(Deep),
)
"""Replacement values: leaves, nested lists, small mappings, deep nesting."""

TREE_OPS = ("delete", "replace", "swap_type", "duplicate", "add_key", "swap_siblings")


@st.composite
def _mutate_tree(draw: st.DrawFn, data: Any) -> Any:
    """One structural edit of ``data`` (a deep copy is edited)."""
    data = copy.deepcopy(data)
    paths = nodes(data)
    path = draw(st.sampled_from(paths))
    node = _get(data, path)
    op = draw(st.sampled_from(TREE_OPS))
    parent = _get(data, path[:-1]) if path else None
    if op == "delete" and path:
        del parent[path[-1]]
    elif op == "replace":
        data = _set(data, path, draw(VALUES))
    elif op == "swap_type":
        if isinstance(node, dict):
            new: Any = list(node.values()) if draw(st.booleans()) else str(node)
        elif isinstance(node, list):
            new = {str(i): v for i, v in enumerate(node)} if draw(st.booleans()) else str(node)
        else:
            new = draw(st.sampled_from([str(node), [node], {"value": node}, [node, node, node, node]]))
        data = _set(data, path, new)
    elif op == "duplicate" and isinstance(parent, list):
        parent.insert(path[-1], copy.deepcopy(node))
    elif op == "add_key" and isinstance(node, dict):
        node[draw(st.sampled_from(["unknown", "extra_key", "name", "pose", "steps", "", "format"])) + "_x"
             if draw(st.booleans()) else draw(st.text(max_size=8))] = draw(VALUES)
    elif op == "swap_siblings" and isinstance(parent, (dict, list)) and len(parent) > 1:
        keys = list(parent.keys()) if isinstance(parent, dict) else list(range(len(parent)))
        other = draw(st.sampled_from(keys))
        parent[path[-1]], parent[other] = parent[other], parent[path[-1]]
    else:  # the edit does not apply here: replace the node instead
        data = _set(data, path, draw(VALUES))
    return data


def _deep_markers(data: Any, found: list[Deep]) -> Any:
    """``data`` with each `Deep` replaced by its marker string (collected in ``found``)."""
    if isinstance(data, Deep):
        found.append(data)
        return data.marker
    if isinstance(data, dict):
        return {k: _deep_markers(v, found) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep_markers(v, found) for v in data]
    return data


def dump(data: Any, fmt: str) -> bytes:
    """``data`` as a YAML or JSON file (NaN and infinities as each format spells them)."""
    found: list[Deep] = []
    plain = _deep_markers(data, found)
    if fmt == "json":
        text = json.dumps(plain, indent=1)
    else:
        text = yaml.safe_dump(plain, sort_keys=False, allow_unicode=True, width=200)
    for deep in found:
        text = re.sub(rf"['\"]?{deep.marker}['\"]?", deep.text(), text)
    return text.encode("utf-8", "surrogatepass")


@st.composite
def mutated_tree_text(draw: st.DrawFn, data: Any, fmt: str) -> bytes:
    """``data`` (a parsed shipped file) after 1-4 structural edits, dumped as ``fmt``."""
    for _ in range(draw(st.integers(1, 4))):
        data = draw(_mutate_tree(data))
    return dump(data, fmt)


TEXT_OPS = ("truncate", "delete_line", "duplicate_line", "swap_lines", "insert_text", "insert_bytes",
            "replace_span")


@st.composite
def mutated_text(draw: st.DrawFn, original: bytes) -> bytes:
    """``original`` after 1-3 line or byte edits."""
    data = original
    for _ in range(draw(st.integers(1, 3))):
        lines = data.splitlines(keepends=True) or [b""]
        op = draw(st.sampled_from(TEXT_OPS))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        line = draw(st.integers(0, len(lines) - 1))
        if op == "truncate":
            data = data[:at]
        elif op == "delete_line":
            data = b"".join(lines[:line] + lines[line + 1:])
        elif op == "duplicate_line":  # a duplicate key, a duplicate list item
            data = b"".join(lines[:line + 1] + lines[line:])
        elif op == "swap_lines":
            other = draw(st.integers(0, len(lines) - 1))
            lines[line], lines[other] = lines[other], lines[line]
            data = b"".join(lines)
        elif op == "insert_text":
            data = data[:at] + draw(st.text(max_size=10)).encode("utf-8", "surrogatepass") + data[at:]
        elif op == "insert_bytes":  # possibly not UTF-8
            data = data[:at] + draw(st.binary(min_size=1, max_size=6)) + data[at:]
        else:
            end = draw(st.integers(at, min(at + 20, len(data))))
            data = data[:at] + draw(st.sampled_from([b"", b"-", b"[", b"]", b"{", b"}", b":", b",", b'"', b"'",
                                                      b"&a", b"*a", b"!!python/object:os.system",
                                                      b"\t", b"\x00", b"nan", b"1e999"])) + data[end:]
    return data


# --------------------------------------------------------------------------------- PDDL

_PDDL_TOKEN = re.compile(r'\(|\)|"[^"\n]*"|;[^\n]*|[^\s()";]+|\s+')

PDDL_WORDS = (
    ":foo", ":durative-action", ":action", ":parameters", ":precondition", ":effect", ":requirements",
    ":types", ":predicates", ":functions", ":constants", ":derived", ":sampler", ":include", ":strips",
    ":typing", ":action-costs", ":fluents", ":unknown-requirement", "and", "or", "not", "imply", "forall",
    "exists", "when", "increase", "decrease", "assign", "either", "-", "?x", "?", "42", "-1", "1e400",
    "nan", "inf", '"str"', '"envmanip.pddl"', '"../x.pddl"', '"/etc/passwd"', "define", "domain",
    "object", "movable", "number", "total-cost", "=", ">", "*", "/", "+", "#t", "\x00", "é",
)
"""Tokens spliced in: PDDL keywords known and unknown, numbers, variables, names, strings."""


def pddl_tokens(text: str) -> list[str]:
    """``text`` cut into parentheses, strings, comments, words and white space."""
    return _PDDL_TOKEN.findall(text)


def _subtree(tokens: list[str], start: int) -> int:
    """The index after the balanced sub-expression opening at ``tokens[start] == '('``."""
    depth = 0
    for i in range(start, len(tokens)):
        if tokens[i] == "(":
            depth += 1
        elif tokens[i] == ")":
            depth -= 1
            if depth == 0:
                return i + 1
    return len(tokens)


PDDL_OPS = ("delete_token", "insert_paren", "replace_token", "insert_word", "delete_subtree",
            "duplicate_subtree", "swap_subtrees", "wrap_deep", "truncate")


@st.composite
def mutated_pddl(draw: st.DrawFn, original: str) -> bytes:
    """``original`` (PDDL text) after 1-3 token edits."""
    tokens = pddl_tokens(original)
    for _ in range(draw(st.integers(1, 3))):
        if not tokens:
            tokens = ["("]
        op = draw(st.sampled_from(PDDL_OPS))
        meaningful = [i for i, t in enumerate(tokens) if not t.isspace()] or [0]
        at = draw(st.sampled_from(meaningful))
        opens = [i for i, t in enumerate(tokens) if t == "("]
        if op == "delete_token":
            del tokens[at]
        elif op == "insert_paren":
            tokens.insert(at, draw(st.sampled_from(["(", ")", "()", "(("])))
        elif op == "replace_token":
            tokens[at] = draw(st.sampled_from(PDDL_WORDS))
        elif op == "insert_word":
            tokens[at:at] = [" ", draw(st.sampled_from(PDDL_WORDS) | st.text(max_size=8)), " "]
        elif op == "truncate":
            tokens = tokens[:at]
        elif opens:
            start = draw(st.sampled_from(opens))
            end = _subtree(tokens, start)
            piece = tokens[start:end]
            if op == "delete_subtree":
                del tokens[start:end]
            elif op == "duplicate_subtree":  # duplicate declarations, actions, parameters
                tokens[end:end] = [" ", *piece]
            elif op == "wrap_deep":
                depth = draw(st.integers(2, 3000))
                tokens[start:end] = ["(" * depth, *piece, ")" * depth]
            else:
                other = draw(st.sampled_from(opens))
                other_end = _subtree(tokens, other)
                if other_end <= start or other >= end:  # disjoint: swap them
                    (a, a_end), (b, b_end) = sorted([(start, end), (other, other_end)])
                    tokens = (tokens[:a] + tokens[b:b_end] + tokens[a_end:b] + tokens[a:a_end]
                              + tokens[b_end:])
    return "".join(tokens).encode("utf-8", "surrogatepass")
