"""Coarse-to-fine correspondences (ptzcal.matching) on rendered pairs of a real photograph, with the true homography."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal import matching
from ptzcal.errors import EstimationError
from ptzcal.geometry.homography import transfer
from tests.conftest import data_path

W, H = 960, 720
F = 900.0


@pytest.fixture(scope="module")
def pair():
    """Both views of a head turning pan 6, tilt -2.5 deg from tilt 4 over a real photograph (f 900 px)."""
    import cv2

    from ptzcal.synth.pair import crop_resize, render_views

    photo = crop_resize(cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")), cv2.IMREAD_GRAYSCALE), W, H)
    v1, v2, truth = render_views(photo, np.radians(6.0), np.radians(-2.5), F, np.radians(4.0))
    return v1, v2, np.asarray(truth["homography"])


def test_coarse_homography_is_within_a_pixel(pair):
    v1, v2, H_true = pair
    H, x1, x2, mask = matching.coarse_homography(v1, v2)
    assert H is not None and mask.sum() >= matching.MIN_COARSE_INLIERS
    grid = np.stack(np.meshgrid(np.linspace(100, W - 100, 7), np.linspace(100, H - 100, 5)), -1).reshape(-1, 2)
    assert np.max(np.linalg.norm(transfer(H, grid) - transfer(H_true, grid), axis=1)) < 1.5


def test_fine_correspondences_are_sub_pixel_and_spread(pair):
    v1, v2, H_true = pair
    m = matching.match_coarse_to_fine(v1, v2)
    assert m is not None and len(m.pts1) >= 300
    err = np.linalg.norm(m.pts2 - transfer(H_true, m.pts1), axis=1)
    # Lucas-Kanade after the warp: hundredths of a pixel (SIFT on the same pair: about 0.1 px)
    assert np.median(err) < 0.03 and np.percentile(err, 99) < 0.2
    assert np.all(m.fb_px <= matching.FB_MAX_PX)
    # corners at whole pixels of image 1 (read without interpolation), spread over the frame
    assert np.array_equal(m.pts1, np.rint(m.pts1))
    assert np.ptp(m.pts1[:, 0]) > 0.7 * W and np.ptp(m.pts1[:, 1]) > 0.7 * H


def test_second_pass_removes_the_pixel_locking_bias(pair):
    # with the coarse homography alone, every window moves by a similar fraction of a pixel and LK's bilinear
    # interpolation biases them alike; later passes (predicted by the previous pass's homography) shrink it
    v1, v2, H_true = pair
    H, *_ = matching.coarse_homography(v1, v2)
    bias = []
    for passes in (1, matching.LK_PASSES):
        x1, x2, _, _ = matching.refine_correspondences(v1, v2, H, passes=passes)
        bias.append(np.linalg.norm(np.mean(x2 - transfer(H_true, x1), axis=0)))
    assert bias[1] < 0.25 * bias[0] and bias[1] < 0.004, bias


def test_featureless_or_unrelated_images_give_none_or_refuse(pair):
    v1, _, _ = pair
    blank = np.full_like(v1, 128)
    assert matching.match_coarse_to_fine(v1, blank) is None
    with pytest.raises(EstimationError, match="too few coarse matches"):
        matching.match_coarse_to_fine(v1, blank, strict=True, source="b.png")


def test_lk_track_forward_backward_check_flags_lost_points(pair):
    v1, _, _ = pair
    rng = np.random.default_rng(4)
    pts = rng.uniform([50, 50], [W - 50, H - 50], (200, 2))
    shifted = np.roll(v1, (3, -2), axis=(0, 1))          # the whole image moved by (-2, +3) px
    p2, ok, fb = matching.lk_track(v1, shifted, pts)
    assert ok.mean() > 0.8
    np.testing.assert_allclose(np.median(p2[ok] - pts[ok], axis=0), [-2.0, 3.0], atol=0.02)
    noise = rng.integers(0, 255, v1.shape, dtype=np.uint8)  # nothing to track: most points fail the check
    assert matching.lk_track(v1, noise, pts)[1].mean() < 0.2


@pytest.mark.slow
def test_coarse_homography_of_a_40_megapixel_pair():
    """At 7744x5168 the ORB step runs 12x downscaled: its MAGSAC threshold follows the downscale (a fixed 3 px
    rejected most true matches there, 64 of 729 kept, and the pair fell back to full-resolution SIFT, 9.3 GB).
    The coarse homography is within 1.5 px of the downscaled image, as at 1280 px above."""
    import cv2

    from ptzcal.synth.pair import crop_resize, render_views

    w, h, f = 7744, 5168, 7000.0
    photo = crop_resize(cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")), cv2.IMREAD_GRAYSCALE), w, h)
    v1, v2, truth = render_views(photo, np.radians(3.0), np.radians(1.0), f, 0.0)
    H, x1, x2, mask = matching.coarse_homography(v1, v2)
    assert H is not None and mask.sum() >= matching.MIN_COARSE_INLIERS, (mask.sum(), len(mask))
    s = max(w, h) / matching.COARSE_MAX_SIDE
    grid = np.stack(np.meshgrid(np.linspace(500, w - 1500, 7), np.linspace(500, h - 500, 5)), -1).reshape(-1, 2)
    err = np.linalg.norm(transfer(H, grid) - transfer(np.asarray(truth["homography"]), grid), axis=1)
    assert np.max(err) < 1.5 * s, (np.max(err), s)


def test_thread_map_keeps_order_and_raises_the_first_error_in_item_order():
    assert matching.thread_map(lambda k: k * k, range(7)) == [0, 1, 4, 9, 16, 25, 36]
    assert matching.thread_map(len, []) == []

    def boom(k):
        if k in (2, 4):
            raise ValueError(f"item {k}")
        return k

    with pytest.raises(ValueError, match="item 2"):
        matching.thread_map(boom, range(6), workers=3)


def test_default_pan_imports_neither_concurrent_futures_nor_numpy_ma(tmp_path):
    """The default path imports only what it uses (issue 16): concurrent.futures (with logging, queue) and
    numpy.ma (which np.median and np.percentile import) cost more than the work they would do on a pair."""
    import subprocess
    import sys

    import cv2

    from ptzcal.synth.pair import render_views

    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur((rng.random((480, 640)) * 255).astype(np.uint8), (0, 0), 1.5)
    v1, v2, _ = render_views(img, np.radians(3.0), np.radians(1.0), 600.0)
    files = [tmp_path / "a.png", tmp_path / "b.png"]
    for f, v in zip(files, (v1, v2), strict=True):
        cv2.imwrite(str(f), v)
    code = ("import sys\nfrom ptzcal.cli.main import main\nsys.argv = ['ptzcal', 'pan', sys.argv[1], sys.argv[2], "
            "'--format', 'json']\ntry:\n    main()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
            "print([m for m in ('concurrent.futures', 'numpy.ma', 'scipy') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code, *map(str, files)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def _smooth_error_px(x1, x2, H_true):
    """RMS (px) of the errors' smooth part (their least-squares fit by polynomials of degree <= 2 over the frame,
    what a focal length and rotation absorb) and RMS of the errors."""
    e = x2 - transfer(H_true, x1)
    c = (x1 - [W / 2, H / 2]) / [W / 2, H / 2]
    A = np.stack([c[:, 0] ** i * c[:, 1] ** j for i in range(3) for j in range(3 - i)], axis=1)
    smooth = A @ np.linalg.lstsq(A, e, rcond=None)[0]
    return float(np.sqrt(np.mean(smooth ** 2))), float(np.sqrt(np.mean(e ** 2)))


def test_debiased_pass_removes_the_smooth_interpolation_error(pair):
    # the warp reads image 2 at the phase frac(H x1) and shifts it by an odd function of that phase, a smooth field
    # over the frame that more corners do not average; the debiased last pass (two shifted warps, a control track
    # on image 1, a blur: ptzcal pan's default) leaves a third of it (measured: 0.0029 -> 0.0011 px; total RMS
    # 0.018 -> 0.008 px)
    v1, v2, H_true = pair
    H, *_ = matching.coarse_homography(v1, v2)
    plain = matching.refine_correspondences(v1, v2, H)
    debiased = matching.refine_correspondences(v1, v2, H, debias=True)
    (s_plain, r_plain), (s_deb, r_deb) = _smooth_error_px(*plain[:2], H_true), _smooth_error_px(*debiased[:2], H_true)
    assert s_deb < 0.5 * s_plain and s_deb < 0.002, (s_plain, s_deb)
    assert r_deb < 0.6 * r_plain and len(debiased[0]) >= 0.95 * len(plain[0]), (r_plain, r_deb)


def test_debiased_pass_is_exact_on_identical_images(pair):
    # the control track on image 1 runs from the same start through the same kernels: nothing is left over
    v1, _, _ = pair
    x1, x2, _, H = matching.refine_correspondences(v1, v1.copy(), np.eye(3), debias=True)
    assert len(x1) > 300 and np.max(np.abs(x2 - x1)) < 1e-9 and np.allclose(H, np.eye(3), atol=1e-12)


def test_debiased_pass_sees_an_error_of_thousandths_in_the_homography_at_any_drift(pair):
    # two frames of a camera that did not move, or drifted by a fraction of a pixel: the pass is given the previous
    # pass's homography, a few thousandths of a pixel from the true shift t0. An 8-bit warp that reads image 2 at
    # whole pixels rounds such an error back to the image itself and Lucas-Kanade returns the homography's error as
    # the answer: with fixed shifts 0 and 1/2, 0.6 of it came back at t0 = 0; with fixed 1/4 and 3/4, 0.56-0.60 at
    # t0 = (1/4, 1/4) and (3/4, 3/4) (a quarter-pixel diagonal drift). The shifts follow the pair's phase now: at
    # most 0.11 of it at any of these t0 (40 draws)
    import cv2

    v1, _, _ = pair
    x1 = matching.corners_for_tracking(v1)
    x1 = x1[np.all((x1 > 30) & (x1 < [W - 31, H - 31]), axis=1)]
    rng = np.random.default_rng(7)

    def shift(t):
        return np.array([[1.0, 0.0, t[0]], [0.0, 1.0, t[1]], [0.0, 0.0, 1.0]])

    for t0 in ([0.25, 0.25], [0.75, 0.75], [0.0, 0.0], [0.5, 0.5]):
        moved = cv2.warpAffine(v1.astype(np.float32), shift(-np.array(t0))[:2], (W, H), flags=cv2.INTER_CUBIC)
        v2 = np.clip(np.rint(moved + rng.normal(0.0, 2.0, moved.shape)), 0, 255).astype(np.uint8)
        err = rng.uniform(0.002, 0.005, 2) * rng.choice([-1.0, 1.0], 2)
        x2, ok = matching._debiased_forward(v1, v2, shift(t0), x1, x1)
        x2_err, ok_err = matching._debiased_forward(v1, v2, shift(np.add(t0, err)), x1, x1)
        ok &= ok_err
        back = np.mean(x2_err[ok] - x2[ok], axis=0) / err
        assert ok.mean() > 0.95 and np.all(np.abs(back) < 0.15), (t0, err, back)


def test_refine_default_runs_the_plain_passes_only(pair, monkeypatch):
    # track and zoom pan call refine_correspondences without debias: their passes stay the plain ones, the debiased
    # pass (_debiased_forward) never runs; with debias=True it runs once, for the last pass
    v1, v2, _ = pair
    H, *_ = matching.coarse_homography(v1, v2)
    calls = []
    debiased_forward = matching._debiased_forward

    def counted(*args):
        calls.append(len(args[3]))
        return debiased_forward(*args)

    monkeypatch.setattr(matching, "_debiased_forward", counted)
    x1, x2, _, _ = matching.refine_correspondences(v1, v2, H)
    assert calls == [] and len(x1) > 300
    matching.refine_correspondences(v1, v2, H, debias=True)
    assert len(calls) == 1, calls


def test_debias_shifts_keep_agreeing_phases_off_whole_pixels_and_moving_pairs_fixed(pair):
    # where the phases of H x1 agree (any sub-pixel drift), both warps read image 2 at least 1/8 px from whole pixels
    # on both axes, half a pixel apart, at multiples of 1/4 (where the control tracks' bias cancels); on a turn of
    # 6 degrees, whose phases cycle over the frame, the fixed 1/4 and 3/4 px
    v1, _, H_true = pair
    x1 = matching.corners_for_tracking(v1)
    for tx in np.arange(0.0, 1.0, 1.0 / 32):
        for ty in (0.0, 0.125, 0.25, 0.3, 0.5, 0.75, 0.9):
            T = np.array([[1.0, 0.0, 3.0 + tx], [0.0, 1.0, -2.0 + ty], [0.0, 0.0, 1.0]])
            s = matching._debias_shifts(T, x1)
            reads = (np.array([tx, ty]) + s) % 1.0
            assert np.all(np.minimum(reads, 1.0 - reads) >= 0.125 - 1e-9), (tx, ty, s)
            assert np.allclose(s[1] - s[0], 0.5) and np.allclose(4 * s, np.rint(4 * s)), s
    assert np.array_equal(matching._debias_shifts(H_true, x1), [[0.25, 0.25], [0.75, 0.75]])
