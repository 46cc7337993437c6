"""Detection, matching and ``estimate_rotation`` on rendered pairs of real photographs and on the real pairs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ptzcal.errors import DegenerateDataError, EstimationError, InputError, PtzcalWarning
from ptzcal.features import estimate_rotation
from tests.conftest import data_path

W, H = 640, 480


@pytest.fixture(scope="module")
def photos():
    """640x480 grayscale crops of three real photographs (cached for the module)."""
    from ptzcal.io.images import read_image
    from ptzcal.synth.pair import crop_resize

    files = [("sf-pair", "San_Francisco_2315.jpg"), ("panorama-outdoor1", "img2.jpg"),
             ("templering", "templeR0001.png")]
    return {f[0]: crop_resize(read_image(data_path(*f)), W, H) for f in files}


def render(img, pan_deg, tilt_deg, f, first_tilt_deg=0.0):
    from ptzcal.synth.pair import render_pair

    view2, truth = render_pair(img, np.radians(pan_deg), np.radians(tilt_deg), f, np.radians(first_tilt_deg))
    return view2, truth


@pytest.mark.parametrize("photo,pan,tilt,first", [("sf-pair", 3.0, -1.5, 0.0), ("sf-pair", -0.1, 0.1, 10.0),
                                                  ("panorama-outdoor1", -4.0, 2.0, -15.0),
                                                  ("templering", 2.0, 1.0, 5.0)])
def test_rendered_pair_known_focal(photos, pan, tilt, first, photo):
    view2, _ = render(photos[photo], pan, tilt, 800.0, first)
    fit = estimate_rotation(photos[photo], view2, focal_px=800.0, tilt1=np.radians(first))
    assert abs(fit.pan_deg - pan) < 0.01 and abs(fit.tilt_deg - tilt) < 0.01, (fit.pan_deg, fit.tilt_deg)
    assert fit.pure_rotation and fit.rms_px < 0.5


@pytest.mark.parametrize("sign", [1, -1])
def test_rendered_pair_large_rotation_full_and_focal(photos, sign):
    # 30 deg with a wide lens (f 400 px: 77 deg field of view) keeps enough overlap
    view2, _ = render(photos["sf-pair"], 30.0 * sign, 0.0, 400.0)
    fit = estimate_rotation(photos["sf-pair"], view2, motion="full")
    assert abs(fit.pan_deg - 30.0 * sign) < 0.05 and abs(fit.tilt_deg) < 0.05 and abs(fit.roll_deg) < 0.05
    assert abs(fit.focal_px - 400.0) / 400.0 < 0.005


def test_rendered_pair_pan_model_sign(photos):
    # camera turns right -> positive pan_deg (the rendering uses the convention, the fit must agree)
    view2, _ = render(photos["templering"], 2.0, 0.0, 900.0)
    fit = estimate_rotation(photos["templering"], view2, focal_px=900.0, motion="pan")
    assert fit.pan_deg > 0 and abs(fit.pan_deg - 2.0) < 0.01


@pytest.mark.parametrize("features", ["orb", "akaze"])
def test_other_detectors(photos, features):
    view2, _ = render(photos["sf-pair"], 2.5, 1.0, 800.0)
    fit = estimate_rotation(photos["sf-pair"], view2, focal_px=800.0, features=features)
    assert abs(fit.pan_deg - 2.5) < 0.03 and abs(fit.tilt_deg - 1.0) < 0.03


def test_identical_images_give_zero(photos):
    img = photos["sf-pair"]
    fit = estimate_rotation(img, img.copy(), focal_px=800.0)
    assert fit.pan_deg == pytest.approx(0.0, abs=1e-9) and fit.tilt_deg == pytest.approx(0.0, abs=1e-9)


def test_featureless_image_is_refused(photos):
    blank = np.full((H, W), 128, np.uint8)
    with pytest.raises(DegenerateDataError, match="featureless"):
        estimate_rotation(photos["sf-pair"], blank, focal_px=800.0)


def test_different_sizes_and_unreadable(photos, tmp_path):
    with pytest.raises(InputError, match="same size"):
        estimate_rotation(photos["sf-pair"], photos["sf-pair"][:400], focal_px=800.0)
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    with pytest.raises(InputError, match="cannot read as an image") as e:
        estimate_rotation(str(bad), str(bad))
    assert str(bad) in str(e.value)
    with pytest.raises(InputError, match="not found"):
        estimate_rotation(str(tmp_path / "missing.jpg"), str(bad))


def test_sf_pair_real(shared_data):
    # data README: focal near 2500 px, rotation near 8.7 deg mostly about the vertical axis, ~1.3 px RMS
    d = shared_data("sf-pair")
    fit = estimate_rotation(d / "San_Francisco_2315.jpg", d / "San_Francisco_2316.jpg", motion="full")
    angle = np.degrees(np.linalg.norm([fit.pan, fit.tilt, fit.roll]))
    assert 2400 < fit.focal_px < 2600
    assert 8.3 < angle < 8.9 and abs(fit.pan_deg) > 8.0
    # README's ~2600 homography inliers are for uncapped features; ptzcal caps SIFT at 8000 keypoints per image
    assert fit.pure_rotation and fit.rms_px < 2.0 and fit.inliers > 900


def test_alcatraz_pair_refused(shared_data):
    d = shared_data("alcatraz-pair")
    with pytest.raises(EstimationError, match=r"rotation model leaves \d+\.\d px RMS.*camera moved"):
        estimate_rotation(d / "alcatraz1.jpg", d / "alcatraz2.jpg", motion="full", fast=True)


def test_panorama_three_images(shared_data):
    # data README: f about 1280..1320 px, rotations about 29 and 33 deg; 1 and 3 barely overlap
    d = shared_data("panorama-outdoor1")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = estimate_rotation(*[d / f"img{k}.jpg" for k in (1, 2, 3)], motion="full", fast=True)
    assert 1250 < fit.focal_px < 1350 and fit.pure_rotation and fit.rms_px < 3.0
    a12 = np.degrees(np.linalg.norm(_rotvec(fit.images[1].R_1k)))
    a23 = np.degrees(np.linalg.norm(_rotvec(fit.images[2].R_1k @ fit.images[1].R_1k.T)))
    assert 30 < a12 < 34 and 27 < a23 < 31
    # the joint 1-2 and 2-3 agree with the independent pair fits within their standard errors
    f23 = estimate_rotation(d / "img2.jpg", d / "img3.jpg", motion="full", fast=True,
                            tilt1=fit.images[1].tilt)
    R23_joint = fit.images[2].R_1k @ fit.images[1].R_1k.T
    diff = np.degrees(np.linalg.norm(_rotvec(R23_joint.T @ f23.R12)))
    assert diff < 3 * np.degrees(np.hypot(f23.images[1].pan_se, f23.images[1].tilt_se)) + 0.05
    if fit.consistency_residual is None:
        assert any(issubclass(w.category, PtzcalWarning) for w in caught)
    else:
        assert fit.consistency_residual <= 3 * fit.consistency_se


def _rotvec(R):
    from ptzcal.geometry.rotations import rotvec_from_rotation

    return rotvec_from_rotation(R)


@pytest.mark.parametrize("fast", [False, True])
def test_sift_positions_have_no_offset_under_mirroring(photos, fast):
    # OpenCV's SIFT reports u + 0.25, v + 0.25 (2x upsampled first octave); detect() removes it. A keypoint of the
    # mirrored image, mapped back (u -> w - 1 - u), must land where the direct one is: 0.50 px apart without the fix.
    from ptzcal.features import detect, match

    g = photos["sf-pair"]
    f = detect(g, fast=fast)
    a, b = match(f, detect(g[:, ::-1].copy(), fast=fast))
    c, d = match(f, detect(g[::-1].copy(), fast=fast))
    assert len(a) > 50 and len(c) > 50
    assert abs(np.median(a[:, 0] - (W - 1 - b[:, 0]))) < 0.05
    assert abs(np.median(c[:, 1] - (H - 1 - d[:, 1]))) < 0.05


@pytest.mark.parametrize("binary", [False, True])
def test_match_is_mutual_ratio_tested_nearest_neighbour(rng, binary):
    # reference: explicit distances, Lowe's ratio on distances, mutual nearest neighbours
    from ptzcal.features import Features, match

    if binary:
        da, db = rng.integers(0, 256, (300, 32), dtype=np.uint8), rng.integers(0, 256, (250, 32), dtype=np.uint8)
        db[:120] = da[:120] ^ (rng.random((120, 32)) < 0.02).astype(np.uint8)   # 120 near-copies
        dist = np.unpackbits(da[:, None] ^ db[None], axis=2).sum(2).astype(float)
    else:
        da, db = rng.random((300, 64)).astype(np.float32), rng.random((250, 64)).astype(np.float32)
        db[:120] = da[:120] + rng.normal(0, 0.02, (120, 64)).astype(np.float32)
        dist = np.linalg.norm(da[:, None].astype(float) - db[None], axis=2)
    pa, pb = rng.uniform(0, 100, (300, 2)), rng.uniform(0, 100, (250, 2))
    x1, x2 = match(Features(pa, da, binary), Features(pb, db, binary), ratio=0.8)
    srt = np.sort(dist, axis=1)
    best = dist.argmin(1)
    ok = (srt[:, 0] < 0.8 * srt[:, 1]) & (dist.argmin(0)[best] == np.arange(300))
    assert len(x1) == ok.sum() >= 100
    assert np.array_equal(x1, pa[ok]) and np.array_equal(x2, pb[best[ok]])


def test_render_views_both_warped_with_the_stated_rotation(photos):
    from ptzcal.geometry.rotations import relative_rotation
    from ptzcal.synth.pair import render_views

    v1, v2, truth = render_views(photos["sf-pair"], np.radians(3.0), np.radians(-1.0), 800.0, np.radians(10.0))
    assert np.allclose(truth["R12"], relative_rotation(0.0, np.radians(10.0), np.radians(3.0), np.radians(9.0)))
    assert not np.array_equal(v1, photos["sf-pair"])  # view 1 is a warp too (same interpolation as view 2)
    fit = estimate_rotation(v1, v2, focal_px=800.0, tilt1=np.radians(10.0))
    assert abs(fit.pan_deg - 3.0) < 0.005 and abs(fit.tilt_deg + 1.0) < 0.005, (fit.pan_deg, fit.tilt_deg)


@pytest.mark.parametrize("photo,pan,tilt", [("sf-pair", 0.3, 0.0), ("panorama-outdoor1", 4.0, 1.5),
                                            ("sf-pair", -2.0, -3.0)])
def test_self_calibrated_errors_within_three_standard_errors(photos, photo, pan, tilt):
    # the reported standard errors are honest on rendered real photographs (both views warped, Lanczos-4):
    # focal, pan and tilt errors all within 3 SE (before the SIFT offset fix and with a one-sided bicubic
    # rendering, the 0.1 deg pan of the benchmark sweep was off by 15 SE)
    from ptzcal.synth.pair import render_views

    v1, v2, _ = render_views(photos[photo], np.radians(pan), np.radians(tilt), 700.0)
    fit = estimate_rotation(v1, v2)
    se, im = fit.standard_errors, fit.images[1]
    assert abs(fit.focal_px - 700.0) <= 3 * se["focal_px"], (fit.focal_px, se["focal_px"])
    assert abs(fit.pan_deg - pan) <= 3 * np.degrees(im.pan_se), (fit.pan_deg, np.degrees(im.pan_se))
    assert abs(fit.tilt_deg - tilt) <= 3 * np.degrees(im.tilt_se), (fit.tilt_deg, np.degrees(im.tilt_se))


def test_a_failing_optional_check_does_not_undo_the_joint_fit(monkeypatch, rng):
    # images 1 and 3 share 40 matches (enough to be tried) that no homography explains: the joint fit of 1-2, 2-3
    # stands, the optional 1-3 check is skipped with a warning naming both images (it used to raise "too few
    # inlier matches: 6 of 102" and throw the joint fit away)
    from ptzcal import features
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    cam = Intrinsics.from_focal(800.0, W, H)
    x = rng.uniform([0, 0], [W, H], (200, 2))
    R12 = relative_rotation(0, 0, np.radians(3), 0)
    R23 = relative_rotation(np.radians(3), 0, np.radians(6), np.radians(1))
    pairs = [(0, 1, x, transfer(rotation_homography(cam.K, R12), x)),
             (1, 2, x, transfer(rotation_homography(cam.K, R23), x)),
             (0, 2, rng.uniform([0, 0], [W, H], (40, 2)), rng.uniform([0, 0], [W, H], (40, 2)))]
    monkeypatch.setattr(features, "match_images", lambda *a, **k: features.MatchedPairs(pairs, "sift", [], 0.01))
    gray = np.zeros((H, W), np.uint8)
    with pytest.warns(PtzcalWarning, match=r"no consistency check .*image 1 and image 3 do not overlap.*joint fit "
                                            r"stands"):
        fit = features.estimate_rotation(gray, gray, gray, focal_px=800.0)
    assert abs(fit.images[1].pan - np.radians(3)) < 1e-9 and abs(fit.images[2].pan - np.radians(6)) < 1e-9
    assert fit.consistency_residual is None and [(p.i, p.j) for p in fit.pairs] == [(0, 1), (1, 2)]


def test_poor_coverage_warns_once_for_a_joint_fit_and_its_checks(monkeypatch, rng):
    from ptzcal import features
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    cam = Intrinsics.from_focal(800.0, W, H)
    R = [relative_rotation(0, 0, np.radians(p), 0) for p in (0.0, 1.0, 2.0)]
    tree = rng.uniform([400, 50], [560, 200], (120, 2))
    pairs = [(i, j, tree, transfer(rotation_homography(cam.K, R[j] @ R[i].T), tree) + rng.normal(0, 0.1, tree.shape))
             for i, j in ((0, 1), (1, 2), (0, 2))]
    monkeypatch.setattr(features, "match_images", lambda *a, **k: features.MatchedPairs(pairs, "sift", [], 0.01))
    gray = np.zeros((H, W), np.uint8)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = features.estimate_rotation(gray, gray, gray, focal_px=800.0)
    assert fit.consistency_residual is not None
    assert sum("the inliers cover" in str(w.message) for w in caught) == 1


# ---- issue 16: the default (coarse-to-fine, debiased) pipeline's accuracy and standard errors
def _pan_monte_carlo(moves: int):
    """ptzcal.synth.pair.pan_monte_carlo over four real photographs at 1280x960, f 1100 px (seed 2026: another seed
    than benchmarks/bench_pan.py's check, where ptzcal.matching's floor was calibrated)."""
    import cv2

    from ptzcal.synth.pair import crop_resize, pan_monte_carlo

    files = [("sf-pair", "San_Francisco_2315.jpg"), ("alcatraz-pair", "alcatraz1.jpg"),
             ("panorama-outdoor1", "img2.jpg"), ("merton1", "images", "001.jpg")]
    photos = [cv2.cvtColor(crop_resize(cv2.imread(str(data_path(*f))), 1280, 960), cv2.COLOR_BGR2GRAY) for f in files]
    mc = pan_monte_carlo(photos, moves, 1100.0, np.random.default_rng(2026))
    assert set(mc.features) == {"lk"}, mc.features
    return mc


@pytest.mark.slow
def test_default_pan_errors_match_their_standard_errors():
    # 16 random moves (pan 2..12 deg either way, tilt -5..5, first tilt -10..10). Measured: RMS error/SE 0.56..0.93
    # over the five parameters, focal RMS 0.0017 % (without the debiased pass: z 1.9..2.8, 0.013 %)
    mc = _pan_monte_carlo(16)
    assert all(0.5 <= v <= 1.5 for v in mc.rms().values()), mc.rms()
    assert max(mc.worst().values()) < 3.5, mc.z
    assert np.sqrt(np.mean(np.square(mc.focal_pct))) < 0.004, mc.focal_pct


def test_default_pan_errors_match_their_standard_errors_short():
    # the first 4 moves of the test above, its five parameters pooled (20 values). Measured: RMS 0.78, at most 2.3
    # (with SIFT's 0.01 px floor on these matches: RMS 0.16)
    mc = _pan_monte_carlo(4)
    z = np.concatenate(list(mc.z.values()))
    assert 0.5 <= np.sqrt(np.mean(z ** 2)) <= 1.5 and np.max(np.abs(z)) < 3.5, mc.z
    assert np.sqrt(np.mean(np.square(mc.focal_pct))) < 0.004, mc.focal_pct
