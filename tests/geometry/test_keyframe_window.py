"""ptzcal.geometry.keyframe_window: the windowed refinement of keyframe rotations and focal lengths against seeded
synthetic truth (exact matches plus Gaussian noise), its Jacobian, its covariance against Monte Carlo, the held
keyframes' covariance carried into the free ones, outliers, and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError
from ptzcal.geometry import keyframe_window as kw
from ptzcal.geometry.rotations import base_from_camera, rotation_from_rotvec

C = np.array([320.0, 180.0])
SIZE = (640, 360)


def _truth(n=6):
    """A pan of 6 deg per keyframe with a little tilt and roll, zooming from 500 to 600 px."""
    B = np.stack([base_from_camera(np.radians(6.0 * k), np.radians(-2.0 + 0.5 * k)) @
                  rotation_from_rotvec([0.0, 0.0, np.radians(0.2 * k)]) for k in range(n)])
    return B, np.linspace(500.0, 600.0, n)


def _matches(B, f, rng, sigma_px=0.2, count=150, reach=2, outliers=0.0):
    """Keyframe i's random pixels seen in keyframe j (|i - j| <= reach, both ways), with Gaussian noise."""
    out = []
    for i in range(len(f)):
        for j in range(len(f)):
            if i == j or abs(i - j) > reach:
                continue
            x_i = rng.uniform([0, 0], SIZE, (4 * count, 2))
            x_j = kw.project(B[j], f[j], C, kw.rays(B[i], f[i], C, x_i))
            inside = np.all((x_j >= 0) & (x_j <= SIZE), axis=1)
            x_i, x_j = x_i[inside][:count], x_j[inside][:count]
            x_j = x_j + rng.normal(0, sigma_px, x_j.shape)
            bad = rng.random(len(x_j)) < outliers
            x_j[bad] = rng.uniform([0, 0], SIZE, (int(bad.sum()), 2))
            out.append(kw.KeyframeMatches(i, j, x_i, x_j))
    return out


def _perturbed(B, f, rng, free, deg=0.05, rel=0.005):
    B0, f0 = B.copy(), f.copy()
    for k in np.flatnonzero(free):
        B0[k] = rotation_from_rotvec(rng.normal(0, np.radians(deg), 3)) @ B0[k]
        f0[k] *= 1 + rng.normal(0, rel)
    return B0, f0


def _errors(out, B, f):
    """Per keyframe: base-frame rotation error vector (rad) and log focal error, (K, 4)."""
    from ptzcal.geometry.rotations import rotvec_from_rotation

    e = np.array([rotvec_from_rotation(out.B[k] @ B[k].T) for k in range(len(f))])
    return np.c_[e, np.log(out.f / f)]


def test_the_jacobian_is_the_derivative_of_the_residuals():
    rng = np.random.default_rng(0)
    B, f = _truth(2)
    m = _matches(B, f, rng, sigma_px=1.0, count=20, reach=1)
    pts = kw._stack(m, 2)
    keep = np.ones(len(pts["i"]), bool)
    res, J = kw._residuals(B, f, C, pts, keep)
    h = 1e-6
    for p in range(8):
        Bp, fp = B.copy(), f.copy()
        k, q = (pts["i"][0], p) if p < 4 else (pts["j"][0], p - 4)
        if q < 3:
            e = np.zeros(3)
            e[q] = h
            Bp[k] = rotation_from_rotvec(e) @ Bp[k]
        else:
            fp[k] *= np.exp(h)
        first = slice(0, len(m[0].x_i))                       # the first match set: i, j as in pts[0]
        num = (kw._residuals(Bp, fp, C, pts, keep)[0] - res)[first] / h
        assert np.allclose(num, J[first][:, :, p], rtol=1e-4, atol=1e-6 * np.abs(J).max()), p


