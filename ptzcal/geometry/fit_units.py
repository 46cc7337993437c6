"""Fit a device-unit mapping: angle_deg = offset_deg + slope * device, by least squares.

Given pairs of commanded device values ``x_i`` and measured angles ``a_i`` (degrees), the ordinary
least-squares line ``a = b + m x`` with the standard errors of the textbook (e.g. Draper & Smith,
"Applied Regression Analysis", ch. 1)::

    m = S_xa / S_xx,  b = mean(a) - m mean(x),  s^2 = sum(r_i^2) / (n - 2),
    se(m) = s / sqrt(S_xx),  se(b) = s sqrt(1/n + mean(x)^2 / S_xx)

The slope's sign becomes the mapping's ``direction`` and its magnitude ``scale_deg_per_unit``
(``ptzcal.model.UnitMapping.from_fit(fit)`` makes the model's mapping; geometry does not import the model).

Example
-------
>>> import numpy as np
>>> x = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
>>> fit = fit_units(x, 3.0 - 170.0 * x + np.array([0.01, -0.02, 0.0, 0.02, -0.01]))
>>> round(fit.scale_deg_per_unit, 2), fit.direction, round(fit.offset_deg, 2)
(170.0, -1, 3.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateDataError, InputError
from .validate import as_float_array


@dataclass(frozen=True)
class UnitFit:
    """Least-squares device-unit fit. Angles and their errors in degrees, slope in degrees per unit."""

    slope_deg_per_unit: float
    offset_deg: float
    slope_se: float
    offset_se: float
    residuals_deg: np.ndarray
    rms_deg: float
    max_abs_deg: float
    pairs: int

    @property
    def scale_deg_per_unit(self) -> float:
        return abs(self.slope_deg_per_unit)

    @property
    def direction(self) -> int:
        return 1 if self.slope_deg_per_unit > 0 else -1

    def as_dict(self) -> dict:
        return {"scale_deg_per_unit": self.scale_deg_per_unit, "direction": self.direction,
                "offset_deg": self.offset_deg,
                "standard_errors": {"scale_deg_per_unit": self.slope_se, "offset_deg": self.offset_se},
                "pairs": self.pairs, "rms_deg": self.rms_deg, "max_abs_residual_deg": self.max_abs_deg,
                "residuals_deg": self.residuals_deg.tolist()}


def fit_units(device, angle_deg) -> UnitFit:
    """Least-squares ``angle_deg = offset_deg + slope * device`` from (N,) arrays, N >= 3.

    Raises InputError for mismatched/non-finite input and DegenerateDataError when all device
    values are equal or the fitted slope is zero.
    """
    x = as_float_array(device, "device values").ravel()
    a = as_float_array(angle_deg, "angles").ravel()
    if x.shape != a.shape:
        raise InputError(f"device values and angles must have the same length, got {x.size} and {a.size}")
    if x.size < 3:
        raise InputError(f"need at least 3 (device, angle) pairs for a fit with standard errors, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(a))):
        raise InputError("device values and angles must be finite")
    # centred and scaled by powers of two (exact), so that squares neither overflow (1e300) nor underflow (1e-300)
    xm, am = _mean(x), _mean(a)
    with np.errstate(over="ignore", invalid="ignore"):
        cx, ca = x - xm, a - am
    if not (np.isfinite(cx).all() and np.isfinite(ca).all()):
        raise InputError(f"device values (up to {np.abs(x).max():g}) and angles (up to {np.abs(a).max():g} deg) are "
                         "too large: their spread overflows float64; give them in sensible units")
    ex, ea = _scale_exponent(cx), _scale_exponent(ca)
    dx, da = np.ldexp(cx, -ex), np.ldexp(ca, -ea)
    sxx = float(dx @ dx)
    if sxx == 0 or np.abs(x - xm).max() <= 1e-12 * float(np.abs(x).max()):
        raise DegenerateDataError(f"all device values are equal ({x[0]:g}): the scale is undetermined")
    slope_s = float(dx @ da) / sxx  # slope = slope_s 2^(ea - ex)
    if slope_s == 0:
        raise DegenerateDataError("the fitted slope is zero: the angle does not change with the device value")
    r_s = da - slope_s * dx  # residuals / 2^ea
    s_s = float(np.sqrt(r_s @ r_s / (x.size - 2)))
    with np.errstate(over="ignore", under="ignore"):
        slope = float(np.ldexp(slope_s, ea - ex))
        offset = float(am - slope * xm)
        r = np.ldexp(r_s, ea)
        slope_se = float(np.ldexp(s_s / np.sqrt(sxx), ea - ex))
        offset_se = float(np.ldexp(s_s, ea) * np.sqrt(1.0 / x.size + (np.ldexp(xm, -ex)) ** 2 / sxx))
    values = (slope, offset, slope_se, offset_se)
    if not (np.all(np.isfinite(values)) and np.isfinite(r).all() and slope != 0):
        raise InputError(f"device values (up to {np.abs(x).max():g}) and angles (up to {np.abs(a).max():g} deg) give a "
                         "slope or offset beyond float64: give them in sensible units")
    return UnitFit(slope_deg_per_unit=slope, offset_deg=offset, slope_se=slope_se, offset_se=offset_se,
                   residuals_deg=r, rms_deg=float(np.ldexp(np.sqrt(np.mean(r_s * r_s)), ea)),
                   max_abs_deg=float(np.abs(r).max()), pairs=int(x.size))


def _mean(v: np.ndarray) -> float:
    """Mean without overflow: of v / 2^e, times 2^e."""
    e = _scale_exponent(v)
    return float(np.ldexp(np.mean(np.ldexp(v, -e)), e))


def _scale_exponent(v: np.ndarray) -> int:
    """e with max |v| / 2^e in [0.5, 1) (0 for all zeros)."""
    m = float(np.abs(v).max())
    return int(np.frexp(m)[1]) if m > 0 else 0
