"""ptzcal.synth.rig: the synthetic rig is what it claims (non-planar, in view, known camera)."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.synth.rig import look_at, make_rig


@pytest.mark.parametrize("seed", range(8))
def test_rig_projects_with_its_camera(seed):
    rig = make_rig(seed, n_points=50, noise_px=0.0)
    Xc = rig.world @ rig.R.T + rig.T
    assert (Xc[:, 2] > 0).all()
    proj = Xc @ rig.K.T
    np.testing.assert_allclose(proj[:, :2] / proj[:, 2:], rig.image, atol=1e-9)
    w, h = rig.image_size
    assert (rig.image >= 0).all() and (rig.image[:, 0] <= w - 1).all() and (rig.image[:, 1] <= h - 1).all()
    # P = K [R | T] up to the documented scale, and the centre is its null vector
    P = rig.K @ np.hstack([rig.R, rig.T[:, None]])
    np.testing.assert_allclose(rig.P, P / np.linalg.norm(P[2, :3]), atol=1e-12)
    np.testing.assert_allclose(rig.P @ np.append(rig.camera_center, 1.0), 0, atol=1e-9)
    assert np.linalg.det(rig.R) == pytest.approx(1.0)
    # non-planar: all three centred singular values are substantial
    s = np.linalg.svd(rig.world - rig.world.mean(0), compute_uv=False)
    assert s[2] > 0.2 * s[0]


def test_seed_reproducible_and_generator_accepted():
    a, b = make_rig(3), make_rig(3)
    np.testing.assert_array_equal(a.image, b.image)
    c = make_rig(np.random.default_rng(3))
    np.testing.assert_array_equal(a.image, c.image)
    assert not np.array_equal(a.image, make_rig(4).image)


def test_noise_level(rng):
    rig = make_rig(rng, n_points=4000, noise_px=0.7)
    d = rig.image - rig.image_clean
    assert d.std() == pytest.approx(0.7, rel=0.05) and abs(d.mean()) < 0.05


def test_outliers_are_far_and_counted():
    rig = make_rig(1, n_points=100, outlier_fraction=0.2, noise_px=0.0)
    assert rig.outliers.sum() == 20
    dist = np.hypot(*(rig.image - rig.image_clean).T)
    assert (dist[rig.outliers] >= 20).all() and (dist[~rig.outliers] == 0).all()
    assert rig.truth()["outlier_indices"].tolist() == np.flatnonzero(rig.outliers).tolist()


def test_a34_zero_puts_origin_on_principal_plane():
    rig = make_rig(5, a34_zero=True, noise_px=0.0)
    assert abs(rig.T[2]) < 1e-12 and abs(rig.P[2, 3]) < 1e-12
    Xc = rig.world @ rig.R.T + rig.T
    proj = Xc @ rig.K.T
    np.testing.assert_allclose(proj[:, :2] / proj[:, 2:], rig.image, atol=1e-8)


def test_look_at_sign_conventions():
    """A camera at -5 Y looking at the origin with up +Z: x right = +X, y down = -Z, z forward = +Y."""
    R = look_at([0, -5, 0], [0, 0, 0])
    np.testing.assert_allclose(R, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)


def test_skew_and_aspect_in_K():
    rig = make_rig(0, skew=4.0, aspect=1.1, focal_px=800)
    assert rig.K[0, 1] == 4.0 and rig.K[0, 0] == 800 and rig.K[1, 1] == pytest.approx(880)
    t = rig.truth()
    assert t["intrinsics"]["skew"] == 4.0 and t["image_width"] == 1280


@pytest.mark.parametrize("kw, match", [
    ({"n_points": 0}, "positive integer"),
    ({"outlier_fraction": 1.0}, "outlier fraction"),
    ({"noise_px": -1}, "noise must be"),
    ({"image_size": (8, 8)}, "at least 16x16"),
])
def test_bad_arguments(kw, match):
    with pytest.raises(InputError, match=match):
        make_rig(0, **kw)


@pytest.mark.parametrize("center, target, match", [
    ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], "target away from the camera centre"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, -4.0], "is along up"),
])
def test_look_at_refuses_undefined_views_instead_of_nan(center, target, match):
    with pytest.raises(InputError, match=match):
        look_at(center, target)
