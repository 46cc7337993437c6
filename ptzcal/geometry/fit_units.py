"""Fit a device-unit mapping: angle_deg = offset_deg + slope * device, by least squares.

Given pairs of commanded device values ``x_i`` and measured angles ``a_i`` (degrees), the ordinary
least-squares line ``a = b + m x`` with the standard errors of the textbook (e.g. Draper & Smith,
"Applied Regression Analysis", ch. 1)::

    m = S_xa / S_xx,  b = mean(a) - m mean(x),  s^2 = sum(r_i^2) / (n - 2),
    se(m) = s / sqrt(S_xx),  se(b) = s sqrt(1/n + mean(x)^2 / S_xx)

The slope's sign becomes the mapping's ``direction`` and its magnitude ``scale_deg_per_unit``
(see :class:`ptzcal.model.UnitMapping`).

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
from ..model import UnitMapping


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

    def mapping(self, range=None) -> UnitMapping:  # noqa: A002 - the schema's key name
        """The :class:`UnitMapping` of this fit (``range`` = device (min, max) or None)."""
        return UnitMapping(scale_deg_per_unit=self.scale_deg_per_unit, offset_deg=self.offset_deg,
                           direction=self.direction, range=range, rms_deg=self.rms_deg,
                           standard_errors={"scale_deg_per_unit": self.slope_se, "offset_deg": self.offset_se})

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
    x = np.asarray(device, dtype=np.float64).ravel()
    a = np.asarray(angle_deg, dtype=np.float64).ravel()
    if x.shape != a.shape:
        raise InputError(f"device values and angles must have the same length, got {x.size} and {a.size}")
    if x.size < 3:
        raise InputError(f"need at least 3 (device, angle) pairs for a fit with standard errors, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(a))):
        raise InputError("device values and angles must be finite")
    xm, am = x.mean(), a.mean()
    dx = x - xm
    sxx = float(dx @ dx)
    if sxx <= 1e-24 * max(1.0, float(np.abs(x).max()) ** 2) * x.size:
        raise DegenerateDataError(f"all device values are equal ({x[0]:g}): the scale is undetermined")
    slope = float(dx @ (a - am)) / sxx
    if slope == 0:
        raise DegenerateDataError("the fitted slope is zero: the angle does not change with the device value")
    offset = float(am - slope * xm)
    r = a - (offset + slope * x)
    s = float(np.sqrt(r @ r / (x.size - 2)))
    return UnitFit(slope_deg_per_unit=slope, offset_deg=offset, slope_se=s / np.sqrt(sxx),
                   offset_se=s * float(np.sqrt(1.0 / x.size + xm * xm / sxx)), residuals_deg=r,
                   rms_deg=float(np.sqrt(np.mean(r * r))), max_abs_deg=float(np.abs(r).max()), pairs=int(x.size))
