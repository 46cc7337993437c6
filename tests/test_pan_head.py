"""``pan`` on a head with its own errors (tilt-axis error 0.3 deg, base roll -0.2 deg) at 35 deg of tilt: synthetic
correspondences of the real head's motion, fitted as an ideal head's (off by 0.02-0.07 deg) and in the head's
readings (:func:`ptzcal.geometry.head.fit_in_head_readings`: within their standard errors, which Monte Carlo
confirms)."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.features import estimate_rotation
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.head import fit_in_head_readings, head_rotation

ERRORS = (float(np.radians(0.3)), float(np.radians(-0.2)))
TILT1_DEG = 35.0
CAM = Intrinsics(fx=1000.0, fy=1000.0, ox=639.5, oy=479.5, image_width=1280, image_height=960)


def head_pair(pan_deg, dtilt_deg, seed, n=3000, noise_px=0.3, errors=ERRORS):
    """Matched pixels (x1, x2) of the real head turning from readings (0, 35 deg) by (pan_deg, dtilt_deg)."""
    rng = np.random.default_rng(seed)
    tilt1 = np.radians(TILT1_DEG)
    R12 = head_rotation(np.radians(pan_deg), tilt1 + np.radians(dtilt_deg), *errors).T @ head_rotation(0.0, tilt1,
                                                                                                          *errors)
    K = CAM.K
    x1 = rng.uniform([0, 0], [1280, 960], (n, 2))
    q = np.column_stack([x1, np.ones(n)]) @ np.linalg.inv(K).T @ R12.T @ K.T
    x2 = q[:, :2] / q[:, 2:]
    seen = (q[:, 2] > 0) & (x2 >= 0).all(axis=1) & (x2 < [1280, 960]).all(axis=1)
    return x1[seen], x2[seen] + rng.normal(0.0, noise_px, (seen.sum(), 2))


def _fit(x1, x2, motion):
    return estimate_rotation(pts1=x1, pts2=x2, intrinsics=CAM, motion=motion, tilt1=np.radians(TILT1_DEG),
                             image_size=(1280, 960))


@pytest.mark.parametrize(("motion", "pan_deg", "dtilt_deg"), [("pan", 30.0, 0.0), ("pan-tilt", 20.0, 3.0),
                                                              ("full", 30.0, -4.0)])
def test_pan_in_head_readings_meets_the_truth_within_its_standard_errors(motion, pan_deg, dtilt_deg):
    z, ideal_off = [], []
    for seed in range(12):
        x1, x2 = head_pair(pan_deg, dtilt_deg, seed)
        full = _fit(x1, x2, "full")
        im = fit_in_head_readings(full, ERRORS, motion=motion).images[1]
        z.append([(np.degrees(im.pan) - pan_deg) / np.degrees(im.pan_se)]
                 + ([(np.degrees(im.tilt) - dtilt_deg) / np.degrees(im.tilt_se)] if motion != "pan" else [])
                 + ([np.degrees(im.roll) / np.degrees(im.roll_se)] if motion == "full" else []))
        if motion == "pan":
            assert im.tilt == im.roll == 0.0 and im.tilt_se is None  # held at the first image's
        ideal_off.append(np.degrees(full.images[1].tilt) - dtilt_deg)
    z = np.array(z)
    assert np.sqrt(np.mean(z ** 2)) < 1.6 and np.abs(z).max() < 4.0, z
    assert np.sqrt(np.mean(z ** 2)) > 0.4                      # standard errors neither tiny nor inflated
    # the ideal head's tilt: (0.3 - 0.2 cos 35) x sin(pan) = 0.046-0.068 deg off, ~100 of its standard errors
    assert np.min(np.abs(ideal_off)) > 0.04


def test_an_ideal_pan_tilt_fit_read_as_the_head_keeps_the_ideal_motions_bias():
    """Why pan fits the full motion and then holds the readings: the ideal head's pan-tilt motion (no roll) is not
    the real head's, and converting such a fit leaves several standard errors of tilt."""
    from ptzcal.errors import InputError
    from ptzcal.geometry.head import readings_from_ideal_angles

    x1, x2 = head_pair(30.0, 0.0, 0)
    ideal = _fit(x1, x2, "pan-tilt")
    im = ideal.images[1]
    a, _, _ = readings_from_ideal_angles([im.pan], [np.radians(TILT1_DEG) + im.tilt], [0.0], np.radians(TILT1_DEG),
                                         ERRORS)
    held = fit_in_head_readings(_fit(x1, x2, "full"), ERRORS, motion="pan-tilt").images[1]
    assert abs(a[0, 1]) > 4 * held.tilt_se and abs(held.tilt) < 3 * held.tilt_se
    with pytest.raises(InputError, match="full motion"):
        fit_in_head_readings(ideal, ERRORS, motion="pan-tilt")
    with pytest.raises(InputError, match="motion must be one of pan, pan-tilt, full, got 'tilt'"):
        fit_in_head_readings(ideal, ERRORS, motion="tilt")


