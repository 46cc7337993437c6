"""First-order propagation of a camera matrix's covariance through ``decompose`` (issue 11 item 7).

Truth: seeded synthetic rigs (ptzcal.synth.rig). The propagated standard errors are checked three ways:
against Monte Carlo samples of the matrix drawn from its covariance (4000 samples: the sample standard
deviation is good to about 1.1 %, tolerance 6 %), against the spread of ``estimate`` + ``decompose`` over 200
noise realizations (about 5 %, tolerance 15 %), and against ``estimate``'s own standard errors for the parts
both report (the same first-order quantity, to 1e-6).
"""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.geometry.decompose import COVARIANCE_NAMES, decompose, propagate_covariance
from ptzcal.geometry.dlt import estimate
from ptzcal.geometry.rotations import Rz, rotvec_from_rotation
from ptzcal.synth.rig import make_rig

IDX = {k: i for i, k in enumerate(COVARIANCE_NAMES)}


def _estimate(seed=5, noise_px=1.0, n_points=40, free_skew=False, **kw):
    rig = make_rig(seed, n_points=n_points, noise_px=noise_px, **kw)
    return rig, estimate(rig.world, rig.image, free_skew=free_skew)


def _samples(rng, P, cov, n):
    s, U = np.linalg.eigh(cov)
    z = rng.standard_normal((n, 12)) * np.sqrt(np.clip(s, 0, None))
    return (P.reshape(12) + z @ U.T).reshape(n, 3, 4)


def _spread(d, d0) -> np.ndarray:
    """Sample standard deviations (17,) of a stack decomposition ``d`` around ``d0``, in COVARIANCE_NAMES order."""
    ang = [np.angle(np.exp(1j * (getattr(d, k) - getattr(d0, k)))) for k in ("pan", "tilt", "roll")]
    rot = rotvec_from_rotation(d.rotation @ d0.rotation.T)
    cols = [d.fx, d.fy, d.ox, d.oy, d.skew, *ang, *rot.T, *d.camera_center.T, *d.translation.T]
    return np.std(np.column_stack(cols), axis=0, ddof=1)


@pytest.mark.parametrize("method", ["trucco", "rq"])
def test_propagated_errors_match_monte_carlo(method):
    # rq on a free-skew estimate (skew 2 px); a zero-skew estimate's skew is 0 to first order, and linear samples
    # of its matrix leave that curved set only to second order (0.03 px of skew), which Monte Carlo would count
    rig, est = _estimate(free_skew=method == "rq", skew=2.0 if method == "rq" else 0.0)
    d = decompose(est.camera_matrix, method=method, covariance=est.camera_matrix_covariance,
                  points=est.points_centroid)
    se = np.sqrt(np.diag(d.covariance))
    samples = _samples(np.random.default_rng(11), est.camera_matrix, est.camera_matrix_covariance, 4000)
    mc = _spread(decompose(samples, method=method, points=est.points_centroid), d)
    check = [k for k in COVARIANCE_NAMES if k != "skew" or method == "rq"]
    for k in check:
        assert mc[IDX[k]] == pytest.approx(se[IDX[k]], rel=0.06), k
    if method == "trucco":
        assert se[IDX["skew"]] == 0.0 and mc[IDX["skew"]] == 0.0
    # the correlations too: the centre's 3x3 block (world units), to 0.06 of its largest entry
    Cs = decompose(samples, method=method, points=est.points_centroid).camera_center
    block = d.covariance[11:14, 11:14]
    assert np.abs(np.cov(Cs.T) - block).max() <= 0.06 * np.abs(block).max()


def test_estimate_then_decompose_spread_matches_the_propagated_errors():
    # the truth of what the errors claim: the spread of the decomposition over independent noise draws. The
    # propagated errors scale with the estimated sigma_px; the spread is that of the true noise (1 px).
    rig, est = _estimate(noise_px=1.0)
    d = decompose(est.camera_matrix, covariance=est.camera_matrix_covariance, points=est.points_centroid)
    se = np.sqrt(np.diag(d.covariance)) / est.standard_errors["sigma_px"]
    rng = np.random.default_rng(21)
    Ps = [estimate(rig.world, rig.image_clean + rng.normal(0.0, 1.0, rig.image.shape)).camera_matrix
          for _ in range(200)]  # 200 independent estimates (each an LM fit), not a loop over points
    spread = _spread(decompose(np.array(Ps), points=est.points_centroid), d)
    for k in ("fx", "fy", "ox", "oy", "pan", "tilt", "roll", "rot_x", "rot_y", "rot_z", "cx", "cy", "cz", "tz"):
        assert spread[IDX[k]] == pytest.approx(se[IDX[k]], rel=0.15), k


