"""Dataclass <-> TOML machinery shared by the run configuration and the scenario files.

``from_dict(cls, data)`` builds a (nested) frozen dataclass from a parsed TOML table, rejecting
unknown keys and wrongly typed values with a :class:`ConfigError` that names the dotted key;
``to_dict`` is its inverse, so ``from_dict(cls, to_dict(x)) == x``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .file_guards import MAX_CONFIG_BYTES, read_regular_bytes


#: no number in a configuration, scenario or manifest means more than this (1e308 is a typo that
#: would overflow a covariance); inf passes here, the key's own check decides
MAX_ABS_NUMBER = 1e15


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(tp, value, key: str, source):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errs = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(a, value, key, source)
            except ConfigError as e:
                errs.append(e)
        raise errs[0] if errs else ConfigError("bad value", source=source, key=key)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"must be one of {', '.join(map(repr, args))}, got {value!r}",
                              source=source, key=key)
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"must be a table, got {value!r}", source=source, key=key)
        return from_dict(tp, value, source=source, prefix=key)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"must be a list, got {value!r}", source=source, key=key)
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value))
        if origin is tuple and args:
            if len(args) != len(value):
                raise ConfigError(f"must have {len(args)} elements, got {len(value)}",
                                  source=source, key=key)
            return tuple(_coerce(a, v, f"{key}[{i}]", source) for i, (a, v) in enumerate(zip(args, value)))
        return tuple(value)
    if origin is dict or tp is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"must be a table, got {value!r}", source=source, key=key)
        return dict(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"must be a number, got {value!r}", source=source, key=key)
        v = float(value)
        if math.isnan(v) or (math.isfinite(v) and abs(v) > MAX_ABS_NUMBER):
            raise ConfigError(f"must be a number of magnitude <= {MAX_ABS_NUMBER:g} (or inf "
                              f"where the key allows it), got {v:g}", source=source, key=key)
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"must be an integer, got {value!r}", source=source, key=key)
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"must be true or false, got {value!r}", source=source, key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"must be a string, got {value!r}", source=source, key=key)
        return value
    if tp is Any or tp is object:
        return value
    raise ConfigError(f"unsupported type {_type_name(tp)}", source=source, key=key)


def from_dict(cls, data: dict, *, source=None, prefix: str = ""):
    """Build dataclass ``cls`` from ``data``; missing keys take the defaults."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs = {}
    for k, v in data.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"unknown key {k!r} (known here: {known})", source=source, key=key)
        kwargs[k] = _coerce(hints[k], v, key, source)
    try:
        obj = cls(**kwargs)
    except ConfigError as e:
        if e.source is None and source is not None:
            raise ConfigError(e.message, source=source, key=e.key) from None
        raise
    except (TypeError, ValueError) as e:
        raise ConfigError(str(e), source=source, key=prefix or None) from None
    return obj


def to_dict(obj, *, keep_none: bool = False) -> dict:
    """Inverse of :func:`from_dict`. ``None`` values are left out (TOML has no null) unless
    ``keep_none`` (JSON: ``null``)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if v is None:
            if keep_none:
                out[f.name] = None
            continue
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v, keep_none=keep_none)
        elif isinstance(v, tuple):
            out[f.name] = [to_dict(x, keep_none=keep_none) if dataclasses.is_dataclass(x) else x
                           for x in v]
        elif isinstance(v, float) and math.isinf(v):
            out[f.name] = v
        else:
            out[f.name] = v
    return out


def read_text(path: str | Path) -> str:
    """The text of a configuration/scenario file; a missing or unreadable file is a ConfigError."""
    p = Path(path)
    raw = read_regular_bytes(p, MAX_CONFIG_BYTES, lambda msg, q: ConfigError(msg, source=q))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError("not a UTF-8 text file", source=p) from None


def load_toml(path: str | Path) -> dict:
    """Parse a TOML file; a syntax error becomes a ConfigError with the file and line."""
    return loads_toml(read_text(path), source=Path(path))


def loads_toml(text: str, *, source=None) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"invalid TOML: {e}", source=source) from None


def dumps_toml(data: dict) -> str:
    import tomli_w
    return tomli_w.dumps(data)


def toml_key_line(path: str | Path, key: str) -> int | None:
    """1-based line of the TOML file ``path`` where the dotted ``key`` (``ekf.init_pos_sigma_m``,
    ``imu.noise.gyro_arw_deg_per_sqrt_h``) is written: the first ``leaf =`` after the header of
    the longest table prefix of the key (``[ekf]``, ``[imu]``); None when not found."""
    import re
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return None
    parts = key.split(".")
    leaf = re.sub(r"\[\d+\]$", "", parts[-1])
    start = 0
    for n in range(len(parts) - 1, 0, -1):
        head = "[" + ".".join(parts[:n]) + "]"
        hit = next((i for i, ln in enumerate(lines) if ln.split("#")[0].strip() == head), None)
        if hit is not None:
            start = hit
            break
    pat = re.compile(rf"(^|[{{,\s]){re.escape(leaf)}\s*=")
    for i in range(start, len(lines)):
        if pat.search(lines[i].split("#")[0]):
            return i + 1
    return None


def located(e: ConfigError, path: str | Path) -> ConfigError:
    """``e`` with ``path:line`` of its key as the source (unchanged when the key is not found)."""
    line = toml_key_line(path, e.key) if e.key else None
    if line is None:
        return e if e.source else ConfigError(str(e).split("] ", 1)[-1], source=path, key=e.key)
    msg = str(e)
    if e.key and f"[{e.key}] " in msg:
        msg = msg.split(f"[{e.key}] ", 1)[1]
    return ConfigError(msg, source=f"{path}:{line}", key=e.key)


def parse_overrides(items) -> dict:
    """``["KEY=VALUE", ...]`` (a script's ``--set``; each value a TOML value: ``0.5``, ``"QR"``,
    ``[1, 2]``) -> ``{KEY: value}``; a malformed item is a ConfigError naming it."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"expected KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"x = {value}")["x"]
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"not a TOML value: {value!r} ({e})", key=key.strip()) from None
    return out