def test_the_head_errors_standard_errors_widen_the_readings():
    x1, x2 = head_pair(30.0, 0.0, 1)
    full = _fit(x1, x2, "full")
    plain = fit_in_head_readings(full, ERRORS, motion="pan-tilt").images[1]
    wide = fit_in_head_readings(full, ERRORS, np.radians([0.012, 0.011]), motion="pan-tilt").images[1]
    assert (wide.pan, wide.tilt) == (plain.pan, plain.tilt)  # the errors' uncertainty does not move the estimate
    # Monte Carlo over the head errors (the fit held): the spread of the readings is what the errors' SEs added
    se = np.radians([0.012, 0.011])
    draws = np.random.default_rng(2).normal(ERRORS, se, (2000, 2))
    moved = np.array([[(im := fit_in_head_readings(full, tuple(d), se, motion="pan-tilt").images[1]).pan, im.tilt]
                      for d in draws])
    added = np.sqrt(np.array([wide.pan_se, wide.tilt_se]) ** 2 - np.array([plain.pan_se, plain.tilt_se]) ** 2)
    assert added[1] > 2 * plain.tilt_se                  # 30 deg from the first image the head errors dominate
    assert np.allclose(moved.std(axis=0), added, rtol=0.06)


@pytest.mark.parametrize(("motion", "pan_deg", "dtilt_deg"), [("pan", 20.0, 0.5), ("pan-tilt", 20.0, 0.0)])
def test_a_held_reading_that_moved_is_warned_about(motion, pan_deg, dtilt_deg):
    """The data contradict the motion (a tilt under pan; a roll under pan-tilt): a warning naming it, not a silent
    answer; the readings that do hold are not warned about."""
    import re
    import warnings

    from ptzcal.errors import PtzcalWarning
    from ptzcal.geometry.rotations import Rz

    x1, x2 = head_pair(pan_deg, dtilt_deg, 3)
    if motion == "pan-tilt":  # the camera rolled by 0.05 deg about its optical axis in image 2
        c = np.array([CAM.ox, CAM.oy])
        x2 = (x2 - c) @ Rz(np.radians(0.05))[:2, :2].T + c
    full = _fit(x1, x2, "full")
    # the scene turned clockwise in image 2 (x towards y): the camera rolled by -0.05 deg
    what = re.escape(f"the {motion} motion holds what the head's readings moved: image 2 ") + (
        re.escape("tilt +0.50") if motion == "pan" else r"roll -0\.0(49|50)")
    with pytest.warns(PtzcalWarning, match=what):
        fit_in_head_readings(full, ERRORS, np.radians([0.012, 0.011]), motion=motion)
    x1, x2 = head_pair(pan_deg, 0.0, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit_in_head_readings(_fit(x1, x2, "full"), ERRORS, np.radians([0.012, 0.011]), motion=motion)


def test_three_images_are_held_jointly_in_the_head_readings():
    """Images 2 and 3 fitted jointly with image 1 (pairs 1-2, 2-3, 1-3): each image's readings within 3 SE."""
    from ptzcal.geometry.rotation_fit import fit_rotations

    poses = [(0.0, 35.0), (15.0, 37.0), (30.0, 33.0)]
    B = [head_rotation(np.radians(p), np.radians(t), *ERRORS) for p, t in poses]
    rng, pairs = np.random.default_rng(6), []
    for i, j in [(0, 1), (1, 2), (0, 2)]:
        x1 = rng.uniform([0, 0], [1280, 960], (3000, 2))
        q = np.column_stack([x1, np.ones(len(x1))]) @ np.linalg.inv(CAM.K).T @ (B[j].T @ B[i]).T @ CAM.K.T
        x2 = q[:, :2] / q[:, 2:]
        seen = (q[:, 2] > 0) & (x2 >= 0).all(axis=1) & (x2 < [1280, 960]).all(axis=1)
        pairs.append((i, j, x1[seen], x2[seen] + rng.normal(0.0, 0.3, (seen.sum(), 2))))
    fit = fit_rotations(pairs, 3, CAM, motion="full", tilt1=np.radians(TILT1_DEG))
    ideal_off = max(abs(np.degrees(im.tilt) - (t - TILT1_DEG)) for im, (_, t) in zip(fit.images[1:], poses[1:],
                                                                                       strict=True))
    assert ideal_off > 0.03
    rows = fit_in_head_readings(fit, ERRORS, motion="pan-tilt").as_dict()["images"]
    for row, (p, t) in zip(rows, poses[1:], strict=True):
        se = row["standard_errors"]
        assert abs(row["pan_deg"] - p) < 3 * se["pan_deg"]
        assert abs(row["tilt_deg"] - (t - TILT1_DEG)) < 3 * se["tilt_deg"]
        assert "roll_deg" not in row


@pytest.mark.parametrize("motion", ["pan", "pan-tilt", "full"])
def test_the_first_tilts_standard_error_enters_through_the_readings_jacobian(motion):
    """A first tilt reading known to +-0.036 deg (a device tilt through its unit mapping): the readings' covariance
    grows by g g^T se^2, g their change per radian of the first tilt with the matches held; g is what refitting at
    the first tilt +-h gives (pan moves 0.3 deg per deg of first tilt at 30 deg of pan: 23 of its SEs for 0.036 deg)."""
    import warnings

    from ptzcal.features import estimate_rotation

    warnings.simplefilter("ignore")  # the refits 0.01 deg off move the held roll by 5 of its SEs: warned, rightly

    x1, x2 = head_pair(30.0, 0.0, 4)
    se1, h = np.radians(0.036), np.radians(0.01)
    plain = fit_in_head_readings(_fit(x1, x2, "full"), ERRORS, motion=motion).images[1]
    wide = fit_in_head_readings(_fit(x1, x2, "full"), ERRORS, motion=motion, tilt1_se=se1).images[1]
    assert wide.pan == plain.pan and wide.tilt == plain.tilt  # the estimate does not move
    refit = [fit_in_head_readings(estimate_rotation(pts1=x1, pts2=x2, intrinsics=CAM, motion="full",
                                                    tilt1=np.radians(TILT1_DEG) + s * h, image_size=(1280, 960)),
                                  ERRORS, motion=motion).images[1] for s in (1, -1)]
    names = ["pan", "tilt", "roll"][:{"pan": 1, "pan-tilt": 2, "full": 3}[motion]]
    for name in names:
        g = (getattr(refit[0], name) - getattr(refit[1], name)) / (2 * h)
        added = np.sqrt(getattr(wide, f"{name}_se") ** 2 - getattr(plain, f"{name}_se") ** 2)
        assert added == pytest.approx(abs(g) * se1, rel=0.02, abs=1e-9), name
    assert np.sqrt(wide.pan_se ** 2 - plain.pan_se ** 2) > 10 * plain.pan_se


@pytest.mark.parametrize("zoom_changed", [True, False])
def test_holding_the_readings_conditions_the_focal_lengths_too(zoom_changed):
    """pan-tilt holds the roll: the conditioning moves and narrows the focal length(s) with the readings (they
    correlate with the roll), jointly. Monte Carlo over 30 seeds: the conditioned focal lengths meet the truth
    within their standard errors (RMS z 0.7-1.35), which are well below the full fit's (0.083 vs 0.142 px for
    --zoom-changed's f2); the old code kept the full fit's values and SEs."""
    import warnings

    from ptzcal.zoom_pan import estimate_zoom_rotation

    warnings.simplefilter("ignore")  # a few seeds' held roll beyond 5 SE: warned, not what this checks
    z, narrower = [], []
    for seed in range(30):
        x1, x2 = head_pair(20.0, 3.0, seed)
        if zoom_changed:
            fit = estimate_zoom_rotation(pts1=x1, pts2=x2, intrinsics=CAM, zoom_changed=True, motion="full",
                                         tilt1=np.radians(TILT1_DEG), image_size=(1280, 960))
            held = fit_in_head_readings(fit, ERRORS, motion="pan-tilt")
            pairs = [(im.focal_px, im.focal_se, fim.focal_se) for im, fim in zip(held.images, fit.images, strict=True)]
        else:
            fit = estimate_rotation(pts1=x1, pts2=x2, motion="full", tilt1=np.radians(TILT1_DEG),
                                    image_size=(1280, 960))
            held = fit_in_head_readings(fit, ERRORS, motion="pan-tilt")
            pairs = [(held.intrinsics.fx, held.standard_errors["focal_px"], fit.standard_errors["focal_px"])]
            assert held.intrinsics.fy == held.intrinsics.fx and held.as_dict()["focal_px"] == held.intrinsics.fx
        z.append([(f - 1000.0) / se for f, se, _ in pairs])
        narrower.append([se / full_se for _, se, full_se in pairs])
    z = np.array(z)
    assert np.all((0.7 < np.sqrt(np.mean(z ** 2, axis=0))) & (np.sqrt(np.mean(z ** 2, axis=0)) < 1.35)), z
    assert np.max(narrower) < 0.8, np.max(narrower)


def test_what_the_held_reading_check_cannot_see_is_reported():
    """--motion pan after 30 deg of pan at 35 deg: a real tilt of 0.02 deg is far below what the check warns about
    (5 SE of the held tilt, the head errors' included: ~0.04 deg) yet shifts pan by several of its SEs. The report
    says so: the warning threshold, the shift per degree of real tilt (which predicts the shift within 10 %) and the
    tilt that shifts pan by one SE (below the threshold)."""
    import warnings

    se = np.radians([0.012, 0.011])
    ims, reports = [], []
    for dt in (0.0, 0.02):
        x1, x2 = head_pair(30.0, dt, 1)
        report = []
        with warnings.catch_warnings():
            warnings.simplefilter("error")          # not warned: the check cannot see it
            ims.append(fit_in_head_readings(_fit(x1, x2, "full"), ERRORS, se, motion="pan",
                                            held_report=report).images[1])
        reports.append(report)
    tilt = next(r for r in reports[0] if r["reading"] == "tilt")
    assert tilt["image"] == 2 and 0.03 < tilt["warned_beyond_deg"] < 0.05
    shift = np.degrees(ims[1].pan - ims[0].pan)
    assert abs(shift) > 3 * np.degrees(ims[0].pan_se)                  # several SE, unwarned
    # the shift per degree predicts it (matches 100x less noisy: the two pairs' noise draws then do not matter;
    # the conditioning's map does not depend on the noise level)
    quiet = [fit_in_head_readings(_fit(*head_pair(30.0, dt, 1, noise_px=0.003), "full"), ERRORS, se,
                                  motion="pan").images[1].pan for dt in (0.0, 0.02)]
    assert np.degrees(quiet[1] - quiet[0]) == pytest.approx(tilt["shift_per_deg"]["pan_deg"] * 0.02, rel=0.05)
    assert tilt["one_se_shift_at_deg"] < tilt["warned_beyond_deg"] / 5
