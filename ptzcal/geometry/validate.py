"""Argument checks shared by the geometry modules.

Each check raises :class:`ptzcal.errors.InputError` that says what it expected and what it got,
for example ``image points must have shape (N, 2) with N >= 6, got (5, 2)``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .limits import MAX_IMAGE_SIDE_PX


def as_points(a, dim: int, name: str, min_count: int = 1) -> np.ndarray:
    """Return ``a`` as a finite float64 array of shape (N, dim) with N >= ``min_count``.

    >>> as_points([[1, 2], [3, 4]], 2, "image points").shape
    (2, 2)
    """
    arr = as_float_array(a, name)
    if arr.ndim == 1 and arr.size == dim:
        arr = arr.reshape(1, dim)
    if arr.ndim != 2 or arr.shape[1] != dim or arr.shape[0] < min_count:
        raise InputError(
            f"{name} must have shape (N, {dim}) with N >= {min_count}, got {tuple(arr.shape)}")
    check_finite(arr, name)
    return arr


def as_float_array(a, name: str) -> np.ndarray:
    """``a`` as a float64 array (any shape), else InputError saying what it was: strings, None, ragged
    lists, complex numbers and other non-numbers are refused (numpy would raise, warn or make NaN).

    >>> as_float_array([["1", "2"]], "pixels")
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: pixels must be numbers, got str
    """
    if a is None or isinstance(a, (str, bytes, dict, set)):
        raise InputError(f"{name} must be numbers, got {type(a).__name__}")
    try:
        raw = np.asarray(a)
    except (TypeError, ValueError):  # ragged nested lists
        raise InputError(f"{name} must be numbers in a regular array, got a ragged sequence {_short(a)}") from None
    kind = raw.dtype.kind
    if kind == "c":
        raise InputError(f"{name} must be real numbers, got complex values")
    if kind in "USV":
        raise InputError(f"{name} must be numbers, got {'str' if kind in 'US' else str(raw.dtype)}")
    if kind not in "biuf":
        if kind == "O" and any(v is None for v in raw.flat):
            raise InputError(f"{name} must be numbers, got None")
        try:
            arr = raw.astype(np.float64)
        except (TypeError, ValueError):
            what = type(raw.flat[0]).__name__ if raw.size else str(raw.dtype)
            raise InputError(f"{name} must be numbers, got {what}") from None
        if kind == "O" and any(isinstance(v, (complex, np.complexfloating)) for v in raw.flat):
            raise InputError(f"{name} must be real numbers, got complex values")
        return arr
    return raw.astype(np.float64, copy=False)


def _short(a) -> str:
    text = repr(a)
    return text if len(text) <= 60 else text[:57] + "..."


def as_finite(a, name: str) -> np.ndarray:
    """``a`` as a finite float64 array of any shape (angles, poses, limits), else InputError.

    >>> as_finite([0.5, float("inf")], "pan")
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: pan must be finite, got inf
    """
    arr = as_float_array(a, name)
    bad = ~np.isfinite(arr)
    if bad.any():
        raise InputError(f"{name} must be finite, got {arr[bad].flat[0]}")
    return arr


def as_positive(x, name: str, unit: str = "") -> float:
    """A positive finite scalar as a float, else InputError (``unit`` ends the message: "a positive number of px").

    >>> as_positive("2", "threshold")
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: threshold must be a positive number, got '2'
    """
    v = float("nan")
    try:
        ok = not isinstance(x, (bool, np.bool_, str, bytes)) and np.ndim(x) == 0
        if ok:
            v = float(x)
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not (ok and np.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive number{' of ' + unit if unit else ''}, got {x!r}")
    return v


def as_count(x, name: str, minimum: int = 1) -> int:
    """An integer >= ``minimum`` (ints, or floats with an integer value), else InputError."""
    try:
        ok = not isinstance(x, (bool, np.bool_, str, bytes)) and np.ndim(x) == 0 and float(x) == int(x) \
            and int(x) >= minimum
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError(f"{name} must be an integer >= {minimum}, got {x!r}")
    return int(x)


def as_choice(value, choices, name: str) -> str:
    """``value`` if it is one of the strings ``choices``, else InputError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


def as_rng(rng) -> np.random.Generator:
    """``np.random.default_rng(rng)`` for a seed, a Generator or None, else InputError."""
    if isinstance(rng, np.random.Generator):
        return rng
    try:
        if isinstance(rng, (bool, float, str, bytes, dict)):
            raise TypeError
        return np.random.default_rng(rng)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"the random seed must be None, a non-negative integer or a numpy Generator, "
                         f"got {_short(rng)}") from None


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise InputError naming the first non-finite entry of ``arr``.

    >>> check_finite(np.array([[1.0, 2.0], [np.nan, 0.0]]), "pixels")
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: pixels contain a non-finite value (nan) at row 1
    """
    arr = as_float_array(arr, name)
    bad = ~np.isfinite(arr)
    if bad.any():
        if arr.ndim == 0:
            raise InputError(f"{name} contain a non-finite value ({arr})")
        idx = np.argwhere(bad)[0]
        raise InputError(f"{name} contain a non-finite value ({arr[tuple(idx)]}) at row {int(idx[0])}")


#: the largest image side (px) :func:`as_image_size` accepts
MAX_IMAGE_SIDE = MAX_IMAGE_SIDE_PX  # (geometry/limits.py)


def as_image_size(size, name: str = "image size") -> tuple[int, int]:
    """``(width, height)`` in pixels as two positive integers, else InputError.

    >>> as_image_size((640.0, 480))
    (640, 480)
    """
    try:
        w, h = size
        ok = not isinstance(w, bool) and not isinstance(h, bool) and int(w) == w and int(h) == h and w > 0 and h > 0 \
            and w <= MAX_IMAGE_SIDE and h <= MAX_IMAGE_SIDE
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError(f"{name} must be (width, height) in pixels, two positive integers (at most "
                         f"{MAX_IMAGE_SIDE:g}), got {size!r}")
    return int(w), int(h)


def as_matrix(a, shape: tuple[int, ...], name: str, allow_stack: bool = False) -> np.ndarray:
    """Return ``a`` as a finite float64 array of ``shape`` (or a stack (N, *shape) if allowed).

    >>> as_matrix(np.zeros((5, 3, 4)), (3, 4), "camera matrix", allow_stack=True).shape
    (5, 3, 4)
    """
    arr = as_float_array(a, name)
    ok = arr.shape == shape or (allow_stack and arr.ndim == len(shape) + 1 and arr.shape[1:] == shape)
    if not ok:
        want = f"{shape}" + (f" or (N, {', '.join(map(str, shape))})" if allow_stack else "")
        raise InputError(f"{name} must have shape {want}, got {tuple(arr.shape)}")
    check_finite(arr, name)
    return arr


def finite_number(v, key: str) -> float:
    """``v`` as a float: InputError (naming ``key``) unless a finite real number (not a bool, a string, 10**400)."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise InputError(f"must be a number, got {v!r:.40}", key=key)
    try:
        f = float(v)
    except OverflowError:  # an integer beyond the float64 range
        raise InputError(f"must be finite, got an integer of {len(str(abs(v)))} digits", key=key) from None
    if not np.isfinite(f):
        raise InputError(f"must be finite, got {v!r}", key=key)
    return f