@pytest.mark.parametrize("free_skew", [False, True])
def test_decompose_errors_agree_with_the_estimates_own(free_skew):
    # estimate's parameters (fx .. oy, skew, rot_x/y/z about the camera axes, T) are parts of the decomposition:
    # the propagated errors of those parts are the estimate's own (first order both)
    _, est = _estimate(seed=3, free_skew=free_skew, skew=2.0 if free_skew else 0.0)
    d = decompose(est.camera_matrix, method="rq" if free_skew else "trucco",
                  covariance=est.camera_matrix_covariance, points=est.points_centroid)
    se, ref = d.standard_errors, est.standard_errors
    for k in ("fx", "fy", "ox", "oy", "rot_x_deg", "rot_y_deg", "rot_z_deg") + (("skew",) if free_skew else ()):
        assert se[k] == pytest.approx(ref[k], rel=1e-6), k
    np.testing.assert_allclose(se["translation"], [ref["tx"], ref["ty"], ref["tz"]], rtol=1e-6)


def test_pan_errors_do_not_depend_on_where_pan_is_zero():
    # turning the world about its up axis moves pan (by -psi: the world turns left under a fixed camera) but
    # not its standard error, also across +-180 deg, where a difference that is not wrapped would be ~360 deg
    _, est = _estimate(seed=8)
    P, cov, c = est.camera_matrix, est.camera_matrix_covariance, est.points_centroid
    d0 = decompose(P, covariance=cov, points=c)
    for psi in np.radians([0.0, 90.0, 180.0 - d0.pan_deg, 180.0 + d0.pan_deg, -37.0]):
        A = np.eye(4)
        A[:3, :3] = Rz(psi).T  # X_new = Rz(psi) X: P_new = P A
        G = np.kron(np.eye(3), A.T)  # vec_row(P A) = (I kron A^T) vec_row(P)
        d = decompose(P @ A, covariance=G @ cov @ G.T, points=Rz(psi) @ c)
        assert np.degrees(np.angle(np.exp(1j * (d.pan - d0.pan + psi)))) == pytest.approx(0.0, abs=1e-9)
        for k in ("pan_deg", "tilt_deg", "roll_deg", "fx"):
            assert d.standard_errors[k] == pytest.approx(d0.standard_errors[k], rel=1e-6), (k, psi)


def test_a_stack_propagates_like_each_matrix():
    ests = [_estimate(seed=s)[1] for s in (1, 2, 3)]
    P = np.array([e.camera_matrix for e in ests])
    cov = np.array([e.camera_matrix_covariance for e in ests])
    pts = np.array([e.points_centroid[None] for e in ests])
    stack = decompose(P, covariance=cov, points=pts)
    for i, e in enumerate(ests):
        one = propagate_covariance(e.camera_matrix, e.camera_matrix_covariance, points=e.points_centroid)
        np.testing.assert_allclose(stack.covariance[i], one, rtol=1e-9, atol=1e-15 * np.abs(one).max())
    assert stack.standard_errors["fx"].shape == (3,) and stack.standard_errors["camera_center"].shape == (3, 3)


def test_covariance_scales_with_the_matrix():
    # any scale of M with its covariance scaled by the square gives the same errors
    _, est = _estimate(seed=4)
    a = decompose(est.camera_matrix, covariance=est.camera_matrix_covariance).standard_errors
    b = decompose(-250.0 * est.camera_matrix, covariance=250.0 ** 2 * est.camera_matrix_covariance).standard_errors
    for k in ("fx", "oy", "pan_deg", "rot_z_deg"):
        assert b[k] == pytest.approx(a[k], rel=1e-7)
    np.testing.assert_allclose(b["camera_center"], a["camera_center"], rtol=1e-7)


def test_no_covariance_no_standard_errors():
    _, est = _estimate(seed=4)
    d = decompose(est.camera_matrix)
    assert d.covariance is None and d.standard_errors is None and "standard_errors" not in d.as_dict()


def test_angles_are_radians_with_degree_views():
    # pan +30 deg (turned right of +Y towards +X), tilt 10 deg up, seen in the world with up = +Z
    from ptzcal.geometry.rotations import base_from_camera

    R_level = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # camera looking along +Y, x = +X, y = -Z
    R = base_from_camera(np.radians(30), np.radians(10)).T @ R_level
    P = np.diag([800.0, 800, 1]) @ np.hstack([R, [[0], [0], [5.0]]])
    d = decompose(P)
    assert d.pan == pytest.approx(np.radians(30)) and d.pan_deg == pytest.approx(30.0)
    assert d.tilt == pytest.approx(np.radians(10)) and d.tilt_deg == pytest.approx(10.0)
    assert d.as_dict()["orientation"]["pan_deg"] == pytest.approx(30.0)


@pytest.mark.parametrize("edit, message", [
    (lambda c: c[:11, :11], r"shape \(12, 12\)"),
    (lambda c: c + np.triu(np.full((12, 12), 1e-3 * np.abs(c).max()), 1), "not symmetric"),
    (lambda c: c - 2 * np.abs(c).max() * np.eye(12), "not positive semi-definite"),
    (lambda c: np.where(np.eye(12, dtype=bool), np.nan, c), "non-finite|NaN"),
])
def test_bad_covariances_are_refused(edit, message):
    _, est = _estimate(seed=4)
    with pytest.raises(InputError, match=message):
        decompose(est.camera_matrix, covariance=edit(est.camera_matrix_covariance.copy()))