def test_refined_keyframes_are_within_their_standard_errors_of_the_truth():
    rng = np.random.default_rng(1)
    B, f = _truth()
    free = np.arange(6) > 0                                   # the first keyframe fixes the gauge
    out = kw.refine_window(*_perturbed(B, f, rng, free), C, _matches(B, f, rng), free)
    err = _errors(out, B, f)
    se = np.sqrt(np.einsum("kii->ki", out.cov))
    assert np.all(err[0] == 0) and np.all(se[0] == 0)
    z = err[free] / se[free]
    assert np.all(np.abs(z) < 4), z                          # 20 values: |z| < 4 has probability 0.999
    assert np.degrees(np.abs(err[:, :3]).max()) < 0.01 and np.abs(err[:, 3]).max() < 2e-4
    assert 0.18 < out.sigma_px < 0.22 and out.rms_px < 0.35   # the noise of the matches (0.2 px per axis)


def test_standard_errors_match_the_monte_carlo_scatter():
    B, f = _truth()
    free = np.arange(6) > 0
    errs, ses = [], []
    for trial in range(40):
        rng = np.random.default_rng(100 + trial)
        out = kw.refine_window(*_perturbed(B, f, rng, free), C, _matches(B, f, rng, count=80), free)
        errs.append(_errors(out, B, f)[free])
        ses.append(np.sqrt(np.einsum("kii->ki", out.cov))[free])
    ratio = np.std(errs, axis=0) / np.mean(ses, axis=0)       # (5, 4): scatter / reported SE
    assert np.all((ratio > 0.6) & (ratio < 1.5)), ratio       # 40 trials: a std is known to about +-11 %
    assert 0.85 < float(np.sqrt(np.mean(ratio ** 2))) < 1.15


def test_a_held_keyframes_covariance_is_carried_into_the_free_ones():
    # keyframe 0 is held at a pose that is itself uncertain (0.02 deg per axis): the free keyframes move with it,
    # and their standard errors say so
    B, f = _truth(4)
    free = np.arange(4) > 0
    s0 = np.radians(0.02)
    cov = np.zeros((4, 4, 4))
    cov[0] = np.diag([s0 ** 2] * 3 + [0.0])
    errs, ses = [], []
    for trial in range(30):
        rng = np.random.default_rng(300 + trial)
        Bh = B.copy()
        Bh[0] = rotation_from_rotvec(rng.normal(0, s0, 3)) @ B[0]
        m = _matches(B, f, rng, count=80)                      # the truth seen from the true poses
        out = kw.refine_window(*_perturbed(Bh, f, rng, free), C, m, free, cov)
        errs.append(_errors(out, B, f)[free, :3])
        ses.append(np.sqrt(np.einsum("kii->ki", out.cov))[free, :3])
    ratio = np.std(errs, axis=0) / np.mean(ses, axis=0)
    assert np.all(np.mean(ses, axis=0) > 0.8 * s0)            # at least the held keyframe's own error
    assert np.all((ratio > 0.6) & (ratio < 1.5)), ratio


def test_outliers_do_not_move_the_refinement_beyond_its_standard_errors():
    rng = np.random.default_rng(2)
    B, f = _truth()
    free = np.arange(6) > 0
    out = kw.refine_window(*_perturbed(B, f, rng, free), C, _matches(B, f, rng, outliers=0.2), free)
    z = _errors(out, B, f)[free] / np.sqrt(np.einsum("kii->ki", out.cov))[free]
    assert np.all(np.abs(z) < 4), z
    total = sum(len(m.x_i) for m in _matches(B, f, np.random.default_rng(2), outliers=0.2))
    assert out.inliers < 0.85 * total                          # the 20 % outliers are not kept


def test_the_window_beats_a_chain_of_pairwise_fits():
    # the chain poses each keyframe from its predecessor alone (errors add up); the window uses every pair within
    # two keyframes, both ways: the last keyframe's error shrinks
    B, f = _truth(8)
    free = np.arange(8) > 0
    chain, window = [], []
    for trial in range(20):
        rng = np.random.default_rng(500 + trial)
        m = _matches(B, f, rng, count=80)
        Bc, fc = B.copy(), f.copy()
        for k in range(1, 8):                                  # chain: keyframe k from k-1 -> k only
            one = [x for x in m if (x.i, x.j) == (k - 1, k)]
            sub = kw.refine_window(Bc[[k - 1, k]], fc[[k - 1, k]], C,
                                   [kw.KeyframeMatches(0, 1, one[0].x_i, one[0].x_j)], [False, True])
            Bc[k], fc[k] = sub.B[1], sub.f[1]
        out = kw.refine_window(*_perturbed(B, f, rng, free), C, m, free)
        chain.append(np.linalg.norm(_errors(type(out)(Bc, fc, out.cov, 0, 0, 0), B, f)[-1, :3]))
        window.append(np.linalg.norm(_errors(out, B, f)[-1, :3]))
    assert np.sqrt(np.mean(np.square(window))) < 0.7 * np.sqrt(np.mean(np.square(chain)))


