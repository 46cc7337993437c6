"""The aiming pipelines (ptzcal.aiming) and the head of a model file (PTZModel.head_at)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ptzcal.aiming import center, pose_deg, predict_view, reduce_pan_deg, travel_deg
from ptzcal.errors import InputError
from ptzcal.geometry.aim import aim
from ptzcal.geometry.camera import Intrinsics
from ptzcal.model import Head, PTZModel, UnitMapping, ZoomStep

CAM = Intrinsics(fx=1000, fy=1000, ox=640, oy=360, image_width=1281, image_height=721)
PAN = UnitMapping(scale_deg_per_unit=0.01, range=(-17000, 17000))
TILT = UnitMapping(scale_deg_per_unit=0.01, range=(-9000, 1000))


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_pans_are_reduced_exactly(x):
    # the exact residue of the float x modulo 360 (rational arithmetic), in (-180, 180]
    r = Fraction(x) % 360
    want = float(r - 360 if r > 180 else r)
    got = reduce_pan_deg(x)
    assert got == want and -180 < got <= 180


def test_head_at_a_zoom_of_the_model():
    model = PTZModel(image_width=1280, image_height=720, pan_units=PAN, tilt_units=TILT,
                     zoom_table=(ZoomStep(zoom=0.0, fx=1000, fy=1000, ox=639.5, oy=359.5),
                                 ZoomStep(zoom=1.0, fx=3000, fy=3000, ox=640.5, oy=358.5)))
    head = model.head_at(0.5)
    assert head.intrinsics.ox == pytest.approx(640.0) and head.pan_units is PAN and head.has_device_units
    assert head.range_deg("pan") == (-170.0, 170.0) and head.range_deg("tilt") == (-90.0, 10.0)
    assert head.deg_from_device(1000, -500) == (10.0, -5.0)
    with pytest.raises(InputError, match=r"tilt: device tilt 2000 is outside the head's device range -9000..1000"):
        head.deg_from_device(0, 2000)
    with pytest.raises(InputError, match="unit mappings"):
        Head(CAM).deg_from_device(0, 0)


def test_center_is_the_geometry_in_degrees():
    rng = np.random.default_rng(4)
    px = rng.uniform([0, 0], [1280, 720], (20, 2))
    r = center(Head(CAM), px, 30.0, -20.0)
    ref = aim(CAM, px, np.radians(30.0), np.radians(-20.0))
    cols = r.columns()
    np.testing.assert_allclose(cols["pan_deg"], ref.pan_deg, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cols["delta_tilt_deg"], ref.delta_tilt_deg, rtol=0, atol=1e-12)
    assert "reachable" not in cols and "pan_device" not in cols


def test_center_device_units_ranges_and_trajectory():
    head = Head(CAM, pan_units=PAN, tilt_units=TILT)
    r = center(head, [[1640.0, 360.0]], 16000, 0, units="device", max_rate_deg=100, max_accel_deg=100,
               trajectory_dt=0.01)
    cols = r.columns()
    # 160 deg, 45 deg right: 205 deg is outside the travel -170..170, so the head goes the long way (-315 deg)
    assert cols["delta_pan_deg"][0] == pytest.approx(-315.0) and cols["reachable"][0]
    assert cols["pan_device"][0] == pytest.approx(-15500.0) and cols["delta_pan_device"][0] == pytest.approx(-31500.0)
    assert r.trajectory is not None and r.track_px.shape == (len(r.trajectory.t), 2)
    assert np.degrees(r.trajectory.pan[-1]) == pytest.approx(160.0 - 315.0, abs=1e-9)
    np.testing.assert_allclose(r.track_px[-1], [640.0, 360.0], atol=1e-6)


@pytest.mark.parametrize("kw, message", [
    ({"tilt": 1e6}, r"tilt 1e\+06 deg is beyond the physical range of a tilt, -90..90 deg"),
    ({"tilt": np.nan}, "tilt must be a finite number"),
    ({"clamp": True}, "clamp needs a tilt or pan range"),
    ({"max_rate_deg": 100}, "needs both the rate and the acceleration"),
    ({"trajectory_dt": 0.1}, "a trajectory needs the rate and acceleration limits"),
    ({"units": "rad"}, "units must be 'deg' or 'device'"),
])
def test_center_refuses_with_the_reason(kw, message):
    with pytest.raises(InputError, match=message):
        center(Head(CAM), [[700.0, 300.0]], **kw)


def test_predict_view_poses_in_degrees():
    v = predict_view(Head(CAM), [[640.0, 360.0]], (0.0, 0.0), (10.0, 0.0))
    assert v.columns()["u_to"][0] == pytest.approx(640 - 1000 * np.tan(np.radians(10)))  # pan right: scene left
    with pytest.raises(InputError, match=r"to tilt 100 deg is beyond the physical range"):
        predict_view(Head(CAM), [[640.0, 360.0]], (0.0, 0.0), (0.0, 100.0))


def test_pose_and_travel_rules():
    head = Head(CAM, pan_units=PAN, tilt_units=TILT)
    with pytest.raises(InputError, match="outside the head's device range"):
        pose_deg(head, 36100, 0, "device")
    assert pose_deg(head, 540.0, 0.0) == (180.0, 0.0)
    assert travel_deg(head) == ((-170.0, 170.0), (-90.0, 10.0))
    assert travel_deg(head, pan_range_deg=(-10, 10), tilt_range_deg=(-5, 5)) == ((-10, 10), (-5, 5))
    assert travel_deg(Head(CAM)) == (None, None)


# --- aiming uncertainty from the model's standard errors (issue 14 item 3) -----------------------------------------

SE = {"fx": 8.0, "fy": 6.0, "ox": 5.0, "oy": 4.0}


def _sample_cams(rng, cam, n, se=None):
    se = SE if se is None else se
    draws = {q: getattr(cam, q) + sd * rng.standard_normal(n) for q, sd in se.items()}
    return [cam.replace(**{q: float(draws[q][i]) for q in se}) for i in range(n)]


def test_pose_errors_match_monte_carlo():
    # 3000 cameras drawn from the standard errors (independent, as a model file states them): the spread of the
    # exact target pose against the propagated errors, to 6 % (the sample sd is good to about 1.3 %)
    head = Head(CAM, standard_errors=SE)
    px = np.array([[1200.0, 100.0], [100.0, 700.0], [640.0, 360.0], [900.0, 500.0]])
    r = center(head, px, 30.0, -25.0)
    se_pan, se_tilt = r.columns()["pan_se_deg"], r.columns()["tilt_se_deg"]
    cams = _sample_cams(np.random.default_rng(3), CAM, 3000)
    poses = np.array([[r2.pan, r2.tilt] for r2 in (aim(c, px, np.radians(30), np.radians(-25)) for c in cams)])
    mc = np.degrees(np.std(poses, axis=0, ddof=1))  # (2, N)
    np.testing.assert_allclose(mc[0], se_pan, rtol=0.06)
    np.testing.assert_allclose(mc[1], se_tilt, rtol=0.06)
    # the principal point's own pixel moves with ox, oy: its pan error is sigma_ox / fx (radians) at level
    level = center(head, [[640.0, 360.0]], 0.0, 0.0).columns()
    assert level["pan_se_deg"][0] == pytest.approx(np.degrees(np.arctan(5.0 / 1000)), rel=1e-4)


def test_predicted_pixel_errors_match_monte_carlo():
    from ptzcal.geometry.aim import predict

    head = Head(CAM, standard_errors=SE)
    px = np.array([[1200.0, 100.0], [100.0, 700.0], [640.0, 360.0]])
    v = predict_view(head, px, (0.0, -10.0), (12.0, 5.0)).columns()
    cams = _sample_cams(np.random.default_rng(5), CAM, 3000)
    uv = np.array([predict(c, px, (0.0, np.radians(-10)), (np.radians(12), np.radians(5))).pixels for c in cams])
    mc = np.std(uv, axis=0, ddof=1)  # (N, 2)
    np.testing.assert_allclose(mc[:, 0], v["u_to_se_px"], rtol=0.06)
    np.testing.assert_allclose(mc[:, 1], v["v_to_se_px"], rtol=0.06)
    # no move: the pixel stays where it is whatever the intrinsics: no error
    still = predict_view(head, px, (3.0, 4.0), (3.0, 4.0)).columns()
    np.testing.assert_allclose(still["u_to_se_px"], 0.0, atol=1e-9)


def test_no_standard_errors_no_columns():
    assert "pan_se_deg" not in center(Head(CAM), [[700.0, 300.0]]).columns()
    assert "u_to_se_px" not in predict_view(Head(CAM), [[700.0, 300.0]], (0, 0), (1, 1)).columns()


def test_zoom_table_errors_through_the_interpolation():
    # the steps' errors carried through the PCHIP interpolation, against Monte Carlo over the steps' values
    steps = tuple(ZoomStep(zoom=z, fx=f, fy=f, ox=640.0 + z, oy=360.0, extra={"standard_errors": {"fx": s, "fy": s}})
                  for z, f, s in ((0.0, 1000.0, 3.0), (0.5, 2200.0, 6.0), (1.0, 4000.0, 15.0)))
    model = PTZModel(image_width=1280, image_height=720, zoom_table=steps)
    at_step = model.standard_errors_at(0.5)
    assert at_step == {"fx": pytest.approx(6.0), "fy": pytest.approx(6.0)}  # no ox error given: left out
    got = model.standard_errors_at(0.3)["fx"]
    rng = np.random.default_rng(9)
    fx = []
    for _ in range(2000):  # 2000 redrawn tables, not a loop over data
        drawn = tuple(ZoomStep(zoom=s.zoom, fx=s.fx + s.extra["standard_errors"]["fx"] * rng.standard_normal(),
                               fy=s.fy, ox=s.ox, oy=s.oy) for s in steps)
        fx.append(float(model.replace(zoom_table=drawn).evaluate(0.3)["fx"]))
    assert np.std(fx, ddof=1) == pytest.approx(got, rel=0.06)
    assert model.head_at(0.3).standard_errors["fx"] == got


def test_center_and_predict_apply_the_head_errors():
    """A head with a tilt-axis error and a base roll (``Head.head_errors``): the target pose of ``center`` puts each
    pixel's ray on the optical axis of B(pan, tilt; δ, ρ), and ``predict`` agrees with the rays rotated by B2^T B1
    (truth from ptzcal.geometry.head, seeded); the ideal-head answer is off by about δ sin(tilt)."""
    import numpy as np

    from ptzcal.aiming import center, predict_view
    from ptzcal.geometry.aim import pixels_from_rays, rays_from_pixels
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.head import head_rotation
    from ptzcal.model import Head

    rng = np.random.default_rng(7)
    cam = Intrinsics(fx=1200, fy=1200, ox=640, oy=360, image_width=1280, image_height=720)
    delta, rho = np.radians(0.4), np.radians(-0.3)
    head, ideal = Head(cam, head_errors=(delta, rho)), Head(cam)
    px = rng.uniform([0, 0], [1280, 720], (50, 2))
    r = center(head, px, pan=20.0, tilt=35.0)
    d = rays_from_pixels(cam, px) @ head_rotation(np.radians(20.0), np.radians(35.0), delta, rho).T
    axis = head_rotation(r.aim.pan, r.aim.tilt, delta, rho) @ np.array([0.0, 0.0, 1.0])
    sin_angle = np.linalg.norm(np.cross(axis, d / np.linalg.norm(d, axis=1, keepdims=True)), axis=1)
    assert np.degrees(sin_angle).max() < 1e-9  # (the sine: arccos loses half the digits near 0)
    off = np.abs(center(ideal, px, pan=20.0, tilt=35.0).aim.pan - r.aim.pan).max()
    assert np.degrees(off) > 0.1  # about 0.4 deg x sin(35 deg) would be missed by the ideal head

    v = predict_view(head, px, (20.0, 35.0), (24.0, 31.0))
    B1 = head_rotation(np.radians(20.0), np.radians(35.0), delta, rho)
    B2 = head_rotation(np.radians(24.0), np.radians(31.0), delta, rho)
    truth = pixels_from_rays(cam, rays_from_pixels(cam, px) @ (B2.T @ B1).T)
    front = v.result.in_front
    assert front.all() and np.abs(v.result.pixels - truth).max() < 1e-8


HEAD_ERRORS = (np.radians(0.3), np.radians(-0.2))
HEAD_ERROR_SE = (np.radians(0.02), np.radians(0.015))
SE_SELFCAL = {"fx": 0.5, "fy": 0.5, "ox": 0.3, "oy": 0.3}  # intrinsics known as well as selfcal knows them


def _sample_heads(rng, n, with_intrinsics=True):
    cams = _sample_cams(rng, CAM, n, SE_SELFCAL) if with_intrinsics else [CAM] * n
    deltas = HEAD_ERRORS[0] + HEAD_ERROR_SE[0] * rng.standard_normal(n)
    rhos = HEAD_ERRORS[1] + HEAD_ERROR_SE[1] * rng.standard_normal(n)
    return [Head(c, head_errors=(d, r)) for c, d, r in zip(cams, deltas, rhos, strict=True)]


@pytest.mark.parametrize("with_intrinsics", [True, False])
def test_pose_errors_with_the_head_errors_own_errors_match_monte_carlo(with_intrinsics):
    # 3000 heads drawn from the intrinsics' and the head errors' standard errors (seven independent parameters):
    # the spread of center's target pose at 50 deg down against the propagated errors, to 6 %
    head = Head(CAM, standard_errors=SE_SELFCAL if with_intrinsics else None, head_errors=HEAD_ERRORS,
                head_error_se=HEAD_ERROR_SE)
    px = np.array([[1200.0, 100.0], [100.0, 700.0], [900.0, 500.0], [1250.0, 700.0]])
    cols = center(head, px, 30.0, -50.0).columns()
    heads = _sample_heads(np.random.default_rng(11), 3000, with_intrinsics)
    poses = np.array([[r.pan, r.tilt] for r in (center(h, px, 30.0, -50.0).aim for h in heads)])
    mc = np.degrees(np.std(poses, axis=0, ddof=1))
    np.testing.assert_allclose(mc[0], cols["pan_se_deg"], rtol=0.06)
    np.testing.assert_allclose(mc[1], cols["tilt_se_deg"], rtol=0.06)
    if not with_intrinsics:  # the head errors alone: a pan error of about 0.02 deg x a fraction, and not zero
        assert (cols["pan_se_deg"] > 1e-4).all()
    without = center(Head(CAM, standard_errors=SE_SELFCAL, head_errors=HEAD_ERRORS), px, 30.0, -50.0).columns()
    if with_intrinsics:  # the head errors' errors add to the intrinsics' (up to 14 % here): without them the
        assert (cols["pan_se_deg"] > 1.1 * without["pan_se_deg"]).any()  # Monte Carlo check above would fail
        assert not np.allclose(mc[0], without["pan_se_deg"], rtol=0.06)


def test_predicted_pixel_errors_with_the_head_errors_own_errors_match_monte_carlo():
    head = Head(CAM, standard_errors=SE_SELFCAL, head_errors=HEAD_ERRORS, head_error_se=HEAD_ERROR_SE)
    px = np.array([[1200.0, 100.0], [100.0, 700.0], [640.0, 360.0]])
    v = predict_view(head, px, (0.0, -50.0), (20.0, -35.0)).columns()
    heads = _sample_heads(np.random.default_rng(13), 3000)
    uv = np.array([predict_view(h, px, (0.0, -50.0), (20.0, -35.0)).result.pixels for h in heads])
    mc = np.std(uv, axis=0, ddof=1)
    np.testing.assert_allclose(mc[:, 0], v["u_to_se_px"], rtol=0.06)
    np.testing.assert_allclose(mc[:, 1], v["v_to_se_px"], rtol=0.06)
    alone = predict_view(Head(CAM, head_errors=HEAD_ERRORS, head_error_se=HEAD_ERROR_SE), px, (0.0, -50.0),
                         (20.0, -35.0)).columns()
    assert alone["u_to_se_px"].min() > 0.05  # the head errors' own errors alone move the pixel by a tenth of a px


def test_a_model_files_head_error_standard_errors_reach_the_head():
    m = PTZModel(image_width=1281, image_height=721, intrinsics=CAM,
                 extra={"selfcal": {"head_errors": {"tilt_axis_error_deg": 0.3, "tilt_axis_error_deg_se": 0.02,
                                                    "base_roll_deg": -0.2, "base_roll_deg_se": 0.015}}})
    assert np.allclose(m.head_at().head_error_se, HEAD_ERROR_SE)
    assert "pan_se_deg" in center(m.head_at(), [[900.0, 500.0]], 30.0, -50.0).columns()
    bad = m.replace(extra={"selfcal": {"head_errors": {"base_roll_deg_se": -0.1}}})
    with pytest.raises(InputError, match="selfcal.head_errors.base_roll_deg_se"):
        bad.head_at()


def test_distortion_standard_errors_reach_the_pixel_and_match_monte_carlo():
    # a selfcal-like step: k1 -0.03 +- 0.0015 at the wide end of a 640x480 camera: at a corner the k1 term is the
    # larger part of a predicted pixel's error; 3000 drawn cameras (k1 and the intrinsics) against the SE, to 6 %
    from ptzcal.geometry.aim import predict

    cam = Intrinsics(fx=800, fy=800, ox=320, oy=240, image_width=640, image_height=480, distortion_model="plumb_bob",
                     distortion=(-0.03, 0.0, 0.0, 0.0, 0.0))
    se = {"fx": 0.65, "fy": 0.65, "ox": 0.2, "oy": 0.25, "k1": 0.0015}
    px = np.array([[40.0, 440.0], [600.0, 50.0], [320.0, 240.0]])
    v = predict_view(Head(cam, standard_errors=se), px, (0.0, -30.0), (8.0, -24.0)).columns()
    rng = np.random.default_rng(17)
    draws = {q: getattr(cam, q) + sd * rng.standard_normal(3000) for q, sd in se.items() if q != "k1"}
    k1 = -0.03 + se["k1"] * rng.standard_normal(3000)
    cams = [cam.replace(distortion=(float(k1[i]), 0.0, 0.0, 0.0, 0.0), **{q: float(d[i]) for q, d in draws.items()})
            for i in range(3000)]
    uv = np.array([predict(c, px, (0.0, np.radians(-30)), (np.radians(8), np.radians(-24))).pixels for c in cams])
    mc = np.std(uv, axis=0, ddof=1)
    np.testing.assert_allclose(mc[:, 0], v["u_to_se_px"], rtol=0.06)
    np.testing.assert_allclose(mc[:, 1], v["v_to_se_px"], rtol=0.06)
    without = predict_view(Head(cam, standard_errors={q: s for q, s in se.items() if q != "k1"}), px, (0.0, -30.0),
                           (8.0, -24.0)).columns()
    assert v["u_to_se_px"][0] > 1.5 * without["u_to_se_px"][0]  # at the corner k1 is most of it
    assert "pan_se_deg" in center(Head(cam.replace(distortion_model="none", distortion=()), standard_errors=se),
                                  px, 0.0, -30.0).columns()  # no distortion: k1's error has nothing to move


def test_k1_standard_errors_through_the_zoom_table():
    steps = tuple(ZoomStep(zoom=z, fx=f, fy=f, ox=320.0, oy=240.0, distortion_model="plumb_bob",
                           distortion=(k, 0.0, 0.0, 0.0, 0.0), extra={"standard_errors": {"fx": 1.0, "k1": s}})
                  for z, f, k, s in ((0.0, 500.0, -0.08, 0.0005), (0.5, 900.0, -0.05, 0.001), (1.0, 1300.0, -0.03,
                                                                                          0.0015)))
    model = PTZModel(image_width=640, image_height=480, zoom_table=steps)
    assert model.standard_errors_at(0.5)["k1"] == pytest.approx(0.001)
    got = model.standard_errors_at(0.3)["k1"]
    rng = np.random.default_rng(19)
    k1 = []
    for _ in range(2000):  # 2000 redrawn tables, not a loop over data
        drawn = tuple(ZoomStep(zoom=s.zoom, fx=s.fx, fy=s.fy, ox=s.ox, oy=s.oy, distortion_model="plumb_bob",
                               distortion=(s.distortion[0] + s.extra["standard_errors"]["k1"] * rng.standard_normal(),
                                           0.0, 0.0, 0.0, 0.0)) for s in steps)
        k1.append(float(model.replace(zoom_table=drawn).evaluate(0.3)["distortion"][0]))
    assert np.std(k1, ddof=1) == pytest.approx(got, rel=0.06)
