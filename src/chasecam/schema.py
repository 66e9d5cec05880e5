"""Config dataclasses with unit, range and doc metadata, and a strict loader for them.

A config class is a frozen dataclass whose fields are declared with :func:`param`::

    @dataclass(frozen=True)
    class ChaseConfig:
        altitude_m: float = param(12.0, unit="m", lo=2.0, hi=120.0, doc="Flying height.")

:func:`load` builds one from plain data (parsed YAML), rejecting unknown keys, wrong
types and out-of-range values with a :class:`ConfigError` that names the key path
(``subjects[0].speed_m_s``). The same metadata can generate docs and UI forms.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, TypeVar, Union

T = TypeVar("T")


class ConfigError(ValueError):
    """A config or scenario value is wrong; the message names the key and what to do."""


def param(
    default: Any = dataclasses.MISSING,
    *,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[Any, ...] | None = None,
    doc: str = "",
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """Declare a config field with its unit, inclusive range, allowed values and doc line."""
    meta = {"unit": unit, "lo": lo, "hi": hi, "choices": choices, "doc": doc}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(tp: Any, value: Any, path: str, meta: dict[str, Any]) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        if len(non_none) == 1:
            return _convert(non_none[0], value, path, meta)
        raise ConfigError(f"{path}: unsupported union type {tp}")
    if dataclasses.is_dataclass(tp):
        return load(tp, value, path)  # type: ignore[arg-type]
    if origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path}: expected a list, got {type(value).__name__} {value!r}")
        elem = args[0] if args else Any
        if origin is tuple and len(args) > 1 and args[1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{path}: expected {len(args)} items, got {len(value)}")
            return tuple(
                _convert(a, v, f"{path}[{i}]", {})
                for i, (a, v) in enumerate(zip(args, value, strict=True))
            )
        items = [_convert(elem, v, f"{path}[{i}]", meta) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping, got {type(value).__name__}")
        kt, vt = args or (str, Any)
        return {
            _convert(kt, k, f"{path}.{k}", {}): _convert(vt, v, f"{path}.{k}", meta)
            for k, v in value.items()
        }
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is float or tp is int:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(
                f"{path}: expected a number{_unit(meta)}, got {type(value).__name__} {value!r}"
            )
        if tp is int and not float(value).is_integer():
            raise ConfigError(f"{path}: expected a whole number, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{path}: must be finite, got {value!r}")
        out = tp(value)
        lo, hi = meta.get("lo"), meta.get("hi")
        if (lo is not None and out < lo) or (hi is not None and out > hi):
            raise ConfigError(f"{path}: {out}{_unit(meta)} is out of range [{lo}, {hi}]")
        return out
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected text, got {type(value).__name__} {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{path}: {value!r} is not one of {', '.join(map(str, choices))}")
        return value
    raise ConfigError(f"{path}: unsupported field type {_type_name(tp)}")


def _unit(meta: dict[str, Any]) -> str:
    return f" ({meta['unit']})" if meta.get("unit") else ""


def load(cls: type[T], data: Any, path: str = "") -> T:
    """Build config dataclass ``cls`` from ``data`` (a mapping), strictly.

    Raises
    ------
    ConfigError
        On an unknown key, a missing required key, a wrong type or an out-of-range value;
        the message starts with the key's path.
    """
    where = path or cls.__name__
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of keys, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        known = ", ".join(sorted(fields))
        raise ConfigError(
            f"{(path + '.') if path else ''}{unknown[0]}: unknown key (known keys: {known})"
        )
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        key_path = f"{path}.{name}" if path else name
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], key_path, dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key_path}: required key is missing")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{where}: {exc}") from exc


def describe(cls: type[Any], prefix: str = "") -> list[tuple[str, str, str, str]]:
    """List (key path, unit, range/choices, doc) for every field, recursing into nested configs."""
    rows: list[tuple[str, str, str, str]] = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            rows.extend(describe(tp, key + "."))  # type: ignore[arg-type]
            continue
        m = f.metadata
        rng = ""
        if m.get("choices"):
            rng = "|".join(map(str, m["choices"]))
        elif m.get("lo") is not None or m.get("hi") is not None:
            rng = f"[{m.get('lo')}, {m.get('hi')}]"
        rows.append((key, m.get("unit", ""), rng, m.get("doc", "")))
    return rows