def test_refusals():
    rng = np.random.default_rng(3)
    B, f = _truth(3)
    m = [x for x in _matches(B, f, rng, reach=1) if 2 not in (x.i, x.j)]
    with pytest.raises(DegenerateDataError, match="no matches"):
        kw.refine_window(B, f, C, m, [False, True, True])
    with pytest.raises(DegenerateDataError, match="no keyframe matches"):
        kw.refine_window(B, f, C, [], [False, True, False])
    with pytest.raises(DegenerateDataError, match="outside the window"):
        kw.refine_window(B, f, C, [kw.KeyframeMatches(0, 5, m[0].x_i, m[0].x_j)], [False, True, False])


def test_correlated_held_keyframes_are_not_averaged_away():
    # keyframes 0 and 1 held, both off by the same rotation (posed from one another: fully correlated); keyframes
    # 2 and 3 free and matched with both. Given jointly, the standard errors cover the common error; given as
    # separate blocks they would average it down by about sqrt(2)
    B, f = _truth(4)
    free = np.arange(4) >= 2
    s0 = np.radians(0.02)
    block = np.diag([s0 ** 2] * 3 + [0.0])
    joint = np.zeros((16, 16))
    for a in (0, 4):
        for b in (0, 4):
            joint[a:a + 4, b:b + 4] = block
    errs, ses, ses_apart = [], [], []
    for trial in range(30):
        rng = np.random.default_rng(700 + trial)
        common = rotation_from_rotvec(rng.normal(0, s0, 3))
        Bh = B.copy()
        Bh[:2] = common @ B[:2]
        m = [x for x in _matches(B, f, rng, count=80) if free[x.i] or free[x.j]]
        out = kw.refine_window(*_perturbed(Bh, f, rng, free), C, m, free, joint)
        apart = kw.refine_window(*_perturbed(Bh, f, rng, free), C, m, free, np.stack([block] * 4))
        errs.append(_errors(out, B, f)[free, :3])
        ses.append(np.sqrt(np.einsum("kii->ki", out.cov))[free, :3])
        ses_apart.append(np.sqrt(np.einsum("kii->ki", apart.cov))[free, :3])
    ratio = np.std(errs, axis=0) / np.mean(ses, axis=0)
    assert np.all((ratio > 0.6) & (ratio < 1.5)), ratio
    assert np.mean(np.std(errs, axis=0) / np.mean(ses_apart, axis=0)) > 1.2      # blocks alone: too small
    assert np.allclose(out.joint[8:12, 0:4], out.joint[0:4, 8:12].T)              # symmetric, with cross terms
    assert np.abs(out.joint[8:12, 0:4]).max() > 0.5 * s0 ** 2


def _monte_carlo(seed, matches, declared: dict, plain: dict, n=4, trials=40):
    """Scatter of the free keyframes' errors over ``trials`` over their mean standard errors, (n - 1, 4), with the
    errors declared (``refine_window(**declared)``) and not (``**plain``); ``matches(rng)`` makes a trial's."""
    B, f = _truth(n)
    free = np.arange(n) > 0
    errs, ses, ses_plain = [], [], []
    for trial in range(trials):
        rng = np.random.default_rng(seed + trial)
        m = matches(B, f, rng)
        start = _perturbed(B, f, rng, free)
        out = kw.refine_window(*start, C, m, free, **declared)
        other = kw.refine_window(*start, C, m, free, **plain)
        errs.append(_errors(out, B, f)[free])
        ses.append(np.sqrt(np.einsum("kii->ki", out.cov))[free])
        ses_plain.append(np.sqrt(np.einsum("kii->ki", other.cov))[free])
    return np.std(errs, axis=0) / np.mean(ses, axis=0), np.std(errs, axis=0) / np.mean(ses_plain, axis=0)


