"""ptzcal.synth.sweep: commanded device units -> true angles and intrinsics, matched pixels of pure rotations."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.rotations import base_from_camera
from ptzcal.io.trajectory import read_trajectory
from ptzcal.synth.sweep import HeadErrors, commanded_from_trajectory, default_model, make_sweep, render_frames


def _base_rays(intr, pts, pan_deg, tilt_deg):
    """Unit rays of pixels in the head's base frame: B(pan, tilt) K^-1 [u, v, 1]."""
    d = np.column_stack([pts, np.ones(len(pts))]) @ intr.K_inv.T @ base_from_camera(np.radians(pan_deg),
                                                                                 np.radians(tilt_deg)).T
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_clean_matches_are_the_same_base_rays(rng):
    # independent of the relative-rotation formula: both pixels back-project to one direction of the base frame
    s = make_sweep(rng, n_frames=5, n_points=50, noise_px=0.5, zooms=(0.0, 0.6))
    for p in s.pairs:
        r1 = _base_rays(s.intrinsics[p.first], p.pts1_clean, s.pan_deg[p.first], s.tilt_deg[p.first])
        r2 = _base_rays(s.intrinsics[p.second], p.pts2_clean, s.pan_deg[p.second], s.tilt_deg[p.second])
        assert p.pts1.shape[0] >= 20
        np.testing.assert_allclose(r1, r2, atol=1e-12)


def test_sign_pan_right_moves_scene_left_and_tilt_up_moves_it_down(rng):
    s = make_sweep(rng, n_frames=2, n_points=40, noise_px=0.0, pan_range_deg=(0.0, 5.0), tilt_range_deg=(0.0, 0.0))
    p = s.pairs[0]
    assert p.pan_deg == pytest.approx(5.0) and p.tilt_deg == 0.0
    assert np.all(p.pts2[:, 0] < p.pts1[:, 0])
    s = make_sweep(rng, n_frames=2, n_points=40, noise_px=0.0, pan_range_deg=(0.0, 0.0), tilt_range_deg=(0.0, 3.0))
    p = s.pairs[0]
    assert p.tilt_deg == pytest.approx(3.0)
    assert np.all(p.pts2[:, 1] > p.pts1[:, 1])


def test_device_units_map_to_the_true_angles():
    m = default_model()
    s = make_sweep(0, n_frames=6, n_points=10, model=m, pan_range_deg=(-30, 30), tilt_range_deg=(-12, 4))
    # deg = offset + direction * scale * device, with whole device units
    np.testing.assert_array_equal(s.device_pan, np.round(s.device_pan))
    np.testing.assert_allclose(s.pan_deg, 2.5 + 0.01 * s.device_pan, atol=1e-12)
    np.testing.assert_allclose(s.tilt_deg, -0.01 * s.device_tilt, atol=1e-12)  # tilt counts downwards
    assert abs(s.pan_deg[0] + 30) <= 0.005 and abs(s.tilt_deg[-1] - 4) <= 0.005  # rounding to 0.01 deg


def test_zoom_blocks_and_intrinsics_per_frame():
    s = make_sweep(1, n_frames=6, n_points=10, zooms=(0.0, 1.0))
    np.testing.assert_array_equal(s.zoom, [0, 0, 0, 1, 1, 1])
    assert [k.fx for k in s.intrinsics] == pytest.approx([1400] * 3 + [4200] * 3, abs=1e-9)
    assert s.intrinsics[3].ox == pytest.approx((1920 - 1) / 2 + 3.0, abs=1e-9)


def test_noise_has_the_requested_standard_deviation():
    s = make_sweep(2, n_frames=2, n_points=4000, noise_px=0.7, pan_range_deg=(0, 2), tilt_range_deg=(0, 0))
    p = s.pairs[0]
    e = np.concatenate([(p.pts1 - p.pts1_clean).ravel(), (p.pts2 - p.pts2_clean).ravel()])
    # 16000 samples: the sample std is within 2% of sigma with overwhelming probability (se ~ 0.56%)
    assert np.std(e) == pytest.approx(0.7, rel=0.02) and abs(np.mean(e)) < 0.02


def test_same_seed_same_sweep():
    a, b = make_sweep(7, n_frames=3, n_points=20), make_sweep(7, n_frames=3, n_points=20)
    np.testing.assert_array_equal(a.pairs[1].pts2, b.pairs[1].pts2)


def test_commanded_outside_the_head_range_is_refused():
    with pytest.raises(InputError, match="outside the head's range"):
        make_sweep(0, commanded=[[0, 0, 0], [99999, 0, 0]])
    with pytest.raises(InputError, match="outside the zoom table"):
        make_sweep(0, commanded=[[0, 0, 0], [0, 0, 1.5]])
    with pytest.raises(InputError, match="shape"):
        make_sweep(0, commanded=[[0, 0]])


