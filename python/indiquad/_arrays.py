"""Argument checking shared by the public dataclasses (shape, dtype, finiteness)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ArgumentTypeError, IndiquadError, NonFiniteParameterError, OutOfRangeError, ShapeError

_NUMERIC_KINDS = "iuf"


def error(cls: type[IndiquadError], name: str, message: str, value: object = None) -> IndiquadError:
    """An exception of class ``cls`` for argument ``name`` with ``param``/``value`` set."""
    err = cls(f"{name}: {message}")
    err.param, err.value = name, value
    return err


def as_array(name: str, value: Any, shape: tuple[int, ...], *, finite: bool = False) -> np.ndarray:
    """Returns ``value`` as a read-only float64 array of exactly ``shape``.

    Integers are converted; complex, object, string and boolean data are refused with
    :class:`ShapeError` naming ``name``. With ``finite=True`` NaN/inf raise
    :class:`NonFiniteParameterError`.
    """
    try:
        raw = np.asarray(value)
    except Exception as exc:  # noqa: BLE001 - anything numpy cannot take
        raise error(ShapeError, name, f"cannot convert to an array ({exc})") from None
    if raw.dtype.kind not in _NUMERIC_KINDS:
        raise error(ShapeError, name, f"expected real numbers, got dtype {raw.dtype}")
    if raw.shape != shape:
        raise error(ShapeError, name, f"expected shape {shape}, got {raw.shape}")
    arr = np.array(raw, dtype=np.float64, copy=True)
    if finite and not np.all(np.isfinite(arr)):
        raise error(NonFiniteParameterError, name, f"must be finite, got {arr.tolist()}", arr.tolist())
    arr.setflags(write=False)
    return arr


def as_float(name: str, value: Any, *, finite: bool = False) -> float:
    """Returns ``value`` as a float; refuses bools, complex, strings and non-numbers."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(ArgumentTypeError, name, f"expected a real number, got {type(value).__name__} {value!r}", value)
    x = float(value)
    if finite and not math.isfinite(x):
        raise error(NonFiniteParameterError, name, f"must be finite, got {x}", x)
    return x


def as_int(name: str, value: Any, lo: int, hi: int) -> int:
    """Returns an int within [lo, hi]; refuses bools and floats."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise error(ArgumentTypeError, name, f"expected an integer, got {type(value).__name__} {value!r}", value)
    if not lo <= int(value) <= hi:
        raise error(OutOfRangeError, name, f"must be in [{lo}, {hi}], got {value}", int(value))
    return int(value)


def require_type(name: str, value: Any, cls: type) -> None:
    """Raises :class:`ArgumentTypeError` unless ``value`` is a ``cls``."""
    if not isinstance(value, cls):
        raise error(ArgumentTypeError, name, f"expected {cls.__name__}, got {type(value).__name__}", value)
