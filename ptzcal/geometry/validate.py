"""Argument checks shared by the geometry modules.

Each check raises :class:`ptzcal.errors.InputError` that says what it expected and what it got,
for example ``image points must have shape (N, 2) with N >= 6, got (5, 2)``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def as_points(a, dim: int, name: str, min_count: int = 1) -> np.ndarray:
    """Return ``a`` as a finite float64 array of shape (N, dim) with N >= ``min_count``.

    >>> as_points([[1, 2], [3, 4]], 2, "image points").shape
    (2, 2)
    """
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.size == dim:
        arr = arr.reshape(1, dim)
    if arr.ndim != 2 or arr.shape[1] != dim or arr.shape[0] < min_count:
        raise InputError(
            f"{name} must have shape (N, {dim}) with N >= {min_count}, got {tuple(arr.shape)}")
    check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise InputError naming the first non-finite entry of ``arr``.

    >>> check_finite(np.array([[1.0, 2.0], [np.nan, 0.0]]), "pixels")
    Traceback (most recent call last):
    ...
    ptzcal.errors.InputError: pixels contain a non-finite value (nan) at row 1
    """
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        row = int(idx[0]) if arr.ndim > 1 else int(idx[0])
        raise InputError(f"{name} contain a non-finite value ({arr[tuple(idx)]}) at row {row}")


def as_image_size(size, name: str = "image size") -> tuple[int, int]:
    """``(width, height)`` in pixels as two positive integers, else InputError.

    >>> as_image_size((640.0, 480))
    (640, 480)
    """
    try:
        w, h = size
        ok = not isinstance(w, bool) and not isinstance(h, bool) and int(w) == w and int(h) == h and w > 0 and h > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{name} must be (width, height) in pixels, two positive integers, got {size!r}")
    return int(w), int(h)


def as_matrix(a, shape: tuple[int, ...], name: str, allow_stack: bool = False) -> np.ndarray:
    """Return ``a`` as a finite float64 array of ``shape`` (or a stack (N, *shape) if allowed).

    >>> as_matrix(np.zeros((5, 3, 4)), (3, 4), "camera matrix", allow_stack=True).shape
    (5, 3, 4)
    """
    arr = np.asarray(a, dtype=np.float64)
    ok = arr.shape == shape or (allow_stack and arr.ndim == len(shape) + 1 and arr.shape[1:] == shape)
    if not ok:
        want = f"{shape}" + (f" or (N, {', '.join(map(str, shape))})" if allow_stack else "")
        raise InputError(f"{name} must have shape {want}, got {tuple(arr.shape)}")
    check_finite(arr, name)
    return arr
