"""Hardening of the rotation fits and the feature pipeline (issue 7): degenerate matches and junk images.

The contract is ``strategies.call_api``'s: a RotationFit with a positive finite focal length, finite angles and
standard errors and proper rotations, or an InputError / DegenerateDataError / EstimationError with a message.
Self-calibration from matches that cannot give a focal length (no rotation, a roll about the optical axis
only, a mirrored image, all matches on a line) must be refused with the reason, never answered.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal import features
from ptzcal.errors import DegenerateDataError, EstimationError, InputError
from ptzcal.geometry import homography as hg
from ptzcal.geometry import rotation_fit as rf
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.rotations import relative_rotation, rotation_from_rotvec
from tests.geometry.test_hardening_api import assert_finite, assert_rotation
from tests.strategies import SPECIAL_FLOATS, call_api, float_arrays, junk, with_junk_argument

W, H = 640, 480
CAM = Intrinsics.from_focal(700.0, W, H)
_rng = np.random.default_rng(7)
X1 = _rng.uniform([0, 0], [W, H], (60, 2))
X2 = hg.transfer(hg.rotation_homography(CAM.K, relative_rotation(0, 0, np.radians(4), np.radians(2))), X1)


def check_fit(fit) -> None:
    assert fit.intrinsics.fx > 0 and np.isfinite(fit.intrinsics.fx), f"focal {fit.intrinsics.fx}"
    for im in fit.images:
        assert_rotation(im.R_1k)
        assert np.isfinite([im.pan, im.tilt, im.roll]).all()
        for se in (im.pan_se, im.tilt_se, im.roll_se):
            assert se is None or (np.isfinite(se) and se >= 0)
    assert_finite(fit.standard_errors)
    assert all(v >= 0 for v in fit.standard_errors.values())
    assert np.isfinite(fit.rms_px)
    if fit.focal_estimated:
        assert fit.standard_errors["focal_px"] < 0.25 * fit.intrinsics.fx


# --------------------------------------------------------------------------------------------------
# junk in every argument
# --------------------------------------------------------------------------------------------------

CASES = {
    "fit_rotation": (rf.fit_rotation, (X1, X2, None), dict(image_size=(W, H), motion="pan-tilt", tilt1=0.0,
                                                             systematic_px=0.01)),
    "fit_rotation_known_K": (rf.fit_rotation, (X1, X2, CAM), dict(motion="full")),
    "fit_rotations": (rf.fit_rotations, ([(0, 1, X1, X2)], 2, CAM), dict(motion="pan-tilt")),
    "robust_homography": (hg.robust_homography, (X1, X2, (320.0, 240.0)), dict(threshold_px=3.0)),
    "focal_grid_search": (hg.focal_grid_search, (hg.rotation_homography(CAM.K, rotation_from_rotvec([0.02, 0.05, 0])),
                                                 (CAM.ox, CAM.oy), W), dict(lo=0.2, hi=20.0, n=400)),
    "head_angles_from_rotation": (rf.head_angles_from_rotation, (rotation_from_rotvec([0.1, 0.2, 0.0]),),
                                  dict(tilt1=0.3)),
    "estimate_rotation": (features.estimate_rotation, (), dict(pts1=X1, pts2=X2, focal_px=None, image_size=(W, H),
                                                               motion="pan-tilt", tilt1=0.0)),
}


@pytest.mark.parametrize("name", sorted(CASES))
@given(data=st.data())
@settings(deadline=None, max_examples=25)  # each example is a robust fit (~10 ms); 25 x 7 keeps the file fast
def test_junk_in_any_argument(name, data):
    fn, args, kwargs = CASES[name]
    args, kwargs = with_junk_argument(data, args, kwargs)
    result, _ = call_api(fn, *args, **kwargs)
    if isinstance(result, rf.RotationFit):
        check_fit(result)
    elif result is not None:
        assert_finite(result)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_valid_arguments_work(name):
    fn, args, kwargs = CASES[name]
    result, err = call_api(fn, *args, **kwargs)
    assert err is None, err
    if isinstance(result, rf.RotationFit):
        check_fit(result)


# --------------------------------------------------------------------------------------------------
# degenerate matches for self-calibration
# --------------------------------------------------------------------------------------------------

@st.composite
def degenerate_matches(draw):
    rng = np.random.default_rng(draw(st.integers(0, 1000)))
    n = draw(st.integers(8, 80))
    x1 = rng.uniform([0, 0], [W, H], (n, 2))
    kind = draw(st.sampled_from(["zero_rotation", "roll_only", "mirrored_u", "mirrored_v", "collinear",
                                 "duplicated", "random", "one_point", "tiny_rotation", "huge_coordinates",
                                 "shifted"]))
    noise = draw(st.sampled_from([0.0, 0.3]))
    if kind == "zero_rotation":
        x2 = x1.copy()
    elif kind == "roll_only":
        R = rotation_from_rotvec([0, 0, np.radians(draw(st.floats(-30, 30)))])
        x2 = hg.transfer(hg.rotation_homography(CAM.K, R), x1)
    elif kind == "mirrored_u":
        x2 = np.column_stack([W - 1 - x1[:, 0], x1[:, 1]])
    elif kind == "mirrored_v":
        x2 = hg.transfer(hg.rotation_homography(CAM.K, relative_rotation(0, 0, 0.05, 0)), x1)
        x2[:, 1] = H - 1 - x2[:, 1]
    elif kind == "collinear":
        t = rng.uniform(0, 1, n)
        x1 = np.column_stack([t * W, t * H * 0.5 + 10])
        x2 = hg.transfer(hg.rotation_homography(CAM.K, relative_rotation(0, 0, 0.05, 0.02)), x1)
    elif kind == "duplicated":
        x1 = np.repeat(x1[:2], n // 2 + 4, axis=0)
        x2 = hg.transfer(hg.rotation_homography(CAM.K, relative_rotation(0, 0, 0.05, 0.02)), x1)
    elif kind == "random":
        x2 = rng.uniform([0, 0], [W, H], (n, 2))
    elif kind == "one_point":
        x1[:] = x1[0]
        x2 = x1 + 5.0
    elif kind == "tiny_rotation":
        x2 = hg.transfer(hg.rotation_homography(CAM.K, relative_rotation(0, 0, 1e-7, 0)), x1)
    elif kind == "huge_coordinates":
        x1, x2 = x1 * 1e150, x1 * 1e150 + 1.0
    else:  # a translation of the image: no rotation about the centre does that exactly at the edges
        x2 = x1 + [40.0, -25.0]
    x2 = x2 + rng.normal(0, noise, x2.shape)
    return x1, x2, kind


@given(case=degenerate_matches(), model=st.sampled_from(["pan", "pan-tilt", "full"]))
@settings(deadline=None, max_examples=40)  # robust fits: ~20 ms each
def test_self_calibration_on_degenerate_matches(case, model):
    x1, x2, kind = case
    fit, err = call_api(rf.fit_rotation, x1, x2, None, image_size=(W, H), motion=model)
    if kind in ("zero_rotation", "roll_only", "tiny_rotation", "one_point", "duplicated", "random",
                "huge_coordinates"):
        assert err is not None, f"{kind}: a focal length of {fit.focal_px if fit else None} px from no information"
    if kind in ("zero_rotation", "roll_only", "tiny_rotation") and err is not None:
        assert isinstance(err, (DegenerateDataError, EstimationError))
        assert "focal" in str(err) or "rotation" in str(err)
    if fit is not None:
        check_fit(fit)


def test_zero_rotation_and_roll_only_say_why():
    with pytest.raises(DegenerateDataError, match="too small"):
        rf.fit_rotation(X1, X1, None, image_size=(W, H))
    x2 = hg.transfer(hg.rotation_homography(CAM.K, rotation_from_rotvec([0, 0, 0.2])), X1)
    with pytest.raises((DegenerateDataError, EstimationError), match="optical axis|too small|roll"):
        rf.fit_rotation(X1, x2, None, image_size=(W, H), motion="full")


def test_mirrored_image_never_gives_a_focal_length():
    x2 = np.column_stack([W - 1 - X1[:, 0], X1[:, 1]])
    for model in ("pan", "pan-tilt", "full"):
        with pytest.raises((EstimationError, DegenerateDataError)):
            rf.fit_rotation(X1, x2, None, image_size=(W, H), motion=model)


@given(tilt1=st.sampled_from([np.radians(95), np.radians(-120), np.pi, 10.0, np.nan, np.inf, 1e300]))
def test_tilt_beyond_90_degrees(tilt1):
    fit, err = call_api(rf.fit_rotation, X1, X2, CAM, tilt1=tilt1)
    if not np.isfinite(tilt1) or abs(tilt1) > 1e15:
        assert isinstance(err, InputError)
    if fit is not None:
        check_fit(fit)


@given(H_=float_arrays((3, 3), lo=-3, hi=3), width=st.sampled_from([640.0, 1e-300, 1e300, 0.0, -5.0, np.nan]))
def test_focal_grid_search_any_homography(H_, width):
    f, err = call_api(hg.focal_grid_search, H_, (320.0, 240.0), width)
    if f is not None:
        assert np.isfinite(f) and f > 0


@given(R=float_arrays((3, 3), lo=-2, hi=2))
def test_head_angles_of_a_non_rotation_are_refused(R):
    angles, err = call_api(rf.head_angles_from_rotation, R)
    if angles is not None:
        assert np.isfinite(angles).all()
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-6)


def test_fit_rotations_pair_indices():
    with pytest.raises(InputError, match="pair 0 must be"):
        rf.fit_rotations([(0, 5, X1, X2)], 2, CAM)
    with pytest.raises(InputError, match="pair 0 must be"):
        rf.fit_rotations([(1, 0, X1, X2)], 2, CAM)
    with pytest.raises(InputError, match="non-empty list"):
        rf.fit_rotations([], 2, CAM)


# --------------------------------------------------------------------------------------------------
# features: images of any kind
# --------------------------------------------------------------------------------------------------

@st.composite
def images(draw):
    """Small images: random uint8 or float arrays, constants, gradients, colour, odd shapes, NaN."""
    h, w = draw(st.integers(64, 160)), draw(st.integers(64, 160))
    rng = np.random.default_rng(draw(st.integers(0, 1000)))
    kind = draw(st.sampled_from(["uint8", "float", "float_big", "constant", "gradient", "bgr", "bgra", "gray1",
                                 "nan", "bool", "tiny", "1d", "empty", "int64"]))
    if kind == "uint8":
        return rng.integers(0, 256, (h, w), dtype=np.uint8)
    if kind == "float":
        return rng.random((h, w))
    if kind == "float_big":
        return rng.normal(0, 1e6, (h, w))
    if kind == "constant":
        return np.full((h, w), draw(st.integers(0, 255)), np.uint8)
    if kind == "gradient":
        return np.tile(np.linspace(0, 255, w).astype(np.uint8), (h, 1))
    if kind == "bgr":
        return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    if kind == "bgra":
        return rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    if kind == "gray1":
        return rng.integers(0, 256, (h, w, 1), dtype=np.uint8)
    if kind == "nan":
        a = rng.random((h, w)) * 255
        a[0, 0] = draw(st.sampled_from([np.nan, np.inf]))
        return a
    if kind == "bool":
        return rng.random((h, w)) > 0.5
    if kind == "tiny":
        return rng.integers(0, 256, (draw(st.integers(1, 6)), draw(st.integers(1, 6))), dtype=np.uint8)
    if kind == "1d":
        return rng.integers(0, 256, w, dtype=np.uint8)
    if kind == "empty":
        return np.zeros((0, w), np.uint8)
    return rng.integers(-1000, 1000, (h, w))


@given(img=images(), method=st.sampled_from(features.FEATURES), fast=st.booleans())
@settings(deadline=None, max_examples=40)  # detection on up to 160x160 images: a few ms each
def test_detect_any_image(img, method, fast):
    f, err = call_api(features.detect, img, method, None, fast)
    if isinstance(img, np.ndarray) and (img.dtype != np.uint8 or img.ndim != 2 or img.size == 0):
        assert isinstance(err, InputError) and "uint8" in str(err)
    if f is not None:
        assert f.points.ndim == 2 and f.points.shape[1] == 2 and len(f.points) == len(f.descriptors)
        assert_finite(f.points)


@given(a=images(), b=images(), focal=st.sampled_from([None, 150.0]), same=st.booleans())
@settings(deadline=None, max_examples=30)  # two detections and a fit per example
def test_estimate_rotation_any_images(a, b, focal, same):
    if same:
        b = a
    fit, err = call_api(features.estimate_rotation, a, b, focal_px=focal)
    if same and focal is None and fit is not None:
        pytest.fail(f"identical images self-calibrated a focal length of {fit.focal_px} px")
    if fit is not None:
        check_fit(fit)


def test_featureless_constant_and_identical_images():
    flat = np.full((120, 160), 128, np.uint8)
    with pytest.raises(DegenerateDataError, match="no features found"):
        features.estimate_rotation(flat, flat.copy(), focal_px=200.0)
    img = np.random.default_rng(0).integers(0, 256, (120, 160), dtype=np.uint8)
    with pytest.raises(DegenerateDataError, match="focal"):
        features.estimate_rotation(img, img.copy())
    fit = features.estimate_rotation(img, img.copy(), focal_px=200.0)
    assert abs(fit.pan_deg) < 1e-9 and abs(fit.tilt_deg) < 1e-9
    with pytest.raises(InputError, match="same size"):
        features.estimate_rotation(img, img[:100])


@given(bad=junk(), which=st.sampled_from(["descriptors", "points", "ratio", "other"]))
def test_match_junk(bad, which):
    img = np.random.default_rng(1).integers(0, 256, (96, 96), dtype=np.uint8)
    f = features.detect(img)
    g = features.Features(f.points, f.descriptors, f.binary)
    ratio = 0.8
    if which == "descriptors":
        g = features.Features(f.points, bad, f.binary)
    elif which == "points":
        g = features.Features(bad, f.descriptors, f.binary)
    elif which == "ratio":
        ratio = bad
    else:
        g = bad
    out, err = call_api(features.match, f, g, ratio)
    if out is not None:
        assert out[0].shape == out[1].shape and out[0].shape[1:] == (2,)


@given(v=st.sampled_from(SPECIAL_FLOATS + (-3.0, "abc", None)))
def test_estimate_rotation_bad_focal_and_size(v):
    _, err = call_api(features.estimate_rotation, pts1=X1, pts2=X2, focal_px=v, image_size=(W, H))
    if v is not None and not (isinstance(v, float) and np.isfinite(v) and v > 0):
        assert isinstance(err, InputError)
    _, err = call_api(features.estimate_rotation, pts1=X1, pts2=X2, focal_px=700.0, image_size=(v, H))
    assert isinstance(err, InputError)