def test_an_error_common_to_a_set_of_matches_is_in_the_covariance_when_declared():
    # each set of matches is shifted as a whole by N(0, 0.05 px) per axis (on top of 0.2 px per point): declared
    # as coherent_px, the standard errors cover it; undeclared, they are too small
    def matches(B, f, rng):
        m = _matches(B, f, rng, count=80)
        for x in m:
            x.x_j = x.x_j + rng.normal(0, 0.05, 2)
        return m

    ratio, ratio_plain = _monte_carlo(900, matches, {"coherent_px": 0.05}, {})
    assert 0.75 < float(np.sqrt(np.mean(ratio ** 2))) < 1.33, ratio
    assert float(np.sqrt(np.mean(ratio_plain ** 2))) > 1.5


def _field(rng, a):
    """A smooth displacement field (px) of one image over one overlap, ``e(x) = t + S (x - c) / c_x``: the shift,
    rotation, anisotropic scale and shear of standard deviation ``a`` each, the isotropic scale ``2 a`` (the model
    keyframe_window.field_columns assumes, written here as a literal so that a change of FIELD_ZOOM_GAIN fails the
    tests that use this field)."""
    t = rng.normal(0, a, 2)
    iso, rot, aniso, shear = rng.normal(0, a, 4) * [2.0, 1, 1, 1]
    S = np.array([[iso + aniso, shear - rot], [shear + rot, iso - aniso]]) / np.sqrt(2)
    return lambda x: t + (x - C) / C[0] @ S.T


def test_an_error_field_of_each_image_is_in_the_covariance_with_field():
    # every pair of keyframes sees its two images' own smooth error fields (0.03 px: a video codec's), the same
    # both ways: with field=True the standard errors cover them (amplitude read from the residuals); the common
    # shift of coherent_px alone (the old covariance) leaves them 2-3 times too small
    def matches(B, f, rng):
        m, fields = _matches(B, f, rng, sigma_px=0.05, count=250), {}
        for x in m:
            pair = (min(x.i, x.j), max(x.i, x.j))
            if pair not in fields:
                fields[pair] = {n: _field(rng, 0.03) for n in pair}
            x.x_j = x.x_j + fields[pair][x.j](x.x_j) - fields[pair][x.i](x.x_i)
        return m

    ratio, ratio_plain = _monte_carlo(1300, matches, {"coherent_px": 0.005, "field": True}, {"coherent_px": 0.005})
    assert 0.75 < float(np.sqrt(np.mean(ratio ** 2))) < 1.33, ratio
    assert np.all((ratio > 0.5) & (ratio < 1.6)), ratio
    assert float(np.sqrt(np.mean(ratio_plain ** 2))) > 1.8


def test_the_field_amplitude_is_read_from_the_residuals_and_is_zero_for_noise():
    rng = np.random.default_rng(7)
    x = rng.uniform([0, 0], SIZE, (400, 2))
    # noise alone (0.05 px per point): what is left is the noise of the fitted slopes, 0.004 px at the edge
    pure = [kw.field_amplitude(rng.normal(0, 0.05, x.shape), x, C) for _ in range(20)]
    assert np.sqrt(np.mean(np.square(pure))) < 0.006, pure
    # a field the fit cannot absorb: a scale of x against y, (s_x - s_y) / sqrt 2, and a shear, 0.03 px each
    u = (x - C) / C[0]
    visible = 0.03 / np.sqrt(2) * np.c_[u[:, 0] + u[:, 1], u[:, 0] - u[:, 1]]
    amps = [kw.field_amplitude(visible + rng.normal(0, 0.05, x.shape), x, C) for _ in range(20)]
    assert 0.02 < np.sqrt(np.mean(np.square(amps))) < 0.04, amps
