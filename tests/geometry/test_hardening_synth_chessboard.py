"""Hardening of chessboard.calibrate / detect_corners and the synthetic-data makers (issue 7).

Contract (``strategies.call_api``): a valid result (positive finite focal lengths, finite standard errors and
residuals) or an InputError / DegenerateDataError / EstimationError with a message.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal import chessboard
from ptzcal.errors import InputError
from ptzcal.synth import pair, rig, sweep
from tests.geometry.test_hardening_api import assert_finite
from tests.strategies import SPECIAL_FLOATS, call_api, float_arrays, junk

BOARD = chessboard.board_points(6, 4, 0.03)


def _views(n=4, seed=0):
    """Corners of BOARD seen by a known camera from n poses."""
    import cv2

    rng = np.random.default_rng(seed)
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    out = []
    for _ in range(n):
        rvec = rng.uniform(-0.4, 0.4, 3)
        tvec = np.array([-0.08, -0.05, 0.5]) + rng.uniform(-0.05, 0.05, 3)
        out.append(cv2.projectPoints(BOARD, rvec, tvec, K, None)[0].reshape(-1, 2))
    return out


VIEWS = _views()


def check_calibration(c) -> None:
    assert c.intrinsics.fx > 0 and c.intrinsics.fy > 0
    assert_finite(c.standard_errors)
    assert np.isfinite(c.rms_px) and np.all(np.isfinite(c.per_view_rms_px))


@given(data=st.data())
def test_calibrate_junk_in_any_argument(data):
    args = [[BOARD] * len(VIEWS), list(VIEWS), (640, 480), "k1k2"]
    k = data.draw(st.integers(0, 3))
    args[k] = data.draw(junk())
    c, _ = call_api(chessboard.calibrate, *args)
    if c is not None:
        check_calibration(c)


@st.composite
def bad_views(draw):
    views = [v.copy() for v in VIEWS]
    obj = [BOARD.copy() for _ in views]
    kind = draw(st.sampled_from(["nan", "huge", "tiny", "collinear", "all_same", "duplicate_view", "non_planar",
                                 "shuffled", "mirrored", "one_view", "wrong_width", "few_points"]))
    i = draw(st.integers(0, len(views) - 1))
    if kind == "nan":
        views[i][0, 0] = draw(st.sampled_from(SPECIAL_FLOATS[:3]))
    elif kind == "huge":
        views[i] = views[i] * 1e300
    elif kind == "tiny":
        views = [v * 1e-300 for v in views]
    elif kind == "collinear":
        views = [np.column_stack([v[:, 0], 0.5 * v[:, 0] + 3]) for v in views]
    elif kind == "all_same":
        views = [np.tile(v[:1], (len(v), 1)) for v in views]
    elif kind == "duplicate_view":
        views = [views[0]] * len(views)
    elif kind == "non_planar":
        obj = [np.column_stack([o[:, :2], np.random.default_rng(1).random(len(o))]) for o in obj]
    elif kind == "shuffled":
        views[i] = np.random.default_rng(2).permutation(views[i])
    elif kind == "mirrored":
        views = [np.column_stack([639 - v[:, 0], v[:, 1]]) for v in views]
    elif kind == "one_view":
        views, obj = views[:1], obj[:1]
    elif kind == "wrong_width":
        views[i] = np.column_stack([views[i], views[i][:, :1]])
    else:
        views[i], obj[i] = views[i][:3], obj[i][:3]
    return obj, views, kind


@given(case=bad_views(), model=st.sampled_from(["k1k2", "none", "k1k2p1p2k3"]))
@settings(deadline=None, max_examples=30)  # OpenCV calibrations: ~10 ms each
def test_calibrate_on_bad_views(case, model):
    obj, views, kind = case
    c, err = call_api(chessboard.calibrate, obj, views, (640, 480), model)
    if kind in ("nan", "huge", "wrong_width", "few_points"):
        assert isinstance(err, InputError), f"{kind}: {err!r}"
    if c is not None:
        check_calibration(c)


@given(img=float_arrays(st.sampled_from([(0, 5), (40, 40), (3, 3), (30, 30, 3)]), special=False, lo=0, hi=255),
       board=st.sampled_from([(6, 4), (1, 4), ("a", 3), (6, 4, 2), None, (6.5, 4), (10 ** 6, 3)]),
       as_uint8=st.booleans(), detector=st.sampled_from(["classic", "sb", "x"]))
def test_detect_corners_any_image(img, board, as_uint8, detector):
    if as_uint8:
        img = img.astype(np.uint8)
    corners, err = call_api(chessboard.detect_corners, img, board, detector)
    if corners is not None:
        assert_finite(corners)


RIG_ARGS = dict(rng_or_seed=0, n_points=20, noise_px=0.5, outlier_fraction=0.1, focal_px=1000.0,
                image_size=(640, 480), skew=0.0, aspect=1.0)


@given(key=st.sampled_from(sorted(RIG_ARGS)), bad=st.one_of(junk(), st.sampled_from([10 ** 12, -3, 0, 1e300])))
@settings(deadline=None)
def test_make_rig_bad_parameters(key, bad):
    kw = dict(RIG_ARGS)
    kw[key] = bad
    r, err = call_api(rig.make_rig, **kw)
    if r is not None:
        assert_finite(r)
        assert r.world.shape == (r.image.shape[0], 3)


SWEEP_ARGS = dict(rng_or_seed=0, n_frames=3, n_points=10, noise_px=0.5, pan_range_deg=(-5.0, 5.0),
                  tilt_range_deg=(-3.0, -1.0), zooms=(0.0,))


@given(key=st.sampled_from(sorted(SWEEP_ARGS)), bad=st.one_of(junk(), st.sampled_from([10 ** 12, -3, 0, 1e300])))
@settings(deadline=None, max_examples=40)  # a sweep builds a PTZ model and matches: a few ms each
def test_make_sweep_bad_parameters(key, bad):
    kw = dict(SWEEP_ARGS)
    kw[key] = bad
    s, err = call_api(sweep.make_sweep, **kw)
    if s is not None:
        assert np.all(np.isfinite(s.pan_deg)) and np.all(np.isfinite(s.tilt_deg))
        for p in s.pairs:
            assert_finite(p)


@given(bad=st.one_of(junk(), st.sampled_from([np.nan, np.inf, -1.0, 0.0])),
       which=st.sampled_from(["image", "pan", "focal"]))
def test_render_pair_bad_parameters(bad, which):
    img = np.random.default_rng(0).integers(0, 255, (40, 50), dtype=np.uint8)
    args = dict(image=img, pan=0.02, tilt=0.0, focal_px=60.0)
    args["focal_px" if which == "focal" else which] = bad
    out, err = call_api(pair.render_pair, **args)
    if out is not None:
        assert out[0].shape == args["image"].shape


def test_calibrate_refuses_nonpositive_focal_and_names_bad_views():
    with pytest.raises(InputError, match="view 1: model points must be"):
        chessboard.calibrate([BOARD, BOARD[:, :2]], VIEWS[:2], (640, 480))
    c = chessboard.calibrate([BOARD] * len(VIEWS), VIEWS, (640, 480), "k1k2")
    check_calibration(c)
