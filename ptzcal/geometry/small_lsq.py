"""A small nonlinear least-squares solver in numpy (Levenberg-Marquardt), for problems of a few parameters.

``ptzcal pan`` fits 1 to 4 parameters (pan, tilt, roll, focal length) to a few thousand residuals:
``scipy.optimize.least_squares`` does that well but importing ``scipy.optimize`` costs 0.4 to 0.9 s of a
whole ``pan`` run that otherwise takes about 0.5 s. This module does the same job for small problems with the
same interface subset: :func:`least_squares` ``(fun, x0, loss, f_scale, kwargs)`` returning an object with
``x``, ``fun`` (residuals at x), ``jac`` (their Jacobian at x), ``cost``, ``nfev``, ``status``.

Method: Levenberg-Marquardt with Marquardt's diagonal scaling (``x_scale="jac"`` in scipy's terms) on the
normal equations ``(J^T W J + lambda diag(J^T W J)) dx = -J^T W r``; the Jacobian by forward differences
with scipy's step ``h = sqrt(eps) max(1, |x|)`` (its ``2-point`` scheme). A robust ``soft_l1`` loss
``rho(z) = 2 (sqrt(1 + z) - 1)``, ``z = (r / f_scale)^2`` per residual, is minimised by iteratively
reweighted least squares: the weights ``W = rho'(z) = 1 / sqrt(1 + z)`` of the current residuals enter each
step, and a step is accepted only when it lowers the robust cost ``0.5 f_scale^2 sum rho(z)``. Its stationary
points are those of scipy's ``loss="soft_l1"``: ``sum rho'(z_i) r_i dr_i/dx = 0``.

Example
-------
>>> import numpy as np
>>> t = np.linspace(0, 1, 50)
>>> y = 2.0 * np.exp(-1.5 * t)
>>> res = least_squares(lambda p: p[0] * np.exp(-p[1] * t) - y, [1.0, 1.0])
>>> np.round(res.x, 9).tolist()
[2.0, 1.5]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LOSSES = ("linear", "soft_l1")
_EPS_STEP = np.sqrt(np.finfo(np.float64).eps)


@dataclass
class Result:
    """The solution ``x``, residuals ``fun`` and Jacobian ``jac`` at x, robust ``cost``, evaluations, status
    (1: converged on the gradient / step / cost tolerances, 0: stopped at ``max_nfev``)."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    cost: float
    nfev: int
    status: int
    success: bool


