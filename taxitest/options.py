"""Options of a controller or plant type: a frozen dataclass whose fields are the keys of its scenario table.

Each key is a field declared with option(default, low=..., high=...): its default, its range and what it
means, written once. The scenario schema reads a table into the dataclass with read_options (the checks of
every other key: one line naming the file and the dotted key), writes it back with options_dict (the
resolved scenario), and the controller or plant takes the dataclass itself, so neither repeats a default.

Field types: bool, int, float, str (with choices), float | None (None: unset), tuple[float, ...] (a list of
`length` numbers) and another options dataclass (a sub-table, e.g. [controller.pid]). A class may define
problems(self) -> [(key, message)] for rules across keys (a range that depends on another key).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from functools import cache

from taxitest.toml_input import Table

OPTION = "taxitest.option"  # the metadata key of an option's Bounds


@dataclass(frozen=True)
class Bounds:
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None  # for a tuple of numbers
    doc: str = ""


def option(default, *, low=None, high=None, choices=None, length=None, doc: str = ""):
    """A field that is a scenario key: its default, range (numbers, and every number of a tuple), choices
    (strings), length (tuples) and meaning (with its unit)."""
    if length is None and isinstance(default, tuple):
        length = len(default)
    bounds = Bounds(low, high, tuple(choices) if choices is not None else None, length, doc)
    return dataclasses.field(default=default, metadata={OPTION: bounds})


def is_options(cls) -> bool:
    return dataclasses.is_dataclass(cls) and isinstance(cls, type)


@cache
def _fields(cls) -> tuple[tuple[str, object, object, Bounds], ...]:
    """(name, type, default, bounds) of each option field of cls, in order."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        bounds = f.metadata.get(OPTION)
        if bounds is not None:
            out.append((f.name, hints[f.name], f.default, bounds))
    return tuple(out)


def option_names(cls) -> tuple[str, ...]:
    """The keys of an options dataclass (its sub-tables' names included, not their keys)."""
    return tuple(name for name, *_ in _fields(cls))


def read_values(cls, table: Table) -> dict:
    """The option fields of cls read from table (defaults where a key is absent); the table is not finished."""
    return {name: _read(table, name, kind, default, bounds) for name, kind, default, bounds in _fields(cls)}


def read_options(cls, table: Table):
    """An options dataclass read from table and its cross-key rules checked; the table is not finished."""
    value = cls(**read_values(cls, table))
    for key, message in getattr(value, "problems", lambda: [])():
        table.fail(key, message)
    return value


def options_dict(value) -> dict:
    """An options dataclass as a TOML-ready dict (tuples as lists, sub-options as tables, None kept for the
    caller to leave out)."""
    out = {}
    for name, *_ in _fields(type(value)):
        v = getattr(value, name)
        out[name] = options_dict(v) if is_options(type(v)) else list(v) if isinstance(v, tuple) else v
    return out


def _optional(kind):
    """The type inside `X | None`, else None."""
    if isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union:
        inner = [a for a in typing.get_args(kind) if a is not type(None)]
        if len(inner) == 1 and type(None) in typing.get_args(kind):
            return inner[0]
    return None


def _read(table: Table, name: str, kind, default, b: Bounds):
    inner = _optional(kind)
    if inner is not None:
        kind = inner
    if is_options(kind):
        sub = table.table(name)
        value = read_options(kind, sub)
        sub.finish()
        return value
    if typing.get_origin(kind) is tuple:
        numbers = table.take_numbers(name, b.length, None if default is None else list(default), low=b.low,
                                     high=b.high, what="numbers")
        return None if numbers is None else tuple(float(v) for v in numbers)
    if kind is float:
        value = table.take(name, float, default, low=b.low, high=b.high)
        return None if value is None else float(value)
    if kind in (int, bool, str):
        return table.take(name, kind, default, low=b.low, high=b.high, choices=b.choices)
    raise TypeError(f"option {name!r}: type {kind!r} is not one an option can have")
