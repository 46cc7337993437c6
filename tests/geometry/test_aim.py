"""Aiming and prediction (ptzcal.geometry.aim) against known truths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import InputError
from ptzcal.geometry.aim import (
    aim,
    aim_shortcut,
    in_image,
    predict,
    rays_from_pixels,
)
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.kinematics import plan_move, slew_time
from ptzcal.geometry.rotations import base_from_camera, pan_tilt_from_direction, relative_rotation, wrap_angle
from tests.strategies import intrinsics, pan_tilt

K0 = np.array([[1000.0, 0, 640], [0, 1000, 360], [0, 0, 1]])
CAM0 = Intrinsics(fx=1000, fy=1000, ox=640, oy=360, image_width=1281, image_height=721)


def pixels_in(cam, fracs):
    """Pixels at fractions of the image (may lie up to half an image outside it)."""
    f = np.asarray(fracs, dtype=np.float64).reshape(-1, 2)
    return f * [cam.image_width - 1, cam.image_height - 1]


fractions = st.lists(st.tuples(st.floats(-0.5, 1.5), st.floats(-0.5, 1.5)), min_size=1, max_size=8)


@settings(deadline=None)
@given(cam=intrinsics(skew=True), pose=pan_tilt(80.0), fracs=fractions)
def test_target_lands_on_principal_point(cam, pose, fracs):
    px = pixels_in(cam, fracs)
    r = aim(cam, px, *pose)
    # independent check: rotate the rays with R12 and project with K (no predict)
    R12 = relative_rotation(pose[0], pose[1], r.pan, r.tilt)  # (N, 3, 3)
    d2 = np.einsum("nij,nj->ni", R12, rays_from_pixels(cam.K, px)) @ cam.K.T
    uv = d2[:, :2] / d2[:, 2:]
    assert np.all(d2[:, 2] > 0)
    np.testing.assert_allclose(uv, np.broadcast_to([cam.ox, cam.oy], uv.shape), rtol=0, atol=1e-6)
    # the commanded change is consistent with the targets, pan wrapped to (-pi, pi]
    np.testing.assert_allclose(wrap_angle(pose[0] + r.delta_pan - r.pan), 0, atol=1e-12)
    np.testing.assert_allclose(pose[1] + r.delta_tilt, r.tilt, atol=1e-12)
    assert np.all(r.delta_pan > -np.pi) and np.all(r.delta_pan <= np.pi)
    # and the fast path equals docs/aiming.md written out: pan_tilt_from_direction(B(pan, tilt) d_cam)
    ref_pan, ref_tilt = pan_tilt_from_direction(rays_from_pixels(cam.K, px) @ base_from_camera(*pose).T)
    np.testing.assert_allclose(wrap_angle(r.pan - ref_pan), 0, atol=1e-12)
    np.testing.assert_allclose(r.tilt, ref_tilt, atol=1e-12)


@settings(deadline=None)
@given(cam=intrinsics(skew=True), pose=pan_tilt(80.0), fracs=fractions)
def test_predict_and_center_invert_each_other(cam, pose, fracs):
    px = pixels_in(cam, fracs)
    r = aim(cam, px, *pose)
    centre = np.tile([cam.ox, cam.oy], (len(px), 1))
    fwd = predict(cam, px, pose, (r.pan, r.tilt))  # pixel -> principal point
    np.testing.assert_allclose(fwd.pixels, centre, rtol=0, atol=1e-6)
    back = predict(cam, centre, (r.pan, r.tilt), pose)  # principal point -> the original pixel
    assert np.all(back.in_front)
    np.testing.assert_allclose(back.pixels, px, rtol=0, atol=1e-6)


def test_sign_pixel_right_of_centre_needs_positive_pan():
    r = aim(K0, [[740.0, 360.0], [540.0, 360.0]])
    assert r.delta_pan[0] > 0 and r.delta_pan[1] < 0
    np.testing.assert_allclose(r.delta_pan_deg, [np.degrees(np.arctan(0.1)), -np.degrees(np.arctan(0.1))])
    np.testing.assert_allclose(r.delta_tilt, 0, atol=1e-15)


def test_sign_pixel_above_centre_needs_positive_tilt():
    r = aim(K0, [[640.0, 260.0], [640.0, 460.0]])  # v down: 260 is above the centre
    assert r.delta_tilt[0] > 0 and r.delta_tilt[1] < 0
    np.testing.assert_allclose(r.delta_tilt_deg, [np.degrees(np.arctan(0.1)), -np.degrees(np.arctan(0.1))])
    np.testing.assert_allclose(r.delta_pan, 0, atol=1e-15)


def test_aim_at_tilt_differs_from_shortcut_by_about_half_a_degree():
    # docs/aiming.md: the shortcut atan((u - ox) / fx) is wrong by about half a degree at 15 deg of tilt
    # near the image corner. That holds for a narrow lens: 1920x1080, f = 6000 px (18 deg wide).
    cam = Intrinsics.from_focal(6000.0, 1920, 1080)
    corner = [[1919.0, 0.0]]
    exact = aim(cam, corner, 0.0, np.radians(15))
    short = aim_shortcut(cam, corner, 0.0, np.radians(15))
    err = float(np.degrees(exact.pan - short.pan)[0])
    assert 0.45 < err < 0.65, err
    # ... and the shortcut's pose leaves the target visibly off the principal point
    off = predict(cam, corner, (0.0, np.radians(15)), (short.pan[0], short.tilt[0])).pixels[0]
    assert np.hypot(off[0] - cam.ox, off[1] - cam.oy) > 30


def test_shortcut_is_exact_on_the_horizon_line_at_zero_tilt():
    px = np.column_stack([np.linspace(0, 1280, 9), np.full(9, 360.0)])
    np.testing.assert_allclose(aim(K0, px).pan, aim_shortcut(K0, px).pan, atol=1e-14)


def test_wrap_around_across_180_takes_the_short_way():
    # at pan 175 deg, a pixel 10 deg to the right: target -175 deg, change +10 (not -350)
    u = 640 + 1000 * np.tan(np.radians(10))
    r = aim(K0, [[u, 360.0]], pan=np.radians(175))
    np.testing.assert_allclose(r.pan_deg, [-175.0], atol=1e-9)
    np.testing.assert_allclose(r.delta_pan_deg, [10.0], atol=1e-9)
    r = aim(K0, [[640 - (u - 640), 360.0]], pan=np.radians(-175))
    np.testing.assert_allclose(r.pan_deg, [175.0], atol=1e-9)
    np.testing.assert_allclose(r.delta_pan_deg, [-10.0], atol=1e-9)


def test_pose_arrays_broadcast_like_a_loop(rng):
    px = rng.uniform(0, 1280, (20, 2))
    pans, tilts = rng.uniform(-3, 3, 20), rng.uniform(-1.3, 1.3, 20)
    r = aim(CAM0, px, pans, tilts)
    one = [aim(CAM0, px[i], pans[i], tilts[i]) for i in range(3)]
    np.testing.assert_allclose(r.pan[:3], [o.pan[0] for o in one], atol=1e-15)
    np.testing.assert_allclose(r.tilt[:3], [o.tilt[0] for o in one], atol=1e-15)


def test_tilt_range_reachable_and_clamp():
    lo, hi = np.radians(-10), np.radians(20)
    px = [[640.0, 0.0], [640.0, 360.0], [640.0, 720.0]]  # 19.8 up, 0, 19.8 down
    r = aim(K0, px, tilt_range=(lo, hi))
    assert r.reachable.tolist() == [True, True, False] and not r.clamped
    c = aim(K0, px, tilt_range=(lo, hi), clamp=True)
    assert c.clamped and c.reachable.tolist() == [True, True, False]
    np.testing.assert_allclose(c.tilt, [r.tilt[0], 0.0, lo], atol=1e-15)
    np.testing.assert_allclose(c.pan, r.pan, atol=1e-15)  # the nearest reachable axis keeps the pan
    with pytest.raises(InputError, match="tilt range"):
        aim(K0, px, tilt_range=(hi, lo))


def test_bad_input_is_named():
    with pytest.raises(InputError, match=r"pixels contain a non-finite value \(nan\) at row 1"):
        aim(K0, [[1.0, 2.0], [np.nan, 3.0]])
    with pytest.raises(InputError, match=r"pixels must have shape \(N, 2\)"):
        aim(K0, [[1.0, 2.0, 3.0]])
    with pytest.raises(InputError, match="focal lengths must be non-zero"):
        aim(np.diag([0.0, 1000.0, 1.0]), [[1.0, 2.0]])
    with pytest.raises(InputError, match="pan must be finite"):
        aim(K0, [[1.0, 2.0]], pan=np.inf)
    with pytest.raises(InputError, match="from pose"):
        predict(K0, [[1.0, 2.0]], (0.0,), (0.0, 0.0))


def test_predict_sign_and_in_view():
    # pan +10 deg: the old centre moves to u = ox - 176.3 (docs/conventions.md), still in view
    r = predict(CAM0, [[640.0, 360.0]], (0, 0), (np.radians(10), 0))
    np.testing.assert_allclose(r.pixels, [[640 - 176.327, 360.0]], atol=1e-3)
    assert r.in_view.tolist() == [True] and r.in_front.tolist() == [True]
    # pan 60 deg: out of the 65-degree-wide image but in front; pan 180: behind, no pixel
    r = predict(CAM0, [[640.0, 360.0], [640.0, 360.0]], (0, 0), (np.radians([60, 180]), 0))
    assert r.in_front.tolist() == [True, False] and r.in_view.tolist() == [False, False]
    assert r.pixels[0, 0] < 0 and np.all(np.isnan(r.pixels[1]))
    # no image size: in_view is unknown, not guessed
    assert predict(K0, [[640.0, 360.0]], (0, 0), (0, 0)).in_view is None


def test_in_image_edges_are_half_a_pixel_out():
    inside = in_image(np.array([[-0.5, -0.5], [99.5, 49.5], [-0.51, 0], [0, 49.51], [np.nan, 0]]), (100, 50))
    assert inside.tolist() == [True, True, False, False, False]


def test_pan_range_forbids_crossing_its_gap():
    # head travel -170..170 deg, at +160: a target at -160 is 40 deg away through 180, which the head
    # cannot cross, so it goes the other way round (-320 deg)
    rng = np.radians([-170, 170])
    u = 640 + 1000 * np.tan(np.radians(40))
    r = aim(K0, [[u, 360.0]], pan=np.radians(160), pan_range=rng)
    assert r.reachable.tolist() == [True]
    np.testing.assert_allclose(r.delta_pan_deg, [-320.0], atol=1e-9)
    np.testing.assert_allclose(r.pan_deg, [-160.0], atol=1e-9)
    # without a range: the shorter way
    np.testing.assert_allclose(aim(K0, [[u, 360.0]], pan=np.radians(160)).delta_pan_deg, [40.0], atol=1e-9)
    # a target at 175 deg is in the gap: unreachable; clamped to the nearer end (170)
    u = 640 + 1000 * np.tan(np.radians(15))
    r = aim(K0, [[u, 360.0]], pan=np.radians(160), pan_range=rng)
    assert r.reachable.tolist() == [False]
    c = aim(K0, [[u, 360.0]], pan=np.radians(160), pan_range=rng, clamp=True)
    np.testing.assert_allclose(c.pan_deg, [170.0], atol=1e-9)
    np.testing.assert_allclose(c.delta_pan_deg, [10.0], atol=1e-9)
    # the long way is timed and simulated as commanded, not re-wrapped
    t = slew_time(r.delta_pan, 0.0, np.radians(100), np.radians(100), wrap_pan=False)
    np.testing.assert_allclose(t.pan_s, 2 * np.sqrt(0.15), rtol=1e-12)
    t = slew_time(np.radians(-320), 0.0, np.radians(100), np.radians(100), wrap_pan=False)
    np.testing.assert_allclose(t.pan_s, 3.2 + 1.0, rtol=1e-12)
    tr = plan_move((np.radians(160), 0), (np.radians(-160), 0), np.radians(100), np.radians(100), 0.01,
                   wrap_pan=False)
    assert np.all(tr.pan_rate <= 1e-12) and abs(np.degrees(tr.pan[-1]) + 160) < 1e-9


DIST = (-0.12, 0.05, 0.001, -0.0005, 0.01)  # OpenCV order k1, k2, p1, p2, k3
CAM_D = Intrinsics(fx=1436.0, fy=1430.0, ox=639.5, oy=359.5, image_width=1280, image_height=720,
                   distortion_model="plumb_bob", distortion=DIST)


def test_distorted_camera_predict_matches_opencv(rng):
    import cv2

    # truth from OpenCV: directions seen from pose 1, projected with cv2.projectPoints before and after
    X1 = np.column_stack([rng.uniform(-0.4, 0.4, (50, 2)), np.ones(50)])
    p1, p2 = (0.3, 0.1), (0.35, 0.07)
    X2 = X1 @ relative_rotation(*p1, *p2).T
    K, dist = CAM_D.K, np.array(DIST)
    px1 = cv2.projectPoints(X1, np.zeros(3), np.zeros(3), K, dist)[0].reshape(-1, 2)
    px2 = cv2.projectPoints(X2, np.zeros(3), np.zeros(3), K, dist)[0].reshape(-1, 2)
    r = predict(CAM_D, px1, p1, p2)
    np.testing.assert_allclose(r.pixels, px2, rtol=0, atol=1e-6)
    # and aiming still lands on the principal point (no distortion there), and inverts
    a = aim(CAM_D, px1, *p1)
    np.testing.assert_allclose(predict(CAM_D, px1, p1, (a.pan, a.tilt)).pixels,
                               np.tile([CAM_D.ox, CAM_D.oy], (50, 1)), rtol=0, atol=1e-6)
    # ignoring the distortion would miss by pixels near the corner
    plain = aim(CAM_D.K, px1, *p1)
    assert np.max(np.abs(np.degrees(plain.pan - a.pan))) > 0.05


def test_distortion_fold_is_not_in_view():
    # k1 = -0.3 folds back beyond r = 1.054: a ray at r = 1.6 (58 deg off-axis) would project to
    # r_d = 0.371, inside the image, if nothing checked
    cam = Intrinsics(fx=1200, fy=1200, ox=640, oy=360, image_width=1281, image_height=721,
                     distortion_model="plumb_bob", distortion=(-0.3, 0, 0, 0, 0))
    ang = np.arctan([0.3, 1.6])  # off-axis angles of two points straight right of the centre
    r = predict(cam, [[640.0, 360.0], [640.0, 360.0]], (0, 0), (-ang, 0.0))  # pan left: they move right
    assert r.in_front.tolist() == [True, True]
    assert r.pixels[1, 0] < 1281  # the fold brings it back inside ...
    assert r.in_view.tolist() == [True, False]  # ... but it is not in view


def test_many_pixels_in_blocks_match_the_formula(rng):
    # more pixels than one block of aim's blocked path (8192), with skew
    cam = Intrinsics(fx=1500.0, fy=1480.0, ox=955.0, oy=545.0, skew=3.0)
    px = rng.uniform([-100, -100], [2000, 1200], (20000, 2))
    r = aim(cam, px, 2.5, -0.7)
    ref_pan, ref_tilt = pan_tilt_from_direction(rays_from_pixels(cam.K, px) @ base_from_camera(2.5, -0.7).T)
    np.testing.assert_allclose(wrap_angle(r.pan - ref_pan), 0, atol=1e-12)
    np.testing.assert_allclose(r.tilt, ref_tilt, atol=1e-12)
    np.testing.assert_allclose(wrap_angle(r.delta_pan - (ref_pan - 2.5)), 0, atol=1e-12)


@pytest.mark.parametrize("seq", ["seq1.txt", "seq3.txt"])
def test_real_ptz_trajectory_aim_tracks_the_next_frame(shared_data, seq):
    # the UBC basketball PTZ camera's per-frame pan/tilt (deg): the next frame's optical axis, seen in this
    # frame, is the pixel to aim at; aim must return the next frame's pose (all frames at once)
    pan_tilt_f = np.loadtxt(shared_data("ptz-basketball", seq), skiprows=3, usecols=(1, 2, 3))
    pan, tilt = np.radians(pan_tilt_f[:, 0]), np.radians(pan_tilt_f[:, 1])
    cam = Intrinsics(fx=pan_tilt_f[0, 2], fy=pan_tilt_f[0, 2], ox=639.5, oy=359.5, image_width=1280,
                     image_height=720)
    centre = np.tile([cam.ox, cam.oy], (len(pan) - 1, 1))
    seen = predict(cam, centre, (pan[1:], tilt[1:]), (pan[:-1], tilt[:-1]))
    assert np.all(seen.in_front)
    r = aim(cam, seen.pixels, pan[:-1], tilt[:-1])
    np.testing.assert_allclose(np.degrees(wrap_angle(r.pan - pan[1:])), 0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(r.tilt - tilt[1:]), 0, atol=1e-9)


@pytest.mark.parametrize("call, message", [
    (lambda: predict(np.eye(3), [[1.0, 2.0]], (0, 0), (0, 0), image_size=(0, 5)), "image size must be"),
    (lambda: in_image([[1.0, 2.0]], (640.5, 480)), "image size must be"),
    (lambda: in_image([[1.0, 2.0, 3.0]], (640, 480)), r"shape \(\.\.\., 2\)"),
])
def test_view_checks_say_what_they_got(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_far_pixels_are_refused_not_overflowed():
    # |u| ~ 1e308 overflowed the squares of the ray (tilt 0 instead of -45 deg, or NaN with distortion)
    for call in (lambda px: aim(K0, px), lambda px: predict(K0, px, (0, 0), (0.1, 0))):
        with pytest.raises(InputError, match=r"within 1e\+09 px of the image, got \(1e\+308, 5\) at row 1"):
            call([[640.0, 360.0], [1e308, 5.0]])
    r = aim(K0, [[640.0 + 1e8, 360.0 + 1e8]])  # far but representable: the exact answer
    assert np.degrees(r.tilt[0]) == pytest.approx(-45.0, abs=1e-4)


def test_a_pixel_without_direction_is_an_error_not_nan(monkeypatch):
    from ptzcal.errors import EstimationError
    from ptzcal.geometry import aim as aim_mod

    cam = Intrinsics(fx=1000.0, fy=1000.0, ox=640.0, oy=360.0, distortion_model="plumb_bob",
                     distortion=(-0.1, 0.0, 0.0, 0.0, 0.0))
    monkeypatch.setattr(aim_mod, "_aim_angles", lambda cam, px, pan, tilt: (np.array([0.1, np.nan]),
                                                                            np.array([0.0, np.nan])))
    with pytest.raises(EstimationError, match=r"pixel \(3000, 5\) at row 1 gives no direction \(1 of 2"):
        aim(cam, [[640.0, 360.0], [3000.0, 5.0]])


# --- radians are expected (issue 11): degrees passed as radians are refused, not answered -------------------------

@pytest.mark.parametrize("call, message", [
    # aim(tilt=-20) answered a tilt of 1098 deg: -20 rad is no head's pose
    (lambda: aim(K0, [[100.0, 100.0]], tilt=-20), r"tilt must be within \+-pi/2 rad.*radians.*np.radians\(-20\)"),
    (lambda: aim(K0, [[100.0, 100.0], [5.0, 5.0]], tilt=np.array([0.1, 1.6])), r"tilt.*got 1.6: angles are radians"),
    (lambda: aim(K0, [[100.0, 100.0]], tilt_range=(-30, 10)), r"tilt range must be within \+-pi/2 rad"),
    (lambda: aim(K0, [[100.0, 100.0]], pan_range=(-170, 170)), r"pan range .* more than two turns: angles are radians"),
    (lambda: predict(K0, [[100.0, 100.0]], (0, 0), (0.5, 30)), r"to pose tilt must be within \+-pi/2 rad"),
    (lambda: predict(K0, [[100.0, 100.0]], (0, -45), (0, 0)), r"from pose tilt must be within \+-pi/2 rad"),
    (lambda: aim_shortcut(K0, [[100.0, 100.0]], tilt=5.0), r"tilt must be within \+-pi/2 rad"),
])
def test_degrees_passed_as_radians_are_refused(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_tilts_up_to_straight_up_or_down_are_poses():
    # the edge itself is a pose: np.radians(90) == pi / 2 exactly
    r = aim(K0, [[640.0, 360.0]], tilt=np.radians(90))
    assert r.tilt_deg[0] == pytest.approx(90.0)
    r = aim(K0, [[640.0, 360.0]], tilt=-np.pi / 2, tilt_range=(-np.pi / 2, np.pi / 2))
    assert r.reachable.tolist() == [True]
    assert predict(K0, [[640.0, 360.0]], (0, -np.pi / 2), (0, np.pi / 2)).in_front.tolist() == [False]
