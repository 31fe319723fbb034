"""One way to declare a method's parameters, and one resolver for the user's values.

A method declares each parameter as a `Param`: its default, kind, unit, meaning and the
check its value must pass. The declarations sit in a table (``{name: Param(...)}``), or
on the fields of a frozen dataclass (``name: float = param(...)``, see `params_table`) when
the method wants typed attribute access (AMCL). `resolve(method, table, given)` takes the
user's mapping (a scenario's `stack.params`) and returns every declared name with the
user's value or the default (`Params`, a dict that also records which names were given).
It refuses what it cannot use, always in one format naming the parameter:

    stack.params.NAME: unknown parameter for method 'M' (did you mean 'X'?); allowed: ...
    stack.params.NAME: must be a number, got 'a lot'
    stack.params.NAME: must be a number > 0, got -0.1
    stack.params.NAME: required for method 'M': <its doc>

(`where` replaces "stack.params." for values from elsewhere, e.g. a nav2 parameter file:
"FILE: amcl.ros__parameters.NAME: ..."). A number YAML read as text (PyYAML follows YAML
1.1: `1e9` and `1.0e9` are strings, `1.0e+9` is a float) is refused saying so. Kinds: float (any finite number, ints included,
stored as float; not a bool), int (not a bool), bool, str, dict, list, PATH (a string or
path). A `None` default means "unset" (the method derives the value); the user cannot
give None. Checks between parameters (e.g. max_particles >= min_particles) stay with the
method and raise through `param_error`, in the same format.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from stack.localizer import StackConfigError

PREFIX = "stack.params."
PATH = (str, os.PathLike)
KIND_NAMES = {float: "a number", int: "an integer", bool: "true or false", str: "a string", dict: "a mapping",
              list: "a list", PATH: "a file path"}


@dataclass(frozen=True)
class Check:
    ok: Callable[[Any], bool]
    what: str  # what the value must be, completing "must be ..."


def at_least(lo: float, what: str | None = None) -> Check:
    return Check(lambda v: v >= lo, what or f"a number >= {lo:g}")


def above(lo: float, what: str | None = None) -> Check:
    return Check(lambda v: v > lo, what or ("a positive number" if lo == 0 else f"a number > {lo:g}"))


def between(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False) -> Check:
    def ok(v):
        return (v > lo if open_lo else v >= lo) and (v < hi if open_hi else v <= hi)
    return Check(ok, f"in {'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}")


def one_of(*values) -> Check:
    return Check(lambda v: v in values, f"one of {', '.join(map(str, values))}")


POSITIVE = above(0)
NON_NEGATIVE = at_least(0)
FRACTION = between(0, 1)


@dataclass(frozen=True)
class Param:
    default: Any
    kind: Any = None  # float, int, bool, str, dict, list, PATH; None: the default's type
    unit: str = ""
    doc: str = ""
    check: Check | None = None
    parse: Callable[[Any, str, str], Any] | None = None  # structured values: parse(value, name, where) -> value
    required: bool = False

    @property
    def type(self):
        if self.kind is not None:
            return self.kind
        if self.default is None:
            raise TypeError("a Param with a None default needs its kind")
        return type(self.default)


class Params(dict):
    """Every declared parameter -> its value; `given`: the names the user set."""

    def __init__(self, values: Mapping, given=()):
        super().__init__(values)
        self.given = frozenset(given)


def param(default: Any, kind: Any = None, **declaration) -> Any:
    """A dataclass field declared as a `Param` (see `params_table`)."""
    declared = Param(default, kind, **declaration)
    if isinstance(default, (dict, list)):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata={"param": declared})
    return dataclasses.field(default=default, metadata={"param": declared})


def params_table(cls) -> dict[str, Param]:
    """The {name: Param} table of a dataclass whose fields were declared with `param`."""
    return {f.name: f.metadata["param"] for f in dataclasses.fields(cls)}


def param_error(name: str, problem: str, where: str = PREFIX) -> StackConfigError:
    """The one format: '<where><name>: <problem>'."""
    return StackConfigError(f"{where}{name}: {problem}")


def refuse_unknown(method: str, names, allowed, where: str = PREFIX, note: str = "") -> None:
    for name in names:
        if name not in allowed:
            close = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise param_error(name, f"unknown parameter for method {method!r}{hint}; allowed: "
                                    f"{', '.join(sorted(allowed)) or 'none'}{note}", where)


def convert(name: str, value: Any, declared: Param, where: str = PREFIX) -> Any:
    """The user's `value` for parameter `name`, type-checked and checked ('must be ...')."""
    kind = declared.type

    def fail(expected: str):
        raise param_error(name, f"must be {expected}, got {value!r}{yaml_text_hint(value, kind is int)}", where)

    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            fail(KIND_NAMES[float])
        value = float(value)
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(KIND_NAMES[int])
    elif kind is PATH:
        if not isinstance(value, PATH):
            fail(KIND_NAMES[PATH])
    elif not isinstance(value, kind):
        fail(KIND_NAMES.get(kind, kind.__name__))
    if declared.parse is not None:
        value = declared.parse(value, name, where)
    if declared.check is not None and not declared.check.ok(value):
        fail(declared.check.what)
    return value


def resolve(method: str, table: Mapping[str, Param], given: Mapping | None, *, where: str = PREFIX,
            base: Params | None = None, note: str = "") -> Params:
    """The defaults (or `base`, an earlier layer such as a parameter file), overridden by
    `given`, every value converted and checked; unknown names refused (`note` is appended
    to that message)."""
    given = dict(given or {})
    refuse_unknown(method, given, table, where, note)
    values = dict(base) if base is not None else {n: copy.deepcopy(p.default) for n, p in table.items()}
    for name, value in given.items():
        values[name] = convert(name, value, table[name], where)
    for name, declared in table.items():
        if declared.required and values[name] is None:
            raise param_error(name, f"required for method {method!r}: {declared.doc}", where)
    return Params(values, (base.given if base is not None else frozenset()) | set(given))


# --- numbers YAML reads as text --------------------------------------------------------------
_EXPONENT_NUMBER = re.compile(r"^\s*([-+]?)([0-9]+)(?:\.([0-9]*))?[eE]([-+]?)([0-9]+)\s*$")


def yaml_text_hint(value: Any, integer: bool = False) -> str:
    """For a string that is a number in exponent form YAML 1.1 does not take as one (`1e9`,
    `1.0e9`, `5e-2`): ' (YAML reads 1.0e9 as text; write 1.0e+9)', or for an `integer`
    '... write 1000000000'. Otherwise ''."""
    if not isinstance(value, str):
        return ""
    m = _EXPONENT_NUMBER.match(value)
    if m is None:
        return ""
    sign, whole, frac, esign, exp = m.groups()
    written = f"{sign}{whole}.{frac or '0'}e{esign or '+'}{exp}"
    number = float(written)
    if integer and number.is_integer() and abs(number) < 1e18:
        written = str(int(number))
    return f" (YAML reads {value.strip()} as text; write {written})"