def test_trajectory_of_the_basketball_data(shared_data):
    pan, tilt, focal = read_trajectory(shared_data("ptz-basketball", "seq1.txt"))
    assert pan.shape == (360,)
    m = default_model()
    cmd = commanded_from_trajectory(m, pan, tilt, focal, n_frames=12)
    s = make_sweep(0, n_points=30, model=m, commanded=cmd)
    idx = np.round(np.linspace(0, 359, 12)).astype(int)
    np.testing.assert_allclose(s.pan_deg, pan[idx], atol=1e-9)
    np.testing.assert_allclose(s.tilt_deg, tilt[idx], atol=1e-9)
    # the zoom is the dense inverse of the PCHIP focal curve: error ~1e-4 px, tolerance 1e-3 px
    np.testing.assert_allclose([k.fx for k in s.intrinsics], focal[idx], atol=1e-3)


def test_rendered_frames_put_a_dot_where_the_rotation_says():
    m = default_model((320, 240), (300.0, 600.0))
    photo = np.zeros((240, 320, 3), np.uint8)
    yy, xx = np.mgrid[0:240, 0:320]
    blob = np.exp(-((xx - 200.0) ** 2 + (yy - 90.0) ** 2) / (2 * 2.0**2))
    photo[..., 1] = np.round(255 * blob).astype(np.uint8)
    s = make_sweep(0, n_points=5, model=m, commanded=[[-250, 0, 0], [-150, -300, 0.5]])  # pan 0 / 1 deg
    frames = render_frames(s, photo, photo_focal_px=300.0)
    assert frames[0].shape == (240, 320, 3)
    ray = np.linalg.inv(m.intrinsics_at(0.0).K) @ [200.0, 90.0, 1.0]  # the photo is the pose pan = tilt = 0
    for k, img, p, t in zip(s.intrinsics, frames, s.pan_deg, s.tilt_deg, strict=True):
        x = k.K @ base_from_camera(np.radians(p), np.radians(t)).T @ ray
        want = x[:2] / x[2]
        g = img[..., 1].astype(float)
        got = np.array([(g * xx).sum(), (g * yy).sum()]) / g.sum()
        np.testing.assert_allclose(got, want, atol=0.3)  # centroid of a resampled blob: sub-pixel


# ---------------------------------------------------------------- distortion, head errors, JPEG, occluders
def _head_base_rays(intr, pts, B):
    """Unit base-frame rays of (distorted) pixels: undistort with OpenCV, then B d."""
    from ptzcal.geometry.aim import rays_from_pixels

    d = rays_from_pixels(intr, pts) @ B.T
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_head_rotation_axes_are_the_documented_ones():
    from ptzcal.geometry.head import head_rotation, tilt_axis_in_base
    from ptzcal.geometry.rotations import rotation_from_rotvec

    pan, tilt, delta, rho = 0.4, -0.3, np.radians(0.7), np.radians(-1.1)
    B = head_rotation(pan, tilt, delta, rho)
    # tilting turns about the leaning tilt axis Ry(pan) Rz(delta) x, whose y component is sin(delta)
    axis = tilt_axis_in_base(pan, delta)
    np.testing.assert_allclose(B @ head_rotation(pan, 0.0, delta, rho).T, rotation_from_rotvec(tilt * axis),
                               atol=1e-14)
    assert axis[1] == pytest.approx(np.sin(delta), abs=1e-15)
    # panning turns about the base's vertical axis y, whatever the errors
    np.testing.assert_allclose(B @ head_rotation(0.0, tilt, delta, rho).T, rotation_from_rotvec([0, pan, 0]),
                               atol=1e-14)
    # base roll: at pan = tilt = delta = 0 the camera's x axis turns towards its y axis (down) by rho
    np.testing.assert_allclose(head_rotation(0.0, 0.0, 0.0, rho)[:, 0], [np.cos(rho), np.sin(rho), 0], atol=1e-15)


def test_distorted_matches_with_head_errors_are_the_same_base_rays(rng):
    m = default_model((1280, 720), (900.0, 3000.0), k1_range=(-0.15, -0.02))
    head = HeadErrors(tilt_axis_error_deg=0.4, base_roll_deg=-0.6)
    s = make_sweep(rng, n_points=80, noise_px=0.3, model=m, head=head, zooms=(0.0, 0.5, 1.0), n_frames=6,
                   pan_range_deg=(-10, 10), tilt_range_deg=(-8, 0))
    assert s.intrinsics[0].distortion[0] == pytest.approx(-0.15) and s.intrinsics[-1].distortion[0] == \
        pytest.approx(-0.02)
    for p in s.pairs:
        assert p.pts1.shape[0] >= 30
        r1 = _head_base_rays(s.intrinsics[p.first], p.pts1_clean, s.bases[p.first])
        r2 = _head_base_rays(s.intrinsics[p.second], p.pts2_clean, s.bases[p.second])
        np.testing.assert_allclose(r1, r2, atol=1e-9)  # OpenCV's iterative undistortion: ~1e-12 in the rays
    # the distortion is really in the pixels: a pinhole homography leaves more than a pixel at the wide end
    p = s.pairs[0]
    H = s.intrinsics[1].K @ s.bases[1].T @ s.bases[0] @ s.intrinsics[0].K_inv
    x = np.column_stack([p.pts1_clean, np.ones(len(p.pts1_clean))]) @ H.T
    assert np.abs(x[:, :2] / x[:, 2:] - p.pts2_clean).max() > 1.0
    truth = s.frame_truth()
    assert truth[0]["distortion"]["coefficients"][0] == pytest.approx(-0.15)
    np.testing.assert_allclose(truth[2]["base_from_camera"], s.bases[2], atol=0)


