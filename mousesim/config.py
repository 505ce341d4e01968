"""Configuration as frozen dataclasses, loadable from TOML.

A config file has one table per part, each key a field of that part's
dataclass::

    [sim]
    motor_mismatch = 0.05
    [sim.tof]
    noise_scale = 2.0
    [firmware]
    base_pwm = 70

Unknown keys, wrong types and out-of-range values are reported with the file
and line, and the valid names.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import typing
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

import tomli_w

from .errors import InputError


class ConfigError(InputError):
    """A bad configuration file or value."""


def _key_pattern(key: str) -> str:
    """A TOML key as written: bare or quoted, alone or as the last part of a dotted key."""
    return rf"""(?:^|[.{{,\s])["']?{re.escape(key)}["']?\s*="""


def line_of(text: str, table: str, key: str) -> str | None:
    """``"line N"`` of ``key`` inside ``[table]`` (best effort), for error messages.

    An empty key finds the table itself. Keys written dotted (``tof.bias_mm = 1``),
    quoted or inside an inline table are found too, at the first line that sets them.
    """
    current = ""
    lines = text.splitlines()
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        header = re.match(r"^\[\[?([^\[\]]+)\]\]?", stripped)
        if header:
            current = header.group(1).strip().replace('"', "").replace("'", "")
            if current == f"{table}.{key}".strip("."):
                return f"line {number}"
            continue
        if current == table and re.match(_key_pattern(key), stripped):
            return f"line {number}"
    wanted = key or table.rsplit(".", 1)[-1]
    for number, line in enumerate(lines, start=1):
        if re.search(_key_pattern(wanted), line.split("#", 1)[0]):
            return f"line {number}"
    return None


def _error_key(message: str, keys) -> str:
    """The key a validation message is about: the one it names first."""
    found = [(m.start(), k) for k in keys
             if (m := re.search(rf"\b{re.escape(k)}\b", message))]
    return min(found)[1] if found else ""


def _coerce(value: Any, kind: Any, name: str) -> Any:
    origin = typing.get_origin(kind)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number, not {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, not {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be a whole number, not {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, not {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string, not {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(kind)
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be a list, not {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], name) for v in value)
        if len(value) != len(args):
            raise ValueError(f"{name} must have {len(args)} items, not {len(value)}")
        return tuple(_coerce(v, a, name) for v, a in zip(value, args))
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        args = [a for a in typing.get_args(kind) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], name)
    return value


def from_dict(cls, data: dict, *, path=None, text: str = "", table: str = ""):
    """Build the frozen dataclass ``cls`` from a TOML table, validating every key."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)
              if f.init and f.metadata.get("configurable", True)}
    fixed = {f.name for f in dataclasses.fields(cls)} - set(fields)
    kwargs = {}
    for key, value in data.items():
        where = line_of(text, table, key)
        if key not in fields and key in fixed:
            raise ConfigError(path, where, f"[{table}] {key} cannot be set in a config: "
                              "it is measured from the maze and the mouse model")
        if key not in fields:
            valid = ", ".join(sorted(fields))
            raise ConfigError(path, where, f"unknown key {key!r} in [{table}]; valid: {valid}")
        kind = hints[key]
        if dataclasses.is_dataclass(kind):
            if not isinstance(value, dict):
                raise ConfigError(path, where, f"[{table}.{key}] must be a table")
            kwargs[key] = from_dict(kind, value, path=path, text=text, table=f"{table}.{key}")
            continue
        try:
            kwargs[key] = _coerce(value, kind, f"{table}.{key}")
        except ValueError as error:
            raise ConfigError(path, where, str(error)) from None
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as error:
        bad = _error_key(str(error), data)
        raise ConfigError(path, line_of(text, table, bad) if bad else None,
                          f"[{table}] {error}") from None


def read_toml(path: str | Path) -> tuple[dict, str]:
    """The parsed TOML file and its text; errors name the file and line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(path, None, f"cannot read the config: {error}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        match = re.search(r"\(at line (\d+), column (\d+)\)", message)
        where = f"line {match.group(1)}, column {match.group(2)}" if match else None
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", message)
        raise ConfigError(path, where, f"not valid TOML: {message}") from None


def tables_of(tables: dict[str, Any]) -> dict[str, dict]:
    """``{table name: dataclass instance}`` as plain TOML tables: nested dataclasses as
    sub-tables, tuples as arrays; unset (None) values and fields a file cannot set
    (``configurable: False``) left out."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                    if f.init and getattr(v, f.name) is not None
                    and f.metadata.get("configurable", True)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v

    return {name: plain(obj) for name, obj in tables.items()}


def to_toml(tables: dict[str, Any]) -> str:
    """TOML text for ``{table name: dataclass instance}`` (see :func:`tables_of`)."""
    return tomli_w.dumps(tables_of(tables))


def from_tables(data: dict, tables: dict[str, type]) -> dict[str, Any]:
    """``{table: dataclass}`` from tables already parsed (a named world's, say)."""
    return {name: from_dict(cls, data.get(name, {}), table=name)
            for name, cls in tables.items()}


def load_tables(path: str | Path, tables: dict[str, type],
                base: dict | None = None) -> dict[str, Any]:
    """Read a TOML config file into ``{table: dataclass}``, its values on top of ``base``
    (tables as a TOML file gives them); a missing table gets defaults."""
    from .worlds import merged

    data, text = read_toml(path)
    unknown = sorted(set(data) - set(tables))
    if unknown:
        raise ConfigError(path, line_of(text, unknown[0], ""),
                          f"unknown table [{unknown[0]}]; valid: {', '.join(tables)}")
    out = {}
    for name, cls in tables.items():
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise ConfigError(path, line_of(text, name, ""), f"{name} must be a table [{name}]")
        table = merged((base or {}).get(name, {}), table)
        out[name] = from_dict(cls, table, path=path, text=text, table=name)
    return out
