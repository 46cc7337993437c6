"""fit_units: least-squares scale/offset of device units, with standard errors that mean what they say."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError, InputError
from ptzcal.geometry.fit_units import fit_units
from ptzcal.model import UnitMapping


def test_recovers_known_scale_and_offset_within_three_sigma(rng):
    scale, offset, noise = 170.0, -3.5, 0.2  # deg per unit, deg, deg
    x = rng.uniform(-1, 1, 40)
    a = offset + scale * x + rng.normal(0, noise, x.size)
    fit = fit_units(x, a)
    assert fit.direction == 1
    assert abs(fit.scale_deg_per_unit - scale) < 3 * fit.slope_se
    assert abs(fit.offset_deg - offset) < 3 * fit.offset_se
    assert fit.rms_deg == pytest.approx(noise, rel=0.3)
    assert fit.residuals_deg.shape == (40,)
    np.testing.assert_allclose(fit.residuals_deg, a - UnitMapping.from_fit(fit).deg_from_device(x), atol=1e-9)


def test_standard_errors_are_calibrated_over_many_trials(rng):
    # the standard error must match the scatter of the estimates: z-scores with unit spread
    scale, offset, noise = 2.5, 10.0, 0.05
    x = np.linspace(0, 100, 12)
    z_scale, z_offset = [], []
    for _ in range(400):  # 400 tiny fits, vectorization is inside fit_units
        fit = fit_units(x, offset + scale * x + rng.normal(0, noise, x.size))
        z_scale.append((fit.slope_deg_per_unit - scale) / fit.slope_se)
        z_offset.append((fit.offset_deg - offset) / fit.offset_se)
    # t-distribution with 10 dof: sd = sqrt(10/8) = 1.118; 400 trials give about 4 % sampling error
    assert np.std(z_scale) == pytest.approx(1.118, rel=0.12)
    assert np.std(z_offset) == pytest.approx(1.118, rel=0.12)
    assert abs(np.mean(z_scale)) < 0.2


def test_sign_negative_slope_becomes_direction_minus_one(rng):
    x = np.linspace(-1, 1, 9)
    fit = fit_units(x, 5.0 - 45.0 * x + rng.normal(0, 0.01, x.size))
    assert fit.direction == -1 and fit.scale_deg_per_unit == pytest.approx(45.0, abs=0.05)
    m = UnitMapping.from_fit(fit, range=(-1, 1))
    assert m.deg_from_device(1.0) == pytest.approx(-40.0, abs=0.1)
    assert m.standard_errors["scale_deg_per_unit"] == fit.slope_se


def test_exact_data_has_zero_residuals():
    x = np.array([0.0, 1, 2, 3])
    fit = fit_units(x, 1 + 2 * x)
    assert fit.slope_deg_per_unit == pytest.approx(2) and fit.offset_deg == pytest.approx(1)
    assert fit.slope_se == pytest.approx(0, abs=1e-12) and fit.max_abs_deg < 1e-12


def test_bad_input():
    with pytest.raises(InputError, match="at least 3"):
        fit_units([0, 1], [0, 1])
    with pytest.raises(InputError, match="same length"):
        fit_units([0, 1, 2], [0, 1])
    with pytest.raises(InputError, match="finite"):
        fit_units([0, 1, np.nan], [0, 1, 2])
    with pytest.raises(DegenerateDataError, match="all device values are equal"):
        fit_units([0.5, 0.5, 0.5], [1, 2, 3])
    with pytest.raises(DegenerateDataError, match="slope is zero"):
        fit_units([0, 1, 2], [3, 3, 3])
