"""Strict reading of input files and TOML tables: every number that enters is finite and in range.

Shared by aircraft descriptors and scenario files so both speak the same one-line errors:
`FILE: key a.b.c: <what is wrong>; expected <what is valid>`.

Files are read defensively before they are parsed: regular files only (a FIFO or a device is refused
without reading it), at most a size limit, UTF-8 text, and a limit on how deeply arrays and inline
tables nest (tomllib recurses on them). Numbers are refused when they are NaN or infinite (unless the
key documents what infinity means), booleans where numbers are expected, and values outside the
key's bounds.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from taxitest.errors import InputError, nearest_choice

MAX_INPUT_BYTES = 1 << 20  # a scenario or descriptor is a few kB; 1 MiB is far beyond any real one
MAX_NESTING = 32  # arrays / inline tables / dotted tables; the deepest real scenario key nests 4 deep
MAX_STRING_CHARS = 10_000  # [characters] the longest string value (descriptions)
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")  # control characters other than tab, newline, return
_LEXEMES = re.compile(r"[#\"'\[\]{}]")


def read_input_bytes(path: str | Path, what: str = "file", limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most `limit` bytes; anything else is an InputError.

    The file is opened without blocking and checked with fstat before a byte is read, so a FIFO,
    a terminal or /dev/zero is refused at once instead of hanging or filling memory."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder; expected a {what}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise InputError(f"{path}: is a folder; expected a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise InputError(f"{path}: is not a regular file (a pipe, socket or device); expected a {what}")
        if info.st_size > limit:
            raise InputError(f"{path}: {info.st_size} bytes is too large; expected a {what} of at most {limit} bytes")
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 16, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:  # it grew while being read
            raise InputError(f"{path}: more than {limit} bytes; expected a {what} of at most {limit} bytes")
        return b"".join(chunks)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)


def decode_utf8(data: bytes, source: str) -> str:
    """Bytes as UTF-8 text; a bad byte is one line naming its line and column."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        column = exc.start - (before.rfind(b"\n") + 1) + 1
        raise InputError(
            f"{source}: line {line}, column {column}: byte 0x{data[exc.start]:02x} is not UTF-8; expected UTF-8 text"
        ) from None


def read_toml(path: Path, limit: int = MAX_INPUT_BYTES) -> dict:
    """A TOML file read as described in the module docstring."""
    text = decode_utf8(read_input_bytes(path, "TOML file", limit), str(path))
    return loads_toml(text, str(path))


def loads_toml(text: str, source: str) -> dict:
    """TOML text parsed, with its nesting depth checked before (the parser recurses) and after (dotted keys)."""
    depth = nesting_depth(text)
    if depth > MAX_NESTING:
        raise InputError(f"{source}: arrays or inline tables nest {depth} deep; expected at most {MAX_NESTING}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from None
    check_depth(data, source)
    return data


def nesting_depth(text: str) -> int:
    """How deeply [ and { nest in TOML text, outside strings and comments (table headers count too)."""
    depth = deepest = 0
    i, n = 0, len(text)
    while True:
        m = _LEXEMES.search(text, i)
        if m is None:
            return deepest
        i, c = m.start(), m.group()
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
            i += 1
        elif c in "]}":
            depth = max(0, depth - 1)
            i += 1
        else:
            i = _string_end(text, i, c)


def _string_end(text: str, i: int, quote: str) -> int:
    """The index after the TOML string that starts at text[i] (basic or literal, single or multi-line)."""
    delimiter = quote * 3 if text.startswith(quote * 3, i) else quote
    j = i + len(delimiter)
    n = len(text)
    while j < n:
        if quote == '"' and text[j] == "\\":
            j += 2
            continue
        if text.startswith(delimiter, j):
            return j + len(delimiter)
        if len(delimiter) == 1 and text[j] == "\n":
            return j  # an unterminated one-line string; the parser will say so
        j += 1
    return n


def check_depth(value: Any, source: str, limit: int = MAX_NESTING):
    """Refuse data nested deeper than limit (tables in tables via dotted keys), without recursion."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if depth > limit:
            raise InputError(f"{source}: tables or arrays nest more than {limit} deep; expected at most {limit}")
        if isinstance(item, dict):
            stack.extend((v, depth + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, depth + 1) for v in item)


@dataclass(frozen=True)
class Origin:
    """Where the keys of a table came from: a file, and the --set overrides applied over it.

    A key's errors name the --set flag that gave it (or one of its parents, or a part of it: a
    `route.line[1][0]` flag answers for a route.line that is too short), else the file."""

    file: str
    overrides: tuple[tuple[str, str], ...] = ()  # (dotted key, the whole KEY=VALUE text)

    def __str__(self) -> str:
        return self.file

    def of(self, key: str) -> str:
        for set_key, text in reversed(self.overrides):
            if key == set_key or key.startswith((set_key + ".", set_key + "[")):
                return f"--set {text}"
        for set_key, text in reversed(self.overrides):
            if key and set_key.startswith((key + ".", key + "[")):
                return f"--set {text}"
        return self.file


def where(source, key: str) -> str:
    """The file or --set flag to blame for a dotted key."""
    return source.of(key) if isinstance(source, Origin) else str(source)


def _num(v) -> str:
    """A bound as written: 0.01, 20000, 1e+12, 4294967295."""
    if isinstance(v, int):
        return str(v)
    short = f"{v:g}"
    return short if float(short) == v else repr(v)


def _range_text(low, high) -> str:
    if low is not None and high is not None:
        return f"from {_num(low)} to {_num(high)}"
    if low is not None:
        return f"≥ {_num(low)}"
    return f"≤ {_num(high)}"


def check_number(value, key_fail, kind=float, *, low=None, high=None, infinite: str | None = None) -> float | int:
    """A number checked: not a boolean, not NaN, finite unless `infinite` says what infinity means,
    and within [low, high]. key_fail(message) raises the error naming the key."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and isinstance(value, float)):
        key_fail(f"expected {_kind_name(kind)}, got {_kind(value)} {value!r}")
    bounds = _range_text(low, high) if (low is not None or high is not None) else ""
    noun = "an integer" if kind is int else "a number"
    expected = f"a finite number {bounds}".strip()
    if kind is float:
        value = float(value)
        if math.isnan(value):
            key_fail(f"nan is not a number; expected {expected}")
        if math.isinf(value):
            if infinite is None or value < 0:
                key_fail(f"{value!r} is not finite; expected {expected}")
            return value  # the key documents what +inf means
    if low is not None and value < low or high is not None and value > high:
        key_fail(f"{value!r} is out of range; expected {noun} {bounds}")
    return value


