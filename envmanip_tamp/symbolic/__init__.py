"""The symbolic layer: PDDL domain files -> an immutable model.

``parse_domain(path)`` reads a domain file and the files it includes, validates it and returns
a :class:`Domain`. See ``domains/README.md`` for the file format and our two extensions
(``:include`` and ``:sampler``/``:test`` declarations).
"""

from envmanip_tamp.symbolic.model import (
    Action,
    AddEffect,
    And,
    Atom,
    BinOp,
    ConditionalEffect,
    Constant,
    DelEffect,
    DerivedPredicate,
    Domain,
    Effect,
    Equals,
    Exists,
    FluentRef,
    ForAll,
    ForAllEffect,
    Formula,
    Function,
    Imply,
    Increase,
    Not,
    NumConst,
    NumExpr,
    Or,
    Predicate,
    SamplerDecl,
    SourceLoc,
    Type,
    Variable,
)
from envmanip_tamp.symbolic.parser import parse_domain

__all__ = [
    "Action", "AddEffect", "And", "Atom", "BinOp", "ConditionalEffect", "Constant", "DelEffect",
    "DerivedPredicate", "Domain", "Effect", "Equals", "Exists", "FluentRef", "ForAll",
    "ForAllEffect", "Formula", "Function", "Imply", "Increase", "Not", "NumConst", "NumExpr",
    "Or", "Predicate", "SamplerDecl", "SourceLoc", "Type", "Variable", "parse_domain",
]