def test_rendered_distorted_frame_puts_a_dot_where_the_rays_say():
    from ptzcal.geometry.aim import pixels_from_rays

    m = default_model((320, 240), (300.0, 600.0), k1_range=(-0.2, -0.05))
    photo = np.zeros((240, 320, 3), np.uint8)
    yy, xx = np.mgrid[0:240, 0:320]
    photo[..., 1] = np.round(255 * np.exp(-((xx - 250.0) ** 2 + (yy - 60.0) ** 2) / (2 * 2.0**2))).astype(np.uint8)
    head = HeadErrors(0.5, 1.0)
    s = make_sweep(0, n_points=5, model=m, commanded=[[-250, 0, 0], [-150, -300, 0.5]], head=head)
    ray = np.linalg.inv(Intrinsics.from_focal(300.0, 320, 240).K) @ [250.0, 60.0, 1.0]
    for k, img, B in zip(s.intrinsics, render_frames(s, photo, photo_focal_px=300.0), s.bases, strict=True):
        want = pixels_from_rays(k, (B.T @ ray)[None])[0]
        g = img[..., 1].astype(float)
        got = np.array([(g * xx).sum(), (g * yy).sum()]) / g.sum()
        np.testing.assert_allclose(got, want, atol=0.3)  # centroid of a resampled, slightly stretched blob


def test_jpeg_and_occluders():
    from ptzcal.synth.sweep import add_occluders, jpeg_roundtrip

    rng = np.random.default_rng(5)
    img = cv2_blur(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
    j = jpeg_roundtrip(img, 60)
    err = np.abs(j.astype(int) - img.astype(int))
    assert j.shape == img.shape and 0 < err.mean() < 8  # lossy, but the same picture
    frames = [img.copy() for _ in range(10)]
    occ = add_occluders(frames, 0.2, 3)
    assert len(occ) == 2 and all(len(o["boxes"]) == 2 for o in occ)
    changed = [i for i in range(10) if np.any(frames[i] != img)]
    assert changed == [o["frame"] for o in occ]
    a, b = occ[0]["boxes"][0], occ[1]["boxes"][0]
    assert a[:2] != b[:2]  # the occluders move between frames
    with pytest.raises(InputError, match="quality"):
        render_frames(make_sweep(0, n_frames=2, n_points=3), img, 1400.0, jpeg_quality=0)


def cv2_blur(img):
    import cv2

    return cv2.GaussianBlur(img, (0, 0), 2.0)


def test_head_errors_are_validated():
    with pytest.raises(InputError, match="tilt axis error"):
        HeadErrors(tilt_axis_error_deg=float("nan"))
    with pytest.raises(InputError, match="base roll"):
        HeadErrors(base_roll_deg=45.0)
    with pytest.raises(InputError, match="k1 range"):
        default_model(k1_range=(0.0, 3.0))


def test_rendered_frames_do_not_alias_a_texture_finer_than_their_pixels():
    """A photo of a checkerboard of 1 px squares (period 2 px) seen at a focal length 0.6 of the photo's (1.67
    photo pixels per frame pixel, beyond the frame's Nyquist limit): sampled as is, the frame shows a moire of
    large contrast that a camera, whose optics low-pass the scene, would not; anti-aliased (the default) it is a
    nearly uniform grey (contrast below 0.15 of the aliased one)."""
    m = default_model((160, 120), (300.0, 300.0))
    s = make_sweep(0, n_points=5, model=m, commanded=[[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]])
    yy, xx = np.mgrid[0:400, 0:400]
    photo = (((xx + yy) % 2) * 255).astype(np.uint8)
    raw = render_frames(s, photo, photo_focal_px=500.0, anti_alias=False)[0][20:-20, 20:-20].astype(float)
    aa = render_frames(s, photo, photo_focal_px=500.0)[0][20:-20, 20:-20].astype(float)
    assert raw.std() > 20 and aa.std() < 0.15 * raw.std(), (raw.std(), aa.std())
    assert abs(aa.mean() - 127.5) < 5  # the texture's mean brightness is kept
