"""ptzcal.zoom_pan on images: the Lucas-Kanade matches of a zoomed pair (``features="lk"``, the default), against
the truth of pairs rendered from a real photograph (ptzcal.synth.pair.render_zoom_pair, benchmarks/bench_zoom_pair.py's
pairs)."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from ptzcal.errors import EstimationError, PtzcalWarning
from ptzcal.synth.pair import ZoomPairScene, render_zoom_pair, zoom_pair_errors
from ptzcal.zoom_pan import estimate_zoom_rotation

RATIO = ZoomPairScene().ratio


@pytest.fixture(scope="module")
def photo():
    from tests.conftest import data_path

    return cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))


def _fit(photo, zoom, features=None, rng=None, noise_gray=0.0):
    s, model, frames = render_zoom_pair(photo, zoom, rng, noise_gray)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PtzcalWarning)
        fit = estimate_zoom_rotation(*frames, model=model, zooms=[0.0, 1.0], tilt1=np.radians(s.tilt_deg[0]),
                                     features=features)
    return s, fit, [str(w.message) for w in caught if issubclass(w.category, PtzcalWarning)]


def test_lk_pins_both_focals_and_the_rotation_at_a_wide_zoom(photo):
    s, fit, warned = _fit(photo, 1.0)
    assert fit.features == "lk" and not warned  # every pair refined by Lucas-Kanade, none left to the detector
    for im, k in zip(fit.images, s.intrinsics, strict=True):
        # measured 0.0005 % (SE 0.003 %) on the idle machine's run; 4 SE and 0.02 % stated
        assert abs(im.focal_px - k.fx) < min(4 * im.focal_se, 2e-4 * k.fx)
    assert abs(fit.pan_deg - s.pairs[0].pan_deg) < 1e-3 and abs(fit.tilt_deg - s.pairs[0].tilt_deg) < 1e-3
    ratio = fit.images[1]
    assert abs(ratio.focal_ratio - RATIO) < 4 * ratio.focal_ratio_se
    d = fit.as_dict()
    assert d["features"] == "lk" and d["images"][1]["focal_ratio_se"] == ratio.focal_ratio_se
    # the detector's matches alone (the previous default) are several times less precise
    _, sift, _ = _fit(photo, 1.0, "sift")
    assert sift.features == "sift" and sift.images[0].focal_se > 4 * fit.images[0].focal_se


def test_a_narrow_field_of_view_warns_and_pins_the_zoom_ratio(photo):
    s, fit, warned = _fit(photo, 10.0)
    a, b = fit.images
    assert a.focal_se > 1e-3 * a.focal_px  # 9000 px, a 6 deg field of view: not pinned to 0.1 % by one pair
    assert len(warned) == 1 and "focal_ratio" in warned[0] and "f2/f1" in warned[0]
    for im, k in zip(fit.images, s.intrinsics, strict=True):
        assert abs(im.focal_px - k.fx) < 4 * im.focal_se
    # the ratio: its standard error is 1000 times smaller than the focal lengths' (measured 4e-6 against 2e-3)
    assert b.focal_ratio_se < 0.01 * b.focal_se / b.focal_px
    assert abs(b.focal_ratio - RATIO) < 4 * b.focal_ratio_se + 1e-6


def test_a_refusal_without_distortion_names_the_lens(rng):
    from ptzcal.geometry.rotations import relative_rotation

    # a camera that turned, zoomed and moved in front of a scene at 2 and 6 m: refused as "the camera moved"
    K1, K2 = (np.array([[f, 0, 639.5], [0, f, 479.5], [0, 0, 1]]) for f in (1000.0, 1500.0))
    x1 = rng.uniform([0, 0], [1280, 960], (400, 2))
    X = (np.column_stack([x1, np.ones(len(x1))]) @ np.linalg.inv(K1).T) * rng.choice([2.0, 6.0], len(x1))[:, None]
    x2h = (X @ relative_rotation(0, 0, np.radians(3), 0).T + [-0.3, 0, 0]) @ K2.T
    x2 = x2h[:, :2] / x2h[:, 2:]
    with pytest.raises(EstimationError, match="camera moved.*lens distorts.*--intrinsics MODEL"):
        estimate_zoom_rotation(pts1=x1, pts2=x2, image_size=(1280, 960))
    # the hint is not given when the distortion was given (the model's at the zoom readings)
    from ptzcal.model import PTZModel, UnitMapping, ZoomStep

    steps = tuple(ZoomStep(z, f, f, 639.5, 479.5, distortion_model="plumb_bob", distortion=(-0.01, 0, 0, 0, 0))
                  for z, f in ((0.0, 1000.0), (1.0, 1500.0)))
    model = PTZModel(camera_name="t", image_width=1280, image_height=960, zoom_table=steps,
                     pan_units=UnitMapping(1.0), tilt_units=UnitMapping(1.0))
    with pytest.raises(EstimationError) as exc:
        estimate_zoom_rotation(pts1=x1, pts2=x2, image_size=(1280, 960), model=model, zooms=[0.0, 1.0])
    assert "lens distorts" not in str(exc.value)


def test_standard_errors_match_the_scatter_over_jittered_renders(photo):
    """Monte Carlo on the benchmark's renders (seeded; another seed than the benchmark's): at 10x to 15x the focal
    lengths' and their ratio's scatter over 12 jittered, noisy renders match their mean standard errors. Last
    round's renders (no lens PSF) gave ratio 0.52 and f1 1.27-1.89 here."""
    rng = np.random.default_rng(2026)
    runs = []
    for _ in range(12):
        s, fit, _ = _fit(photo, 10.0, rng=rng, noise_gray=1.0)
        err, se = zoom_pair_errors(fit, s)
        runs.append({"err": err, "se": se, "z": max(abs(err[k]) / se[k] for k in err)})
    for key in ("f1", "ratio"):
        ratio = np.std([r["err"][key] for r in runs], ddof=1) / np.mean([r["se"][key] for r in runs])
        # 12 trials: the sample std is within about +-21 % of sigma; 1.6 is 3 of those sampling errors
        assert 1 / 1.6 < ratio < 1.6, (key, ratio)
    # and every error is within 3.5 of its own standard error
    assert max(r["z"] for r in runs) < 3.5
