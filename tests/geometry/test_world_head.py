"""The world commands on a head with errors (a tilt-axis error δ and a base roll ρ, geometry.head).

A seeded survey scene seen through a head with δ = 0.3 deg and ρ = -0.2 deg at tilts of 35-65 deg down (where the
ideal head is visibly wrong): register, locate, footprint, the aim at a world point, follow and targets in view
each recover the truth to a stated tolerance, and the same test on the ideal-head answer fails (each test checks
that too, so it can fail).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.mount_fit import fit_mount, mount_from_camera_matrix, rotation_error
from ptzcal.geometry.world import (
    Mount,
    aim_at_world,
    footprint,
    ground_points,
    image_jacobian,
    mount_rotation,
    project,
    world_from_camera,
)
from ptzcal.synth.survey import survey_scene

ERRORS = (np.radians(0.3), np.radians(-0.2))
BASE = Mount.from_angles([5.0, -3.0, 30.0], np.radians(10.0), np.radians(0.8), np.radians(-0.4))
TRUTH = BASE.with_head_errors(ERRORS)
CAM = Intrinsics(fx=1500.0, fy=1500.0, ox=959.5, oy=539.5, image_width=1920, image_height=1080,
                 distortion_model="plumb_bob", distortion=(-0.1, 0.03, 0.0, 0.0, 0.0))
BOX = ((-15.0, 25.0), (12.0, 35.0), (0.0, 2.0))  # 30 m below the camera, 15-40 m away: tilts 35-65 deg down


def steep_scene(seed=11, **kw):
    return survey_scene(seed, 15, 8, camera=CAM, mount=BASE, head_errors=ERRORS, box=BOX, **kw)


def test_the_scene_looks_steeply_down():
    s = steep_scene()
    assert np.degrees(s.tilt).max() < -30 and np.degrees(s.tilt).min() > -70 and len(s.pan) > 60


def test_sign_positive_tilt_axis_error_swings_a_downward_aim_left():
    """Looking down (tilt < 0), a tilt axis leaning by δ > 0 puts the optical axis left (-x) of the ideal one, so
    a point the ideal head centres appears right of the principal point (docs/conventions.md)."""
    level = Mount.from_angles([0, 0, 10], 0, 0, 0)
    X = [[0.0, 10.0, 0.0]]  # 45 deg down, due north
    pan, tilt = aim_at_world(level, X)
    u = project(CAM.replace(distortion_model="none", distortion=()), level.with_head_errors((0.01, 0.0)), pan, tilt,
                X).pixels[0, 0]
    assert u > CAM.ox + 5


def test_sign_positive_base_roll_turns_the_camera_x_axis_towards_its_y_axis():
    level = Mount.from_angles([0, 0, 0], 0, 0, 0)
    x_cam = world_from_camera(level.with_head_errors((0.0, 0.01)), 0.0, 0.0)[:, 0]
    y_cam = world_from_camera(level, 0.0, 0.0)[:, 1]
    assert x_cam @ y_cam > 0.009  # x turned by 0.01 rad towards y


def test_register_recovers_the_mount_of_a_head_with_errors_and_the_ideal_head_cannot():
    s = steep_scene()
    fit = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS)
    assert np.abs(fit.mount.position - BASE.position).max() < 1e-6
    assert np.degrees(rotation_error(fit.mount, BASE)) < 1e-6 and fit.rms_px < 1e-6
    assert fit.mount.head_errors == ERRORS
    ideal = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, threshold_px=50.0)
    assert ideal.rms_px > 0.5 and np.degrees(rotation_error(ideal.mount, BASE)) > 0.05


def test_register_with_noise_is_within_its_standard_errors():
    s = steep_scene(pixel_sigma_px=0.3)
    fit = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS)
    se = fit.standard_errors
    assert np.all(np.abs(fit.mount.position - BASE.position) < 4 * se[:3])
    assert 0.25 < fit.sigma_px < 0.35  # the noise is read back: the model fits the data


def test_camera_matrix_at_a_steep_pose_of_a_head_with_errors():
    pan, tilt = np.radians(20.0), np.radians(-55.0)
    R = world_from_camera(TRUTH, pan, tilt).T
    m = mount_from_camera_matrix(R, TRUTH.position, pan, tilt, head_errors=ERRORS)
    assert np.degrees(rotation_error(m, BASE)) < 1e-10
    assert np.degrees(rotation_error(mount_from_camera_matrix(R, TRUTH.position, pan, tilt), BASE)) > 0.1


def test_locate_takes_pixels_to_the_true_ground_points():
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-10, 20, 200), rng.uniform(15, 30, 200), np.zeros(200)])
    pan, tilt = np.radians(5.0), np.radians(-50.0)
    p = project(CAM, TRUTH, pan, tilt, X)
    px = p.pixels[p.in_view]
    hit = ground_points(CAM, TRUTH, pan, tilt, px)
    assert len(px) > 50 and np.abs(hit.world - X[p.in_view]).max() < 1e-6
    assert np.abs(ground_points(CAM, BASE, pan, tilt, px).world - X[p.in_view]).max() > 0.05  # the ideal head


def test_aim_at_world_puts_the_point_on_the_real_optical_axis():
    rng = np.random.default_rng(6)
    X = np.column_stack([rng.uniform(-15, 25, 300), rng.uniform(12, 35, 300), rng.uniform(0, 2, 300)])
    pan, tilt = aim_at_world(TRUTH, X)
    miss = np.abs(project(CAM, TRUTH, pan, tilt, X).pixels - [CAM.ox, CAM.oy]).max()
    assert miss < 1e-8
    pan0, tilt0 = aim_at_world(BASE, X)
    assert np.abs(project(CAM, TRUTH, pan0, tilt0, X).pixels - [CAM.ox, CAM.oy]).max() > 3.0  # the ideal head


def test_footprint_vertices_lie_on_the_image_border_of_the_real_head():
    pan, tilt = np.radians(-8.0), np.radians(-45.0)
    w, h = CAM.image_size

    def edge_px(mount):
        fp = footprint(CAM, mount, pan, tilt, max_range=1e5)
        uv = project(CAM, TRUTH, pan, tilt, fp.vertices).pixels
        return np.min(np.abs(np.column_stack([uv[:, 0] + 0.5, uv[:, 0] - w + 0.5, uv[:, 1] + 0.5,
                                              uv[:, 1] - h + 0.5])), axis=1).max()

    assert edge_px(TRUTH) < 1e-6
    assert edge_px(BASE) > 1.0  # the ideal head's footprint is off the real border


def test_image_jacobian_of_a_head_with_errors_matches_finite_differences():
    rng = np.random.default_rng(8)
    X = np.column_stack([rng.uniform(-5, 15, 20), rng.uniform(15, 30, 20), np.zeros(20)])
    pan, tilt = rng.uniform(-0.2, 0.4, 20), rng.uniform(-1.0, -0.7, 20)
    J = image_jacobian(CAM, TRUTH, pan, tilt, X)
    h = 1e-6
    num_pan = (project(CAM, TRUTH, pan + h, tilt, X).pixels - project(CAM, TRUTH, pan - h, tilt, X).pixels) / (2 * h)
    num_tilt = (project(CAM, TRUTH, pan, tilt + h, X).pixels - project(CAM, TRUTH, pan, tilt - h, X).pixels) / (2 * h)
    assert np.allclose(J.d_pan, num_pan, rtol=1e-6, atol=1e-3)
    assert np.allclose(J.d_tilt, num_tilt, rtol=1e-6, atol=1e-3)
    assert np.abs(image_jacobian(CAM, BASE, pan, tilt, X).d_pan - num_pan).max() > 1.0  # the ideal head's


def test_follow_keeps_the_target_centred_on_the_real_head():
    from ptzcal.geometry.follow import follow

    t = np.linspace(0, 8, 81)
    X = np.column_stack([-15 + 4 * t, 20 + 0.1 * t ** 2, np.zeros_like(t)])
    v, a = np.radians([60.0, 40.0]), np.radians([80.0, 60.0])
    r = follow(CAM, TRUTH, t, X, v, a, dt=0.02, start=(np.radians(-30), np.radians(-40)))
    after = r.t >= r.first_centred(1.0)
    assert r.error_px[after].max() < 1.0
    ideal = follow(CAM, BASE, t, X, v, a, dt=0.02, start=(np.radians(-30), np.radians(-40)))
    seen = project(CAM, TRUTH, ideal.pan, ideal.tilt, ideal.target).pixels  # its poses on the real head
    miss = np.hypot(seen[:, 0] - CAM.ox, seen[:, 1] - CAM.oy)
    assert np.median(miss[ideal.t >= ideal.first_centred(1.0)]) > 3.0


def test_mount_head_errors_are_validated_and_kept_by_perturbed():
    with pytest.raises(Exception, match="head errors"):
        BASE.with_head_errors((0.1,))
    with pytest.raises(Exception, match="head errors"):
        Mount(position=[0, 0, 0], world_from_base=mount_rotation(0, 0, 0), head_errors=(np.nan, 0.0))
    assert TRUTH.perturbed(np.zeros(6)).head_errors == ERRORS
    assert np.array_equal(BASE.with_head_errors(ERRORS).world_from_base, BASE.world_from_base)


# ------------------------------------------------------------------------------------ uncertainty of the aim

TILT_AXIS_SE = np.radians(0.02)


def _registered():
    s = steep_scene(pixel_sigma_px=0.3)
    return s, fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS, sigma_px=0.3).mount


def _sampled_mounts(mount, rng, n, tilt_axis_se=TILT_AXIS_SE, base_roll_se=0.0):
    p = rng.multivariate_normal(np.zeros(6), mount.covariance, n)
    e = np.column_stack([ERRORS[0] + tilt_axis_se * rng.standard_normal(n),
                         ERRORS[1] + base_roll_se * rng.standard_normal(n)])
    return [mount.perturbed(p[i]).with_head_errors(e[i]) for i in range(n)]


def test_aim_standard_errors_match_monte_carlo_over_the_mount_and_the_tilt_axis_error():
    # 3000 mounts drawn from the registration's covariance and tilt-axis errors from a 0.02 deg SE, independent (a
    # mount without head_error_jacobian): the spread of the aim at five world points against aim_standard_errors,
    # to 6 % (the sample sd is good to about 1.3 %)
    from ptzcal.geometry.world import aim_standard_errors

    _, mount = _registered()
    X = np.array([[0.0, 20.0, 0.0], [20.0, 30.0, 1.0], [-12.0, 14.0, 0.0], [5.0, 60.0, 0.0], [30.0, 5.0, 0.0]])
    se_pan, se_tilt = aim_standard_errors(mount, X, (TILT_AXIS_SE, 0.0))
    poses = np.array([aim_at_world(m, X) for m in _sampled_mounts(mount, np.random.default_rng(21), 3000)])
    mc = np.std(np.angle(np.exp(1j * (poses - poses.mean(axis=0)))), axis=0, ddof=1)  # (2, 5)
    np.testing.assert_allclose(mc[0], se_pan, rtol=0.06)
    np.testing.assert_allclose(mc[1], se_tilt, rtol=0.06)
    only_mount = aim_standard_errors(mount, X)[0]
    assert not np.allclose(mc[0], only_mount, rtol=0.06)  # the tilt-axis error's own error matters at 35-65 deg


def test_aim_standard_errors_match_refits_of_the_registration():
    # 200 registrations of the same survey with new 0.3 px noise: the scatter of their aims against the SE of one
    # (the mount's covariance with the true sigma), within 15 % (the sd of 200 samples is good to about 5 %)
    from ptzcal.geometry.world import aim_standard_errors

    s = steep_scene()
    X = np.array([[0.0, 20.0, 0.0], [20.0, 30.0, 1.0], [5.0, 60.0, 0.0]])
    rng = np.random.default_rng(23)
    poses = []
    for _ in range(200):  # Monte Carlo refits
        m = fit_mount(CAM, s.pan, s.tilt, s.pixels + rng.normal(0, 0.3, s.pixels.shape), s.world,
                      head_errors=ERRORS, sigma_px=0.3).mount
        poses.append(aim_at_world(m, X))
    poses = np.array(poses)
    mc = np.std(np.angle(np.exp(1j * (poses - poses.mean(axis=0)))), axis=0, ddof=1)
    truth_cov = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS, sigma_px=0.3).mount
    se = np.array(aim_standard_errors(truth_cov, X))
    np.testing.assert_allclose(mc, se, rtol=0.15)


def test_locate_ellipse_with_the_head_errors_own_errors_matches_monte_carlo():
    # locate's covariance (pixel noise off) from the mount's covariance and SEs of both head errors, against 3000
    # drawn mounts and head errors: the spread of the ground point, to 6 %
    from ptzcal.model import model_from_intrinsics
    from ptzcal.world import locate

    _, mount = _registered()
    errs = {"tilt_axis_error_deg": 0.3, "tilt_axis_error_deg_se": 0.02, "base_roll_deg": -0.2,
            "base_roll_deg_se": 0.015}
    model = model_from_intrinsics(CAM).replace(mount=mount.with_head_errors((0.0, 0.0)),
                                              extra={"selfcal": {"head_errors": errs}})
    px = np.array([[300.0, 900.0], [1700.0, 200.0], [959.5, 539.5]])
    pan, tilt = np.radians(5.0), np.radians(-50.0)
    r = locate(model, px, pan, tilt, pixel_sigma_px=0.0)
    mounts = _sampled_mounts(mount, np.random.default_rng(25), 3000, base_roll_se=np.radians(0.015))
    G = np.array([ground_points(CAM, m, pan, tilt, px).world[:, :2] for m in mounts])  # (3000, 3, 2)
    mc = np.std(G, axis=0, ddof=1)
    np.testing.assert_allclose(mc, np.sqrt(np.diagonal(r.covariance_xy, axis1=1, axis2=2)), rtol=0.06)
    no_head = locate(model.replace(extra={}), px, pan, tilt, pixel_sigma_px=0.0)
    assert not np.allclose(mc, np.sqrt(np.diagonal(no_head.covariance_xy, axis1=1, axis2=2)), rtol=0.06)


def test_a_file_never_drops_a_mounts_head_errors():
    from ptzcal.errors import InputError
    from ptzcal.io.camera_files import dumps_ptzcal
    from ptzcal.model import model_from_intrinsics
    from ptzcal.world import mounted

    model = model_from_intrinsics(CAM).replace(mount=TRUTH)
    with pytest.raises(InputError, match="selfcal.head_errors"):
        dumps_ptzcal(model)
    errs = {"tilt_axis_error_deg": 0.3, "base_roll_deg": -0.2}
    kept = model.replace(extra={"selfcal": {"head_errors": errs}})
    assert "mount" in dumps_ptzcal(kept)
    assert mounted(kept).mount.head_errors == ERRORS  # the same errors: no contradiction
    with pytest.raises(InputError, match="contradict"):
        mounted(kept.replace(mount=BASE.with_head_errors((0.001, 0.0))))
    assert mounted(kept.replace(mount=BASE)).mount.head_errors == ERRORS  # a file's mount gets the block's errors


def test_head_errors_standard_errors_through_the_registration_match_refits():
    """The chain as it happens: selfcal's head errors are off by their standard errors (0.02, 0.015 deg), the mount
    is registered with them (0.3 px noise), and aims and ground points are computed through that mount; 200 such
    registrations against the standard errors of one (its covariance and head_error_jacobian): within 15 % (the sd
    of 200 samples is good to about 5 %). Without the Jacobian (the head errors independent of the mount) the aim's
    SE is up to 6 times the scatter here: the registration absorbs most of a wrong tilt axis."""
    from ptzcal.geometry.world import aim_standard_errors
    from ptzcal.model import model_from_intrinsics
    from ptzcal.world import locate

    se = (np.radians(0.02), np.radians(0.015))
    s = steep_scene()
    X = np.array([[0.0, 20.0, 0.0], [20.0, 30.0, 1.0], [5.0, 60.0, 0.0], [-40.0, -10.0, 0.0], [60.0, 40.0, 0.0]])
    px = np.array([[300.0, 900.0], [1700.0, 200.0], [959.5, 539.5]])
    pan, tilt = np.radians(5.0), np.radians(-50.0)
    rng = np.random.default_rng(27)
    aims, ground = [], []
    for _ in range(200):  # Monte Carlo registrations
        e = np.array(ERRORS) + np.array(se) * rng.standard_normal(2)
        m = fit_mount(CAM, s.pan, s.tilt, s.pixels + rng.normal(0, 0.3, s.pixels.shape), s.world, head_errors=e,
                      sigma_px=0.3).mount
        aims.append(aim_at_world(m, X))
        ground.append(ground_points(CAM, m, pan, tilt, px).world[:, :2])
    aims, ground = np.array(aims), np.array(ground)
    mc_aim = np.std(np.angle(np.exp(1j * (aims - aims.mean(axis=0)))), axis=0, ddof=1)
    one = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS, sigma_px=0.3,
                    head_error_sensitivity=True).mount
    assert one.head_error_jacobian.shape == (6, 2)
    np.testing.assert_allclose(mc_aim, np.array(aim_standard_errors(one, X, se)), rtol=0.15)
    errs = {"tilt_axis_error_deg": 0.3, "tilt_axis_error_deg_se": 0.02, "base_roll_deg": -0.2,
            "base_roll_deg_se": 0.015}
    model = model_from_intrinsics(CAM).replace(mount=one.with_head_errors((0.0, 0.0)),
                                              extra={"selfcal": {"head_errors": errs}})
    loc = locate(model, px, pan, tilt, pixel_sigma_px=0.0)
    np.testing.assert_allclose(np.std(ground, axis=0, ddof=1),
                               np.sqrt(np.diagonal(loc.covariance_xy, axis1=1, axis2=2)), rtol=0.15)
    independent = np.array(aim_standard_errors(replace(one, head_error_jacobian=None), X, se))
    assert (independent[0] > 3 * mc_aim[0]).any()  # without the Jacobian: several times too large


def test_the_head_error_jacobian_round_trips_through_a_model_file(tmp_path):
    from ptzcal.io.camera_files import dumps_ptzcal, load_model
    from ptzcal.model import model_from_intrinsics

    s = steep_scene()
    mount = fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=ERRORS, sigma_px=0.3,
                      head_error_sensitivity=True).mount
    errs = {"tilt_axis_error_deg": 0.3, "tilt_axis_error_deg_se": 0.02, "base_roll_deg": -0.2}
    model = model_from_intrinsics(CAM).replace(mount=mount, extra={"selfcal": {"head_errors": errs}})
    (tmp_path / "m.yaml").write_text(dumps_ptzcal(model))
    back = load_model(tmp_path / "m.yaml").mount
    np.testing.assert_allclose(back.head_error_jacobian, mount.head_error_jacobian, rtol=1e-12, atol=1e-15)
    text = (tmp_path / "m.yaml").read_text().replace("head_error_jacobian:", "head_error_jacobian: [[1, 2]]\n  x:")
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(Exception, match="head_error_jacobian"):
        load_model(tmp_path / "bad.yaml")
