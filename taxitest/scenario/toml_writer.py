"""A small TOML writer for resolved scenarios (tables, arrays of tables and their sub-tables, scalars, lists of
scalars)."""

from __future__ import annotations

import math


def dumps(data: dict) -> str:
    lines: list[str] = []
    _table(data, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(data: dict, path: list[str], lines: list[str]):
    scalars = {k: v for k, v in data.items() if not _is_table(v) and not _is_table_array(v)}
    tables = {k: v for k, v in data.items() if _is_table(v)}
    arrays = {k: v for k, v in data.items() if _is_table_array(v)}
    if path and (scalars or not (tables or arrays)):
        lines.append("")
        lines.append(f"[{'.'.join(map(_key, path))}]")
    for k, v in scalars.items():
        if v is None:
            continue
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables.items():
        _table(v, path + [k], lines)
    for k, items in arrays.items():
        for item in items:
            lines.append("")
            lines.append(f"[[{'.'.join(map(_key, path + [k]))}]]")
            for ik, iv in item.items():
                if iv is not None and not _is_table(iv):
                    lines.append(f"{_key(ik)} = {_value(iv)}")
            for ik, iv in item.items():  # sub-tables of this element: [a.b] after [[a]] belongs to it
                if _is_table(iv):
                    _table(iv, path + [k, ik], lines)


def _is_table(v) -> bool:
    return isinstance(v, dict)


def _is_table_array(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(i, dict) for i in v)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _string(k)


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(i) for i in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