def _weights(r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    if loss == "linear":
        return np.ones_like(r)
    return 1.0 / np.sqrt(1.0 + (r / f_scale) ** 2)


def _cost(r: np.ndarray, loss: str, f_scale: float) -> float:
    if loss == "linear":
        return 0.5 * float(r @ r)
    z = (r / f_scale) ** 2
    return float(f_scale ** 2 * np.sum(np.sqrt(1.0 + z) - 1.0))


def jacobian(fun, x: np.ndarray, f0: np.ndarray) -> np.ndarray:
    """Forward-difference Jacobian (m, n) of ``fun`` at ``x`` (residuals ``f0`` there), scipy's ``2-point`` step."""
    J = np.empty((f0.size, x.size))
    for k in range(x.size):  # one column per parameter (a handful)
        h = _EPS_STEP * max(1.0, abs(x[k])) * (1.0 if x[k] >= 0 else -1.0)
        xk = x.copy()
        xk[k] += h
        J[:, k] = (fun(xk) - f0) / (xk[k] - x[k])
    return J


def median(values) -> float:
    """``np.median`` of a 1-D array (the mean of the two middle values when their number is even), without the
    import of ``numpy.ma`` that ``np.median`` and ``np.percentile`` trigger (about 12 ms of a 0.5 s ``pan`` run).

    >>> median([3.0, 1.0, 2.0, 10.0])
    2.5
    """
    a = np.asarray(values, dtype=np.float64).ravel()
    if a.size == 0:
        return float("nan")
    k = (a.size - 1) // 2
    part = np.partition(a, [k, a.size // 2])
    return float((part[k] + part[a.size // 2]) / 2.0)


def percentile(values, q, axis: int = 0) -> np.ndarray:
    """``np.percentile(values, q, axis)`` with its default linear interpolation (``q`` in percent, a sequence),
    without the import of ``numpy.ma``; shape ``(len(q), ...)``.

    >>> percentile(np.arange(11.0), [5, 50]).tolist()
    [0.5, 5.0]
    """
    a = np.sort(np.asarray(values, dtype=np.float64), axis=axis)
    pos = np.asarray(q, dtype=np.float64) / 100.0 * (a.shape[axis] - 1)
    lo = np.floor(pos).astype(np.intp)
    hi = np.minimum(lo + 1, a.shape[axis] - 1)
    w = (pos - lo).reshape((-1,) + (1,) * (a.ndim - 1))
    a = np.moveaxis(a, axis, 0)
    diff = a[hi] - a[lo]
    return np.where(w >= 0.5, a[hi] - diff * (1.0 - w), a[lo] + diff * w)  # numpy's own interpolation


def least_squares(fun, x0, loss: str = "linear", f_scale: float = 1.0, kwargs: dict | None = None,
                  max_nfev: int | None = None, ftol: float = 1e-12, xtol: float = 1e-12, gtol: float = 1e-12,
                  **_ignored) -> Result:
    """Minimise ``sum rho(fun(x)^2)`` from ``x0`` (n,) by Levenberg-Marquardt (module docstring).

    ``fun(x, **kwargs)`` returns the residuals (m,), m >= n. ``loss``: ``linear`` or ``soft_l1`` with scale
    ``f_scale`` (residual units). Converged when the relative reduction of the cost is below ``ftol``, the step
    below ``xtol (xtol + |x|)`` or the scaled gradient below ``gtol``. Extra keyword arguments of scipy's
    function (``x_scale``, ``method``) are accepted and ignored: the scaling is always Marquardt's.
    """
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
    kw = kwargs or {}

    def f(x):
        return np.asarray(fun(x, **kw), dtype=np.float64).ravel()

    x = np.array(x0, dtype=np.float64).ravel()
    max_nfev = max_nfev or 100 * (x.size + 1)
    r = f(x)
    cost = _cost(r, loss, f_scale)
    nfev, lam, status = 1, None, 0
    while nfev < max_nfev:
        J = jacobian(f, x, r)
        nfev += x.size
        w = _weights(r, loss, f_scale)
        A = J.T @ (J * w[:, None])
        g = J.T @ (w * r)
        d = np.maximum(np.diag(A), 1e-300)
        if np.max(np.abs(g) / np.sqrt(d)) <= gtol * max(np.sqrt(2 * cost), 1e-300):
            status = 1
            break
        lam = 1e-3 if lam is None else lam
        improved = False
        while nfev < max_nfev:
            try:
                dx = np.linalg.solve(A + lam * np.diag(d), -g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = x + dx
            r_new = f(x_new)
            nfev += 1
            c_new = _cost(r_new, loss, f_scale) if np.all(np.isfinite(r_new)) else np.inf
            if c_new < cost:
                improved = True
                break
            lam *= 4.0
            if lam > 1e16:
                break
        if not improved:
            status = 1  # no step lowers the cost: a (local) minimum to working precision
            break
        small_step = np.linalg.norm(dx) <= xtol * (xtol + np.linalg.norm(x))
        small_cost = cost - c_new <= ftol * cost
        x, r, cost = x_new, r_new, c_new
        lam = max(lam / 3.0, 1e-12)
        if small_step or small_cost:
            status = 1
            break
    J = jacobian(f, x, r)
    return Result(x=x, fun=r, jac=J, cost=cost, nfev=nfev + x.size, status=status, success=status == 1)


__all__ = ["LOSSES", "Result", "jacobian", "least_squares", "median", "percentile"]
