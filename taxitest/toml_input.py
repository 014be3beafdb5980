"""Strict reading of TOML tables: unknown keys, wrong types and out-of-range values are InputErrors.

Shared by aircraft descriptors and scenario files so both speak the same one-line errors:
`FILE: key a.b.c: <what is wrong>; expected <what is valid>`.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from taxitest.errors import InputError, nearest_choice


def read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None


class Table:
    """A TOML table being read: take() each known key; finish() rejects what is left."""

    def __init__(self, data: Any, source: str, prefix: str = ""):
        self.source = source
        self.prefix = prefix
        if not isinstance(data, dict):
            raise InputError(f"{source}: key {prefix or '(top)'}: expected a table, got {_kind(data)}")
        self._data = dict(data)
        self._known: list[str] = []

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def fail(self, name: str, message: str):
        raise InputError(f"{self.source}: key {self.key(name)}: {message}")

    def has(self, name: str) -> bool:
        return name in self._data

    def take(self, name: str, kind, default=..., *, low=None, high=None, choices=None):
        """The value of a key, checked. kind: float, int, str, bool, list or dict."""
        self._known.append(name)
        if name not in self._data:
            if default is ...:
                self.fail(name, f"missing; expected {_kind_name(kind)}")
            return default
        value = self._data.pop(name)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
            self.fail(name, f"expected {_kind_name(kind)}, got {_kind(value)} {value!r}")
        if choices is not None and value not in choices:
            self.fail(name, f"{value!r} is not one of {', '.join(map(repr, choices))}")
        if low is not None and value < low:
            self.fail(name, f"{value!r} is out of range; expected ≥ {low}")
        if high is not None and value > high:
            self.fail(name, f"{value!r} is out of range; expected ≤ {high}")
        return value

    def table(self, name: str, required: bool = False) -> "Table":
        raw = self.take(name, dict, ... if required else {})
        return Table(raw, self.source, self.key(name))

    def finish(self):
        for extra in self._data:
            hint = nearest_choice(extra, self._known)
            valid = f"did you mean {hint!r}?" if hint else f"valid keys: {', '.join(self._known) or '(none)'}"
            raise InputError(f"{self.source}: unknown key {self.key(extra)}; {valid}")


def _kind_name(kind) -> str:
    names = {float: "a number", int: "an integer", str: "a string", bool: "true or false", list: "a list",
             dict: "a table"}
    return names[kind]


def _kind(value) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
             dict: "a table"}
    return names.get(type(value), type(value).__name__)