class Table:
    """A TOML table being read: take() each known key; finish() rejects what is left.

    source is the file name (a str) or an Origin that also knows which keys --set gave."""

    def __init__(self, data: Any, source, prefix: str = ""):
        self.source = source
        self.prefix = prefix
        if not isinstance(data, dict):
            raise InputError(f"{where(source, prefix)}: key {prefix or '(top)'}: expected a table, got {_kind(data)}")
        self._data = dict(data)
        self._known: list[str] = []

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def where(self, name: str) -> str:
        return where(self.source, self.key(name))

    def fail(self, name: str, message: str):
        raise InputError(f"{self.where(name)}: key {self.key(name)}: {message}")

    def has(self, name: str) -> bool:
        return name in self._data

    def take(self, name: str, kind, default=..., *, low=None, high=None, choices=None, infinite: str | None = None,
             max_chars: int = MAX_STRING_CHARS):
        """The value of a key, checked. kind: float, int, str, bool, list or dict.

        Numbers: never booleans or NaN; finite unless `infinite` documents what +inf means; within
        [low, high]. Strings: at most max_chars, no control characters but tab and newline."""
        self._known.append(name)
        if name not in self._data:
            if default is ...:
                self.fail(name, f"missing; expected {_kind_name(kind)}")
            return default
        value = self._data.pop(name)
        fail = lambda message: self.fail(name, message)  # noqa: E731
        if kind in (int, float):
            value = check_number(value, fail, kind, low=low, high=high, infinite=infinite)
        elif not isinstance(value, kind):
            fail(f"expected {_kind_name(kind)}, got {_kind(value)} {_short(value)}")
        if kind is str:
            check_text(value, fail, max_chars)
        if choices is not None and value not in choices:
            fail(f"{value!r} is not one of {', '.join(map(repr, choices))}")
        return value

    def take_numbers(self, name: str, length: int, default=..., *, low=None, high=None, what: str = "numbers"):
        """A list of exactly `length` numbers, each checked like take(); a tuple of floats (None for a None default)."""
        value = self.take(name, list, default)
        if value is None:
            return None
        if len(value) != length:
            self.fail(name, f"expected {length} {what}, got {len(value)}: {_short(value)}")
        return tuple(check_number(v, lambda m, i=i: self.fail(f"{name}[{i}]", m), low=low, high=high)
                     for i, v in enumerate(value))

    def table(self, name: str, required: bool = False) -> "Table":
        raw = self.take(name, dict, ... if required else {})
        return Table(raw, self.source, self.key(name))

    def remaining(self) -> list[str]:
        """The keys not taken yet (what finish() would refuse)."""
        return list(self._data)

    def finish(self):
        for extra in self._data:
            hint = nearest_choice(extra, self._known)
            valid = f"did you mean {hint!r}?" if hint else f"valid keys: {', '.join(self._known) or '(none)'}"
            raise InputError(f"{self.where(extra)}: unknown key {self.key(extra)}; {valid}")


def check_text(value: str, fail, max_chars: int = MAX_STRING_CHARS) -> str:
    if len(value) > max_chars:
        fail(f"a string of {len(value)} characters is too long; expected at most {max_chars}")
    bad = _CONTROL.search(value)
    if bad:
        fail(f"contains the control character {bad.group()!r}; expected printable text")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:  # a lone surrogate, from bytes that were not UTF-8 on the command line
        fail(f"character {exc.start + 1} is not valid Unicode text ({value[exc.start]!r}); expected UTF-8 text")
    return value


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kind_name(kind) -> str:
    names = {float: "a number", int: "an integer", str: "a string", bool: "true or false", list: "a list",
             dict: "a table"}
    return names[kind]


def _kind(value) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
             dict: "a table"}
    return names.get(type(value), type(value).__name__)
