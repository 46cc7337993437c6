"""The numpy Levenberg-Marquardt solver against known minima and against scipy.optimize.least_squares."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.geometry.small_lsq import least_squares


def test_exact_fit_is_found():
    t = np.linspace(0, 2, 80)
    y = 3.0 * np.sin(1.7 * t + 0.3)
    res = least_squares(lambda p: p[0] * np.sin(p[1] * t + p[2]) - y, [2.5, 1.5, 0.2])
    np.testing.assert_allclose(res.x, [3.0, 1.7, 0.3], atol=1e-9)
    assert res.success and res.cost < 1e-20 and res.jac.shape == (80, 3)


@pytest.mark.parametrize("loss", ["linear", "soft_l1"])
def test_same_minimum_and_jacobian_as_scipy(rng, loss):
    from scipy.optimize import least_squares as scipy_lsq

    t = np.linspace(-1, 1, 300)
    y = 1.2 * np.exp(0.8 * t) + 0.3 * t ** 2 + rng.normal(0, 0.05, t.size)
    y[::17] += rng.normal(0, 2.0, y[::17].size)                      # outliers for the robust loss

    def fun(p, sel=slice(None)):
        return (p[0] * np.exp(p[1] * t) + p[2] * t ** 2 - y)[sel]

    ours = least_squares(fun, [1.0, 0.5, 0.0], loss=loss, f_scale=0.1)
    ref = scipy_lsq(fun, [1.0, 0.5, 0.0], loss=loss, f_scale=0.1, x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    np.testing.assert_allclose(ours.x, ref.x, rtol=0, atol=1e-8)
    if loss == "linear":  # scipy returns the loss-scaled Jacobian for a robust loss; ours is always the raw one
        np.testing.assert_allclose(ours.jac, ref.jac, rtol=1e-5, atol=1e-7)
    sel = np.abs(ours.fun) < 0.3                                       # kwargs reach the function
    assert least_squares(fun, ours.x, kwargs={"sel": sel}).fun.size == sel.sum()


def test_unknown_loss_is_refused():
    with pytest.raises(ValueError, match="loss must be one of"):
        least_squares(lambda p: p, [1.0], loss="huber")


def test_a_step_to_non_finite_residuals_is_rejected():
    # sqrt(p) - 2 from p = 0.01: a full Gauss-Newton step overshoots to negative p (NaN); damping must recover
    res = least_squares(lambda p: np.sqrt(p) - 2.0, [0.01])
    assert res.x[0] == pytest.approx(4.0, abs=1e-9)


def test_median_and_percentile_equal_numpys():
    from ptzcal.geometry.small_lsq import median, percentile

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 10, 11, 1001):
        a = rng.normal(size=n)
        assert median(a) == np.median(a)
        b = rng.normal(size=(n, 2))
        assert np.array_equal(percentile(b, [5, 50, 95]), np.percentile(b, [5, 50, 95], axis=0))
    assert np.isnan(median([]))
