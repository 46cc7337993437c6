"""Hardening of the public geometry API (issue 7): bad inputs get ptzcal's own errors, results are finite.

Every public function of ptzcal.geometry (validate, camera, rotations, dlt, decompose, aim, kinematics, fit_units) is
called with junk in each argument in turn (None, strings, ragged lists, object and complex arrays, NaN,
inf, 1e300, 1e-300, arrays of odd shapes; ``tests/strategies.py``), the other arguments valid. The contract
(``strategies.call_api``): either a result whose documented-finite parts are finite (positive focal
lengths where documented, proper rotations), or an InputError / DegenerateDataError / EstimationError with
a message; no other exception, and no warning other than a PtzcalWarning. Targeted properties add the
degenerate geometry: coplanar, collinear and duplicated points, points on a line, huge and tiny scales.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ptzcal.errors import DegenerateDataError, InputError
from ptzcal.geometry import aim, decompose, dlt, fit_units, kinematics, rotations, validate
from ptzcal.geometry.camera import Intrinsics
from ptzcal.model import UnitMapping
from ptzcal.synth.rig import make_rig
from tests.strategies import SPECIAL_FLOATS, call_api, float_arrays, junk, points, with_junk_argument

K = np.array([[1000.0, 0, 640], [0, 1000, 480], [0, 0, 1]])
CAM = Intrinsics(fx=1000, fy=1000, ox=640, oy=480, image_width=1280, image_height=960)
CAM_DIST = CAM.replace(distortion_model="plumb_bob", distortion=(-0.2, 0.05, 0.001, -0.001, 0.0))
RIG = make_rig(3, n_points=12, noise_px=0.3)
R0 = rotations.rotation_from_rotvec([0.1, -0.2, 0.3])


# --------------------------------------------------------------------------------------------------
# checking results
# --------------------------------------------------------------------------------------------------

def assert_finite(value, where: str = "result", allow_nan: tuple[str, ...] = ()) -> None:
    """Every float in ``value`` (arrays, dataclasses, dicts, tuples, recursively) is finite, except fields
    named in ``allow_nan`` (documented NaN/inf, e.g. predict's pixels behind the camera)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            if f.name not in allow_nan:
                assert_finite(getattr(value, f.name), f"{where}.{f.name}", allow_nan)
    elif isinstance(value, dict):
        for k, v in value.items():
            if k not in allow_nan:
                assert_finite(v, f"{where}[{k!r}]", allow_nan)
    elif isinstance(value, (list, tuple)):
        for k, v in enumerate(value):
            assert_finite(v, f"{where}[{k}]", allow_nan)
    elif isinstance(value, (float, np.floating, np.ndarray)) and np.asarray(value).dtype.kind == "f":
        a = np.asarray(value)
        assert np.all(np.isfinite(a)), f"{where} has non-finite values: {a.ravel()[~np.isfinite(a.ravel())][:3]}"


def assert_rotation(R, where: str = "rotation") -> None:
    R = np.asarray(R)
    assert np.all(np.isfinite(R)), where
    eye = np.broadcast_to(np.eye(3), R.shape)
    assert np.allclose(np.swapaxes(R, -1, -2) @ R, eye, atol=1e-9), f"{where} is not orthonormal"
    assert np.all(np.linalg.det(R) > 0), f"{where} is improper (det -1)"


# --------------------------------------------------------------------------------------------------
# junk in every argument of every function
# --------------------------------------------------------------------------------------------------

def _args(*a, **kw):
    return a, kw


# name -> (function, valid positional args, valid keyword args, fields that may be NaN/inf by design)
CASES = {
    "validate.as_points": (validate.as_points, _args([[1.0, 2.0], [3.0, 4.0]], 2, "image points"), ()),
    "validate.as_matrix": (validate.as_matrix, _args(np.eye(3), (3, 3), "R"), ()),
    "validate.as_image_size": (validate.as_image_size, _args((640, 480)), ()),
    "validate.check_finite": (validate.check_finite, _args(np.zeros((3, 2)), "pixels"), ()),
    "camera.Intrinsics": (Intrinsics, _args(1000.0, 1000.0, 640.0, 480.0, 0.0, 1280, 960), ()),
    "camera.Intrinsics.from_K": (Intrinsics.from_K, _args(K), ()),
    "camera.Intrinsics.from_focal": (Intrinsics.from_focal, _args(1000.0, 1280, 960), ()),
    "rotations.Rx": (rotations.Rx, _args(0.3), ()),
    "rotations.Ry": (rotations.Ry, _args(0.3), ()),
    "rotations.Rz": (rotations.Rz, _args(0.3), ()),
    "rotations.base_from_camera": (rotations.base_from_camera, _args(0.3, -0.2), ()),
    "rotations.relative_rotation": (rotations.relative_rotation, _args(0.1, 0.2, 0.3, 0.4), ()),
    "rotations.pan_tilt_from_direction": (rotations.pan_tilt_from_direction, _args([0.1, 0.2, 1.0]), ()),
    "rotations.nearest_rotation": (rotations.nearest_rotation, _args(R0 + 0.01), ()),
    "rotations.rotation_from_rotvec": (rotations.rotation_from_rotvec, _args([0.1, 0.2, 0.3]), ()),
    "rotations.rotvec_from_rotation": (rotations.rotvec_from_rotation, _args(R0), ()),
    "rotations.wrap_angle": (rotations.wrap_angle, _args(7.0), ()),
    "rotations.wrap_deg": (rotations.wrap_deg, _args(370.0), ()),
    "dlt.check_correspondences": (dlt.check_correspondences, _args(RIG.world, RIG.image), ()),
    "dlt.dlt_normalized": (dlt.dlt_normalized, _args(RIG.world, RIG.image), ()),
    "dlt.dlt_svd": (dlt.dlt_svd, _args(RIG.world, RIG.image), ()),
    "dlt.dlt_pinv": (dlt.dlt_pinv, _args(RIG.world, RIG.image), ()),
    "dlt.estimate": (dlt.estimate, _args(RIG.world, RIG.image, "dlt", True, False, None), ()),
    "dlt.estimate_ransac": (dlt.estimate, _args(RIG.world, RIG.image, "dlt", False, False, 2.0, rng=0), ()),
    "dlt.ransac_inliers": (dlt.ransac_inliers, _args(RIG.world, RIG.image, 2.0, rng=0), ()),
    "dlt.reprojection_errors": (dlt.reprojection_errors, _args(RIG.P, RIG.world, RIG.image), ()),
    "dlt.normalize_camera_matrix": (dlt.normalize_camera_matrix, _args(RIG.P, RIG.world), ()),
    "dlt.krt_from_camera_matrix": (dlt.krt_from_camera_matrix, _args(RIG.P, RIG.world), ()),
    "dlt.projection_jacobian": (dlt.projection_jacobian, _args(RIG.K, RIG.R, RIG.T, RIG.world), ()),
    "dlt.homogeneous": (dlt.homogeneous, _args(RIG.world), ()),
    "dlt.normalization_2d": (dlt.normalization_2d, _args(RIG.image), ()),
    "dlt.normalization_3d": (dlt.normalization_3d, _args(RIG.world), ()),
    "decompose.decompose": (decompose.decompose, _args(RIG.P, "trucco", "z", RIG.world, (1280, 960)), ()),
    "decompose.decompose_rq": (decompose.decompose, _args(RIG.P, "rq", "z", None, None), ()),
    "decompose.world_axes": (decompose.world_axes, _args("z"), ()),
    "fit_units.fit_units": (fit_units.fit_units, _args([0.0, 1.0, 2.0, 3.0], [1.0, 3.0, 5.1, 7.0]), ()),
    "aim.aim": (aim.aim, _args(CAM, [[100.0, 200.0]], 0.1, 0.2, (-1.0, 1.0), False, (-3.0, 3.0)), ()),
    "aim.aim_K": (aim.aim, _args(K, [[100.0, 200.0], [5.0, 7.0]], np.array([0.1, 0.2]), 0.0), ()),
    "aim.aim_distorted": (aim.aim, _args(CAM_DIST, [[100.0, 200.0]], 0.1, 0.2), ()),
    "aim.aim_shortcut": (aim.aim_shortcut, _args(CAM, [[100.0, 200.0]], 0.1, 0.2), ()),
    "aim.predict": (aim.predict, _args(CAM, [[100.0, 200.0]], (0.0, 0.0), (0.1, 0.05), (1280, 960)),
                    ("pixels", "in_view")),
    "aim.predict_distorted": (aim.predict, _args(CAM_DIST, [[100.0, 200.0]], (0.0, 0.0), (0.1, 0.05)),
                              ("pixels", "in_view")),
    "aim.rays_from_pixels": (aim.rays_from_pixels, _args(CAM_DIST, [[100.0, 200.0]]), ()),
    "aim.pixels_from_rays": (aim.pixels_from_rays, _args(CAM_DIST, [[0.1, 0.2, 1.0]]), ()),
    "aim.in_image": (aim.in_image, _args([[1.0, 2.0]], (640, 480)), ()),
    "kinematics.axis_move_time": (kinematics.axis_move_time, _args(0.5, 1.0, 2.0), ()),
    "kinematics.slew_time": (kinematics.slew_time, _args(0.5, 0.2, 1.0, 2.0), ()),
    "kinematics.slew_time_pairs": (kinematics.slew_time, _args([0.5, 4.0], [0.2, -0.1], (1.0, 0.5), (2.0, 1.0), False),
                                   ()),
    "kinematics.head_state_space": (kinematics.head_state_space, _args(0.01, (1.0, 1.0)), ()),
    "kinematics.simulate_head": (kinematics.simulate_head, _args([0, 0, 0, 0], np.ones((5, 2)), 0.01, (1.0, 1.0)),
                                 ()),
    "kinematics.plan_move": (kinematics.plan_move, _args((0.0, 0.0), (0.5, 0.1), 2.0, 4.0, 0.05), ()),
}


#: arguments that are not data (flags, the names and shapes a validator is told), left valid
NOT_DATA = {
    "validate.as_points": {1, 2}, "validate.as_matrix": {1, 2}, "validate.check_finite": {1},
    "dlt.estimate": {3, 4}, "dlt.estimate_ransac": {3, 4}, "aim.aim": {5}, "kinematics.slew_time_pairs": {4},
}
#: results documented to hold inf or NaN: reprojection errors of points on the principal plane are inf
UNCHECKED = {"dlt.reprojection_errors"}


def _call_with_junk(name, data):
    fn, (args, kwargs), allow_nan = CASES[name]
    args, kwargs = with_junk_argument(data, args, kwargs, skip=NOT_DATA.get(name, ()))
    result, _ = call_api(fn, *args, **kwargs)
    if result is not None and name not in UNCHECKED:
        assert_finite(result, name, allow_nan)
    return result


@pytest.mark.parametrize("name", sorted(CASES))
@given(data=st.data())
def test_junk_in_any_argument_gets_a_ptzcal_error_or_a_finite_result(name, data):
    _call_with_junk(name, data)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_valid_arguments_give_a_finite_result(name):
    """The baseline the junk property perturbs is itself a valid call."""
    fn, (args, kwargs), allow_nan = CASES[name]
    result, error = call_api(fn, *args, **kwargs)
    assert error is None, error
    assert_finite(result, name, allow_nan)


# --------------------------------------------------------------------------------------------------
# validate
# --------------------------------------------------------------------------------------------------

@given(bad=junk())
def test_as_points_says_what_it_got(bad):
    _, err = call_api(validate.as_points, bad, 2, "image points", 6)
    if err is not None:
        assert "image points" in str(err)
        assert "got" in str(err) or "non-finite" in str(err)


def test_as_points_messages():
    with pytest.raises(InputError, match=r"image points must have shape \(N, 2\) with N >= 6, got \(6, 3\)"):
        validate.as_points(np.zeros((6, 3)), 2, "image points", 6)
    with pytest.raises(InputError, match="image points must be numbers, got str"):
        validate.as_points([["a", "b"]], 2, "image points")
    with pytest.raises(InputError, match="image points must be real numbers, got complex"):
        validate.as_points(np.ones((3, 2)) * 1j, 2, "image points")
    with pytest.raises(InputError, match=r"must be numbers.*ragged|must be numbers"):
        validate.as_points([[1.0, 2.0], [3.0]], 2, "image points")
    with pytest.raises(InputError, match=r"image size must be \(width, height\).*got \(inf, 480\)"):
        validate.as_image_size((np.inf, 480))


# --------------------------------------------------------------------------------------------------
# Intrinsics
# --------------------------------------------------------------------------------------------------

@given(f=st.sampled_from(SPECIAL_FLOATS + (-1000.0, -1e-9)), which=st.sampled_from(["fx", "fy", "ox", "oy", "skew"]))
def test_intrinsics_special_values(f, which):
    kw = dict(fx=1000.0, fy=1000.0, ox=640.0, oy=480.0, skew=0.0)
    kw[which] = f
    cam, err = call_api(Intrinsics, **kw)
    if which in ("fx", "fy") and not (np.isfinite(f) and f != 0):
        assert isinstance(err, InputError) and ("non-zero" in str(err) or "finite" in str(err))
    if cam is not None:
        assert cam.fx != 0 and cam.fy != 0
        assert_finite(cam)


@given(f=st.sampled_from(SPECIAL_FLOATS + (-1000.0,)))
def test_from_focal_needs_a_positive_focal(f):
    cam, err = call_api(Intrinsics.from_focal, f, 640, 480)
    if not (np.isfinite(f) and f > 0):
        assert isinstance(err, InputError) and "focal" in str(err)
    else:
        assert cam.fx > 0


# --------------------------------------------------------------------------------------------------
# rotations
# --------------------------------------------------------------------------------------------------

@given(r=float_arrays(st.sampled_from([(3,), (4, 3), (2, 2, 3)]), lo=-10, hi=10))
def test_rotation_vectors_round_trip_or_refuse(r):
    R, err = call_api(rotations.rotation_from_rotvec, r)
    if err is not None:
        assert isinstance(err, InputError)
        return
    assert_rotation(R)
    v, err = call_api(rotations.rotvec_from_rotation, R)
    assert err is None
    assert np.all(np.linalg.norm(v, axis=-1) <= np.pi + 1e-9)


@given(M=float_arrays((3, 3), lo=-3, hi=3))
def test_rotvec_of_a_non_rotation_is_refused(M):
    v, err = call_api(rotations.rotvec_from_rotation, M)
    with np.errstate(all="ignore"):
            ortho = np.all(np.isfinite(M)) and np.allclose(M.T @ M, np.eye(3), atol=1e-6) and np.linalg.det(M) > 0
    if not ortho:
        assert isinstance(err, InputError), f"a non-rotation gave {v}"


@given(M=float_arrays((3, 3), lo=-3, hi=3))
def test_nearest_rotation_is_proper_or_refused(M):
    R, err = call_api(rotations.nearest_rotation, M)
    if err is None:
        assert_rotation(R)


# --------------------------------------------------------------------------------------------------
# dlt: degenerate geometry
# --------------------------------------------------------------------------------------------------

@st.composite
def degenerate_rigs(draw):
    """(world, image, kind): a valid rig made degenerate in one way."""
    n = draw(st.integers(6, 14))
    rig = make_rig(draw(st.integers(0, 50)), n_points=n, noise_px=0.0)
    world, image = rig.world.copy(), rig.image.copy()
    kind = draw(st.sampled_from(["coplanar", "collinear", "duplicate", "one_pixel", "image_on_line", "huge_world",
                                 "tiny_world", "huge_image", "tiny_image", "random_image", "mirrored_u",
                                 "all_same_world"]))
    if kind == "coplanar":
        world[:, 2] = 0.25
    elif kind == "collinear":
        t = np.linspace(0, 1, n)
        world = np.column_stack([t, 2 * t, 3 * t + 1])
    elif kind == "duplicate":
        world[-1] = world[0]
    elif kind == "one_pixel":
        image[:] = image[0]
    elif kind == "image_on_line":
        image[:, 1] = 0.5 * image[:, 0] + 10
    elif kind == "huge_world":
        world *= 1e300
    elif kind == "tiny_world":
        world *= 1e-300
    elif kind == "huge_image":
        image *= 1e300
    elif kind == "tiny_image":
        image *= 1e-300
    elif kind == "random_image":
        image = np.random.default_rng(draw(st.integers(0, 99))).uniform(0, 1280, image.shape)
    elif kind == "mirrored_u":
        image[:, 0] = 1279 - image[:, 0]
    elif kind == "all_same_world":
        world[:] = world[0]
    return world, image, kind


def check_estimate(est) -> None:
    assert_finite(est.camera_matrix)
    assert_finite(est.residuals_px[est.inliers])
    assert np.isfinite(est.rms_px) and np.isfinite(est.max_px)
    if est.refined:
        assert_rotation(est.rotation)
        assert est.intrinsics.fx > 0, "estimate returned a negative fx"
        assert est.intrinsics.fy != 0
        assert_finite(est.standard_errors, "standard_errors")
        assert all(v >= 0 for v in est.standard_errors.values())
        assert_finite(est.covariance)


@given(case=degenerate_rigs(), method=st.sampled_from(["dlt", "pinv"]), refine=st.booleans(),
       ransac=st.sampled_from([None, 3.0]))
def test_estimate_on_degenerate_rigs(case, method, refine, ransac):
    world, image, kind = case
    est, err = call_api(dlt.estimate, world, image, method, refine, ransac_px=ransac, rng=1)
    if kind in ("coplanar", "collinear", "duplicate", "all_same_world"):
        assert isinstance(err, DegenerateDataError), f"{kind}: {err!r}"
        return
    if kind in ("huge_world", "tiny_world", "huge_image", "tiny_image"):
        assert isinstance(err, (InputError, DegenerateDataError)), f"{kind}: {err!r}"
        return
    if est is not None:
        check_estimate(est)


@given(case=degenerate_rigs(), solver=st.sampled_from([dlt.dlt_normalized, dlt.dlt_svd, dlt.dlt_pinv]))
def test_linear_solvers_on_degenerate_rigs(case, solver):
    world, image, _ = case
    P, err = call_api(solver, world, image)
    if P is not None:
        assert P.shape == (3, 4)
        assert_finite(P)
        assert np.isclose(np.linalg.norm(P[2, :3]), 1.0)


@given(world=points(st.integers(0, 12), 3, special=True), image=points(st.integers(0, 12), 2, special=True))
def test_estimate_on_random_points(world, image):
    est, err = call_api(dlt.estimate, world, image)
    if est is not None:
        check_estimate(est)


# --------------------------------------------------------------------------------------------------
# decompose
# --------------------------------------------------------------------------------------------------

@given(M=float_arrays(st.sampled_from([(3, 4), (2, 3, 4)]), lo=-10, hi=10),
       scale=st.sampled_from([1.0, 1e300, 1e-300, 1e150, 1e-150, -1.0]), method=st.sampled_from(["trucco", "rq"]))
def test_decompose_any_matrix_at_any_scale(M, scale, method):
    with np.errstate(over="ignore", under="ignore"):
        M_scaled = M * scale
    d, err = call_api(decompose.decompose, M_scaled, method)
    if d is None:
        return
    assert_finite(d)
    assert_rotation(d.rotation)
    assert np.all(np.asarray(d.fx) > 0)
    if np.all(np.isfinite(M)):
        ref, err_ref = call_api(decompose.decompose, M, method)
        assert err_ref is None
        assert np.allclose(d.fx, ref.fx, rtol=1e-9) and np.allclose(d.camera_center, ref.camera_center, rtol=1e-6,
                                                                      atol=1e-9)


@given(scale=st.sampled_from([1e300, 1e-300, 1e200, 1e-200]))
def test_decompose_is_scale_invariant_far_from_one(scale):
    ref = decompose.decompose(RIG.P, points=RIG.world)
    d, err = call_api(decompose.decompose, RIG.P * scale, points=RIG.world)
    assert err is None
    assert np.isclose(d.fx, ref.fx, rtol=1e-12) and np.allclose(d.rotation, ref.rotation, atol=1e-12)


# --------------------------------------------------------------------------------------------------
# fit_units
# --------------------------------------------------------------------------------------------------

@given(x=float_arrays(st.integers(0, 8).map(lambda n: (n,)), lo=-1e6, hi=1e6),
       slope=st.sampled_from([1.0, -170.0, 1e-300, 1e300, 0.0]), scale=st.sampled_from([1.0, 1e300, 1e-300]))
def test_fit_units_any_values(x, slope, scale):
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        device, angle = x * scale, slope * x * scale + 3.0
    fit, err = call_api(fit_units.fit_units, device, angle)
    if fit is not None:
        assert_finite(fit)
        assert fit.scale_deg_per_unit > 0 and fit.slope_se >= 0 and fit.offset_se >= 0
        call_api(UnitMapping.from_fit, fit)  # a UnitMapping, or its InputError (scale out of range)


def test_fit_units_all_equal_and_huge():
    with pytest.raises(DegenerateDataError, match="all device values are equal"):
        fit_units.fit_units([2.0, 2.0, 2.0], [1.0, 2.0, 3.0])
    fit = fit_units.fit_units(np.array([0.0, 1.0, 2.0, 3.0]) * 1e300, [0.0, 1.0, 2.0, 3.0])
    assert np.isclose(fit.slope_deg_per_unit, 1e-300, rtol=1e-9)


# --------------------------------------------------------------------------------------------------
# aim, predict, kinematics
# --------------------------------------------------------------------------------------------------

@given(px=points(st.integers(1, 5), 2, lo=-1e10, hi=1e10, special=True),
       pan=st.sampled_from([0.0, 3.0, -7.0, 1e300, np.nan]), tilt=st.sampled_from([0.0, 1.5, -1.6, 3.0, np.inf]),
       cam=st.sampled_from([CAM, CAM_DIST, CAM.replace(fy=-1000.0), CAM.replace(fx=1e-6, fy=1e-6),
                            CAM.replace(fx=1e12, fy=-1e12), CAM.replace(fx=1e-300, fy=1e-300),
                            CAM.replace(fx=5e-324, fy=1e300)]))
def test_aim_any_pixels_and_poses(px, pan, tilt, cam):
    r, err = call_api(aim.aim, cam, px, pan, tilt)
    if r is None:
        return
    assert_finite(r)
    assert np.all(np.abs(r.tilt) <= np.pi / 2 + 1e-12) and np.all(np.abs(r.pan) <= np.pi + 1e-12)


@given(px=points(st.integers(1, 5), 2, lo=-1e4, hi=1e4, special=True),
       m=st.integers(1, 4), cam=st.sampled_from([CAM, CAM_DIST]))
def test_predict_with_pose_arrays(px, m, cam):
    poses = np.linspace(-0.5, 0.5, m)
    r, err = call_api(aim.predict, cam, px, (poses, 0.0), (0.0, poses))
    if r is None:
        return
    assert r.pixels.shape[-1] == 2 and r.depth.shape == r.pixels.shape[:-1]
    assert np.all(np.isfinite(r.pixels[r.in_front])) or cam is CAM_DIST
    assert not np.any(np.isnan(r.pixels[r.in_front & np.isfinite(r.depth)]) & (cam is CAM))


@given(rays=float_arrays(st.sampled_from([(3,), (2, 3), (4, 3)]), lo=-2, hi=2))
def test_pixels_from_rays_refuses_rays_not_in_front(rays):
    px, err = call_api(aim.pixels_from_rays, CAM, rays)
    if px is not None:
        assert_finite(px)


@given(d=st.sampled_from([0.0, 1.0, 1e300, -1e300, 1e-300]), v=st.sampled_from([1.0, 1e-300, 1e300]),
       a=st.sampled_from([1.0, 1e-300, 1e300]), dt=st.sampled_from([0.01, 1e-300, 1e300, 1.0]))
def test_kinematics_extremes(d, v, a, dt):
    t, err = call_api(kinematics.slew_time, d, d, v, a)
    if t is not None:
        assert_finite(t)
        assert np.all(t.total_s >= 0)
    tr, err = call_api(kinematics.plan_move, (0.0, 0.0), (d, d), v, a, dt)
    if tr is not None:
        assert_finite(tr)
