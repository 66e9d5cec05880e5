"""Construction-time checks for message arrays (shape, dtype, finiteness)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray


def as_array(
    value: Any, shape: tuple[int, ...], name: str, *, finite: bool = True
) -> NDArray[np.float64]:
    """Return ``value`` as a read-only float64 array of ``shape``.

    Parameters
    ----------
    value : array_like
        The field's value.
    shape : tuple of int
        Required shape; ``-1`` matches any length on that axis.
    name : str
        Field name, used in the error message.
    finite : bool
        Reject NaN and infinity when true (the default: an estimate with a NaN is a bug).
    """
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.ndim != len(shape) or any(
        s != -1 and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if finite and not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains a non-finite value: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def as_symmetric(value: Any, k: int, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a read-only symmetric k×k covariance (or information) matrix."""
    arr = as_array(value, (k, k), name)
    # Cheaper than np.allclose, which dominates message construction otherwise.
    if float(np.abs(arr - arr.T).max()) > 1e-12 + 1e-9 * float(np.abs(arr).max()):
        raise ValueError(f"{name}: matrix is not symmetric")
    return arr


def check_finite(value: float, name: str) -> float:
    """Return ``value`` as float, rejecting NaN and infinity with a message naming it."""
    f = float(value)
    if not np.isfinite(f):
        raise ValueError(f"{name}: non-finite value {f}")
    return f


def as_array_stack(value: Any, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    """:func:`as_array` for a stack (N, *shape) of finite values, checked in one pass.

    Returns a read-only float64 copy; its rows (views) are read-only too, so they can be
    handed out as the fields of N messages.
    """
    arr = np.array(value, dtype=np.float64, copy=True)
    if arr.shape[1:] != shape or arr.ndim != len(shape) + 1:
        want = ", ".join(map(str, shape))
        raise ValueError(f"{name}: expected shape (N, {want}), got {arr.shape}")
    # a finite sum means every entry is finite (NaN and ±inf propagate); else look closer
    if not math.isfinite(float(arr.sum())) and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))[0])
        raise ValueError(f"{name}[{bad}]: contains a non-finite value: {arr[bad].tolist()}")
    arr.setflags(write=False)
    return arr


def as_symmetric_stack(value: Any, k: int, name: str) -> NDArray[np.float64]:
    """:func:`as_symmetric` for a stack (N, k, k), same tolerance, checked in one pass."""
    arr = as_array_stack(value, (k, k), name)
    if len(arr) and not (arr == arr.swapaxes(1, 2)).all():  # exactly symmetric: the usual
        asym = np.abs(arr - arr.swapaxes(1, 2)).max(axis=(1, 2))
        bad = asym > 1e-12 + 1e-9 * np.abs(arr).max(axis=(1, 2))
        if bad.any():
            raise ValueError(f"{name}[{int(np.flatnonzero(bad)[0])}]: matrix is not symmetric")
    return arr
