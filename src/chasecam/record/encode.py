"""Bus messages to and from JSON, and the JSON Schema of each message type.

Every message is a frozen dataclass of floats, ints, strings, bools, numpy arrays, nested
dataclasses and tuples of them (:mod:`chasecam.msgs`). :func:`to_plain` turns one into
plain JSON data (arrays as nested lists; a non-finite float as ``null``, since JSON has
none), :func:`from_plain` rebuilds it exactly — Python's ``json`` writes floats with
``repr``, so a float64 survives the round trip bit for bit — and :func:`json_schema`
describes the type for Foxglove, Lichtblick and the ``mcap`` tools.

:func:`dumps` is the writer's fast path: orjson serialises the dataclasses and numpy arrays
natively (NaN and infinities as ``null``, floats as their shortest exact repr), to the
same bytes as ``json.dumps(to_plain(msg))`` with compact separators, 15–20× faster.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from functools import cache
from typing import Any, Union

import numpy as np
import orjson

_NUMBER = {"type": ["number", "null"]}


def _plain(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, bool | int | str) or x is None:
        return x
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f" and not np.all(np.isfinite(x)):
            return _nan_to_none(x.tolist())
        return x.tolist()
    if isinstance(x, tuple | list):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return _plain(x.item())
    if dataclasses.is_dataclass(x):
        return to_plain(x)
    raise TypeError(f"cannot record a {type(x).__name__}")


def _default(x: Any) -> Any:
    if isinstance(x, np.ndarray):  # a non-contiguous view: orjson takes only C order
        return _plain(np.ascontiguousarray(x))
    if isinstance(x, np.generic):
        return _plain(x.item())
    raise TypeError(f"cannot record a {type(x).__name__}")


_OPTS = orjson.OPT_SERIALIZE_NUMPY


def dumps(msg: Any) -> bytes:
    """A message as compact JSON bytes (what the MCAP channels carry)."""
    return orjson.dumps(msg, default=_default, option=_OPTS)


def loads(data: bytes) -> Any:
    """JSON bytes to plain data."""
    return orjson.loads(data)


def to_plain(msg: Any) -> dict[str, Any]:
    """A message as JSON-ready data (field name → value)."""
    return {f: _plain(getattr(msg, f)) for f in _fields(type(msg))}


def _nan_to_none(v: Any) -> Any:
    if isinstance(v, list):
        return [_nan_to_none(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


@cache
def _fields(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_array(tp: Any) -> bool:
    return typing.get_origin(tp) is np.ndarray or tp is np.ndarray


def _optional(tp: Any) -> Any | None:
    """X for ``X | None``, else None."""
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0]
    return None


def _nan(v: Any) -> Any:
    if v is None:
        return math.nan
    if isinstance(v, list):
        return [_nan(x) for x in v]
    return v


def _value(tp: Any, v: Any) -> Any:
    inner = _optional(tp)
    if inner is not None:
        return None if v is None else _value(inner, v)
    if _is_array(tp):
        return np.asarray(_nan(v), dtype=float)
    if tp is float:
        return math.nan if v is None else float(v)
    if typing.get_origin(tp) is tuple:
        (elt, *_rest) = typing.get_args(tp)
        return tuple(_value(elt, x) for x in v)
    if dataclasses.is_dataclass(tp):
        return from_plain(tp, v)  # type: ignore[arg-type]
    return v


def from_plain(cls: type, data: dict[str, Any]) -> Any:
    """Rebuild a message of type ``cls`` from :func:`to_plain`'s output."""
    hints = _hints(cls)
    kwargs = {f: _value(hints[f], data[f]) for f in _fields(cls) if f in data}
    return cls(**kwargs)


def _schema_of(tp: Any, defs: dict[str, Any]) -> dict[str, Any]:
    inner = _optional(tp)
    if inner is not None:
        s = _schema_of(inner, defs)
        return {"anyOf": [s, {"type": "null"}]}
    if _is_array(tp):
        return {
            "type": "array",
            "description": "numpy array, nested lists; null is a non-finite value",
            "items": {"anyOf": [_NUMBER, {"type": "array"}]},
        }
    if tp is float:
        return dict(_NUMBER)
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer"}
    if tp is str:
        return {"type": "string"}
    if typing.get_origin(tp) is tuple:
        (elt, *_rest) = typing.get_args(tp)
        return {"type": "array", "items": _schema_of(elt, defs)}
    if dataclasses.is_dataclass(tp):
        name = tp.__name__  # type: ignore[union-attr]
        if name not in defs:
            defs[name] = {}
            defs[name] = _object_schema(tp, defs)  # type: ignore[arg-type]
        return {"$ref": f"#/$defs/{name}"}
    return {}


def _object_schema(cls: type, defs: dict[str, Any]) -> dict[str, Any]:
    hints = _hints(cls)
    doc = (cls.__doc__ or "").strip().splitlines()
    props = {f: _schema_of(hints[f], defs) for f in _fields(cls)}
    return {
        "type": "object",
        "title": cls.__name__,
        "description": doc[0] if doc else "",
        "properties": props,
        "required": list(props),
    }


@cache
def json_schema(cls: type) -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of a message type, nested types under ``$defs``."""
    defs: dict[str, Any] = {}
    schema = _object_schema(cls, defs)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    if defs:
        schema["$defs"] = defs
    return schema
