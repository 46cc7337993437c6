"""Hypothesis strategies for cameras and poses (radians inside)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from ptzcal.geometry.camera import Intrinsics


@st.composite
def intrinsics(draw, skew: bool = False, square: bool = False):
    """Plausible pinhole intrinsics: f 300..5000 px, principal point near the centre of a 640..4000 image."""
    w = draw(st.integers(640, 4000))
    h = draw(st.integers(480, 3000))
    fx = draw(st.floats(300, 5000))
    fy = fx if square else fx * draw(st.floats(0.9, 1.1))
    ox = (w - 1) / 2 + draw(st.floats(-0.05, 0.05)) * w
    oy = (h - 1) / 2 + draw(st.floats(-0.05, 0.05)) * h
    s = draw(st.floats(-0.02, 0.02)) * fx if skew else 0.0
    return Intrinsics(fx=fx, fy=fy, ox=ox, oy=oy, skew=s, image_width=w, image_height=h)


def angles_deg(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def pan_tilt(draw, max_tilt_deg: float = 80.0):
    """A head pose (pan, tilt) in radians: pan across +-180, tilt within +-max_tilt_deg."""
    pan = np.radians(draw(angles_deg(-180, 180)))
    tilt = np.radians(draw(angles_deg(-max_tilt_deg, max_tilt_deg)))
    return float(pan), float(tilt)


@st.composite
def rotations(draw):
    """A uniformly spread rotation matrix from a random unit quaternion."""
    q = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    n = np.linalg.norm(q)
    if n < 1e-3:
        q, n = np.array([1.0, 0, 0, 0]), 1.0
    w, x, y, z = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def unit_mappings(draw):
    """A device-unit mapping: scale 0.01..1000 deg per unit, offset +-180 deg, either direction."""
    from ptzcal.model import UnitMapping

    return UnitMapping(scale_deg_per_unit=draw(st.floats(0.01, 1000)), offset_deg=draw(st.floats(-180, 180)),
                       direction=draw(st.sampled_from([1, -1])))


# --------------------------------------------------------------------------------------------------
# bad inputs for the API hardening properties (tests/geometry/test_hardening_*.py)
# --------------------------------------------------------------------------------------------------

#: special floats: NaN, infinities, huge and tiny magnitudes, zeros of both signs
SPECIAL_FLOATS = (np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300, -1e-300, 0.0, -0.0, 1e150)


def any_floats():
    """Any float64, with the special values above drawn often."""
    return st.one_of(st.sampled_from(SPECIAL_FLOATS), st.floats(allow_nan=True, allow_infinity=True, width=64))


def float_arrays(shape, special: bool = True, lo: float = -1e4, hi: float = 1e4):
    """float64 arrays of ``shape`` (a tuple or a strategy of tuples): plausible values in [lo, hi], and with
    ``special`` a few entries replaced by NaN, inf, huge or tiny values."""
    from hypothesis.extra.numpy import arrays

    shapes = shape if isinstance(shape, st.SearchStrategy) else st.just(tuple(shape))

    @st.composite
    def build(draw):
        shp = draw(shapes)
        a = draw(arrays(np.float64, shp, elements=st.floats(lo, hi, allow_nan=False, allow_infinity=False)))
        if special and a.size and draw(st.booleans()):
            flat = a.reshape(-1)
            for _ in range(draw(st.integers(1, 3))):
                flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from(SPECIAL_FLOATS))
        return a

    return build()


def odd_shapes(max_dims: int = 3, max_side: int = 7):
    """Array shapes with 0 to ``max_dims`` axes, sides 0..max_side (empty arrays included)."""
    return st.lists(st.integers(0, max_side), min_size=0, max_size=max_dims).map(tuple)


def junk():
    """Values that are not what any API function expects: None, strings, bools, ints, dicts, ragged and
    nested lists, object and complex arrays, special floats, arrays of odd shapes."""
    return st.one_of(
        st.none(),
        st.text(max_size=5),
        st.booleans(),
        st.integers(-10, 10),
        st.sampled_from(SPECIAL_FLOATS),
        st.just({}),
        st.just({"a": 1}),
        st.just([[1.0, 2.0], [3.0]]),          # ragged
        st.just([["a", "b"], ["c", "d"]]),
        st.just([None, None]),
        st.just(np.array([object(), object()], dtype=object)),
        st.just(np.array([[1 + 2j, 3j]] * 8)),
        st.just(np.array(["1", "2", "3"])),
        float_arrays(odd_shapes()),
    )


def points(n, dim: int, lo: float = -1e3, hi: float = 1e3, special: bool = False):
    """float64 point arrays (n, dim), n an int or a strategy of ints."""
    ns = n if isinstance(n, st.SearchStrategy) else st.just(n)
    return float_arrays(ns.map(lambda k: (k, dim)), special=special, lo=lo, hi=hi)


def call_api(fn, *args, **kwargs):
    """Call an API function under the error contract: return ``(result, None)``, or ``(None, error)`` when it
    raised one of ptzcal's own errors (with a message). Any other exception propagates (the test fails
    with its traceback); any warning other than a PtzcalWarning fails the test."""
    import warnings

    import pytest

    from ptzcal.errors import PtzcalError, PtzcalWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result, error = fn(*args, **kwargs), None
        except PtzcalError as exc:
            result, error = None, exc
    stray = [w for w in caught if not issubclass(w.category, PtzcalWarning)]
    if stray:
        pytest.fail(f"{getattr(fn, '__name__', fn)} issued a {stray[0].category.__name__} that is not a "
                    f"PtzcalWarning: {stray[0].message}")
    if error is not None:
        assert len(error.reason) >= 10, f"error message too short to say what was wrong: {error!r}"
    return result, error


def with_junk_argument(data, args, kwargs, skip=()):
    """Copies of ``args`` / ``kwargs`` with one argument (an index or a keyword, not in ``skip``) replaced by
    a :func:`junk` value, both drawn from hypothesis' ``data``."""
    args, kwargs = list(args), dict(kwargs)
    slots = [k for k in list(range(len(args))) + list(kwargs) if k not in skip]
    slot = data.draw(st.sampled_from(slots), label="argument")
    bad = data.draw(junk(), label="junk")
    if isinstance(slot, int):
        args[slot] = bad
    else:
        kwargs[slot] = bad
    return args, kwargs
