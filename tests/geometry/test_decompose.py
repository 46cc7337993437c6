"""Decomposition of camera matrices (docs/decompose.md): round trips, signs, handedness, orientation, real data."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptzcal.errors import DegenerateDataError, InputError, PtzcalWarning
from ptzcal.geometry.decompose import WORLD_UP, decompose, world_axes
from ptzcal.geometry.rotations import Rz, base_from_camera, nearest_rotation, rotation_from_rotvec
from tests.strategies import intrinsics, pan_tilt, rotations

REL = 1e-9  # relative tolerance for exact (noise-free) matrices


def compose(K, R, C):
    """P = K [R | -R C] for one camera or a stack."""
    T = -np.einsum("...ij,...j->...i", R, C)
    return K @ np.concatenate([R, T[..., None]], axis=-1), T


def random_cameras(rng, n, skew=False):
    """n random cameras with the world origin in front: K, R (proper), C, T and P = s K [R | T], s random +-."""
    from ptzcal.synth.stack import make_stack

    P, K, R, C = make_stack(n, seed=int(rng.integers(1 << 31)), skew=skew)
    T = -np.einsum("nij,nj->ni", R, C)
    assert np.all(T[:, 2] > 0)
    return K, R, C, T, P


def assert_close(a, b, rel=REL, scale=None):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    s = np.max(np.abs(b)) if scale is None else scale
    assert np.max(np.abs(a - b)) <= rel * max(s, 1e-300), (np.max(np.abs(a - b)), rel * s)


# --- round trips -------------------------------------------------------------------------------------------------


@settings(deadline=None)
@given(cam=intrinsics(), R=rotations(), c=st.tuples(*[st.floats(-100, 100)] * 3),
       depth=st.floats(0.5, 1000), log_scale=st.floats(-6, 6), negative=st.booleans(),
       method=st.sampled_from(["trucco", "rq"]))
def test_round_trip_any_scale_and_sign(cam, R, c, depth, log_scale, negative, method):
    C = np.array(c)
    P, T = compose(cam.K, R, C)
    scale = (-1 if negative else 1) * 10.0 ** log_scale
    front = C + depth * R[2]  # a point on the optical axis, in front of the camera
    d = decompose(scale * P, method=method, points=front)
    assert d.sign_rule == "points" and d.handedness == "right"
    for got, want in ((d.fx, cam.fx), (d.fy, cam.fy), (d.ox, cam.ox), (d.oy, cam.oy)):
        assert abs(got - want) <= REL * cam.fx
    assert abs(d.skew) <= REL * cam.fx
    assert_close(d.rotation, R, scale=1.0)
    span = max(np.abs(C).max(), 1.0)
    assert_close(d.camera_center, C, scale=span)
    assert_close(d.translation, T, scale=span)
    assert d.orthogonality_error < 1e-12
    assert abs(np.linalg.det(d.rotation) - 1) < 1e-12


def test_batched_stack_matches_single_and_truth(rng):
    K, R, C, T, P = random_cameras(rng, 200)
    scale = rng.uniform(0.1, 10, 200) * rng.choice([-1, 1], 200)
    d = decompose(P * scale[:, None, None])
    assert d.fx.shape == (200,) and d.rotation.shape == (200, 3, 3) and d.camera_center.shape == (200, 3)
    assert set(d.sign_rule) == {"origin"} and set(d.handedness) == {"right"}
    assert_close(d.fx, K[:, 0, 0])
    assert_close(d.fy, K[:, 1, 1])
    assert_close(d.ox, K[:, 0, 2], scale=K[:, 0, 0].max())
    assert_close(d.oy, K[:, 1, 2], scale=K[:, 0, 0].max())
    assert_close(d.rotation, R, scale=1.0)
    assert_close(d.camera_center, C, scale=50.0)
    assert_close(d.translation, T, scale=50.0)
    for i in (0, 57, 199):
        one = decompose(P[i] * scale[i])
        assert abs(one.fx - d.fx[i]) <= 1e-12 * one.fx
        assert_close(one.rotation, d.rotation[i], rel=1e-12, scale=1.0)
        assert one.sign_rule == d.sign_rule[i]
    # the rebuilt matrix reproduces the input up to scale (the sign of m34 is the sign of the scale: Tz > 0)
    Pn = P / (np.linalg.norm(P[:, 2, :3], axis=1) * np.sign(P[:, 2, 3]))[:, None, None]
    assert_close(d.camera_matrix, Pn, scale=np.abs(Pn).max())


def test_shared_points_choose_the_sign_for_a_stack(rng):
    K, R, C, T, P = random_cameras(rng, 20)
    # move the world origin behind every camera: world points are still in front
    shift = 2.0 * T[:, 2:3] * R[:, 2, :]  # along each optical axis
    C2 = C + shift
    P2, T2 = compose(K, R, C2)
    assert np.all(T2[:, 2] < 0)
    front = C2 + 5.0 * R[:, 2, :]  # per camera (N, K=1, 3)
    d = decompose(-P2, points=front[:, None, :])
    assert set(d.sign_rule) == {"points"} and set(d.handedness) == {"right"}
    assert_close(d.rotation, R, scale=1.0)
    # without points the origin rule is fooled (the camera looks backwards): it says so in sign_rule/handedness
    d0 = decompose(-P2)
    assert set(d0.sign_rule) == {"origin"} and set(d0.handedness) == {"left"}


def test_origin_on_principal_plane_falls_back_to_right_handed():
    K = np.array([[800.0, 0, 320], [0, 820, 240], [0, 0, 1]])
    R = base_from_camera(0.3, -0.2).T
    C = R.T @ np.array([1.0, 2.0, 0.0])  # origin at camera depth 0: Tz = 0
    P, T = compose(K, R, C)
    assert abs(T[2]) < 1e-12
    for s in (1.0, -2.5):
        with pytest.warns(PtzcalWarning, match="principal plane"):
            d = decompose(s * P)
        assert d.sign_rule == "right-handed" and d.handedness == "right"
        assert_close(d.rotation, R, scale=1.0)
        assert abs(d.fy - 820) < 1e-9


# --- skew, noise, handedness -------------------------------------------------------------------------------------


def test_skewed_camera_rq_recovers_skew_trucco_reports_zero_skew_approximation(rng):
    K, R, C, T, P = random_cameras(rng, 50, skew=True)
    rq = decompose(P, method="rq")
    assert_close(rq.skew, K[:, 0, 1], scale=K[:, 0, 0].max())
    assert_close(rq.fx, K[:, 0, 0])
    assert_close(rq.rotation, R, scale=1.0)
    assert np.all(rq.orthogonality_error < 1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PtzcalWarning)
        tr = decompose(P, method="trucco")
    assert np.all(tr.skew == 0)
    # zero-skew model: fx absorbs the skew, fx' = sqrt(fx^2 + s^2), and r1 leans towards r2 by angle atan(s / fx)
    assert_close(tr.fx, np.hypot(K[:, 0, 0], K[:, 0, 1]))
    assert_close(tr.fy, K[:, 1, 1])
    lean = K[:, 0, 1] / np.hypot(K[:, 0, 0], K[:, 0, 1])  # cos of the angle between r1' and r2
    assert_close(tr.orthogonality_error, np.sqrt(2) * np.abs(lean), rel=1e-9, scale=1.0)
    # the camera centre from the null vector stays exact whatever the skew; R, T, C agree
    assert_close(tr.camera_center, C, scale=50.0)
    assert_close(tr.translation, -np.einsum("nij,nj->ni", tr.rotation, tr.camera_center), rel=1e-12, scale=50.0)
    assert np.allclose(np.linalg.det(tr.rotation), 1.0, atol=1e-12)


def test_trucco_warns_for_large_skew():
    K = np.array([[1000.0, 100.0, 320], [0, 1000, 240], [0, 0, 1]])
    P, _ = compose(K, np.eye(3), np.array([0, 0, -5.0]))
    with pytest.warns(PtzcalWarning, match="method 'rq'"):
        d = decompose(P)
    assert d.orthogonality_error > 0.1 and d.warnings


@pytest.mark.filterwarnings("ignore:camera matrix .* from orthonormal:ptzcal.errors.PtzcalWarning")
def test_nearest_rotation_matches_svd_on_noisy_stacks(rng):
    # 1e-3 relative noise puts a few of the 500 Trucco rotations past the 0.01 orthogonality warning: expected here
    K, R, C, T, P = random_cameras(rng, 500)
    noisy = P * (1 + rng.normal(scale=1e-3, size=P.shape))
    for method in ("trucco", "rq"):
        d = decompose(noisy, method=method)
        Rt = d.rotation
        assert np.allclose(np.linalg.det(Rt), 1.0, atol=1e-12)
        assert np.abs(Rt @ np.swapaxes(Rt, 1, 2) - np.eye(3)).max() < 1e-12
        assert set(d.handedness) == {"right"}
    # Trucco's R is the nearest rotation (SVD) to the unorthonormalized rows r1, r2, r3
    tr = decompose(noisy, method="trucco")
    q = noisy / np.linalg.norm(noisy[:, 2, :3], axis=1)[:, None, None]
    q = q[:, :, :3] * np.sign(noisy[:, 2, 3])[:, None, None]
    r1 = q[:, 0] - tr.ox[:, None] * q[:, 2]
    r2 = q[:, 1] - tr.oy[:, None] * q[:, 2]
    R0 = np.stack([r1 / np.linalg.norm(r1, axis=1)[:, None], r2 / np.linalg.norm(r2, axis=1)[:, None], q[:, 2]], 1)
    assert np.abs(tr.rotation - nearest_rotation(R0)).max() < 1e-12
    assert_close(tr.orthogonality_error, np.linalg.norm(R0 @ np.swapaxes(R0, 1, 2) - np.eye(3), axis=(1, 2)),
                 rel=1e-6, scale=tr.orthogonality_error.max())


@pytest.mark.parametrize("method", ["trucco", "rq"])
def test_mirrored_v_axis_is_left_handed_with_negative_fy(method):
    # v pointing up: K with -fy; the decomposition returns the proper rotation and the matching sign on fy
    R = base_from_camera(0.4, 0.1).T
    C = np.array([0.5, -0.2, -8.0])
    K = np.array([[900.0, 0, 320], [0, -950.0, 240], [0, 0, 1]])
    P, T = compose(K, R, C)
    d = decompose(-3 * P, method=method)
    assert d.handedness == "left"
    assert abs(d.fy + 950.0) < 1e-9 and abs(d.fx - 900.0) < 1e-9
    assert_close(d.rotation, R, scale=1.0)
    assert abs(np.linalg.det(d.rotation) - 1) < 1e-12
    assert_close(d.camera_matrix, P / np.linalg.norm(P[2, :3]), scale=1000.0)


def test_mirrored_u_axis_is_left_handed_and_reproduces_the_matrix():
    R = base_from_camera(-0.4, 0.3).T
    K = np.array([[-900.0, 0, 320], [0, 950.0, 240], [0, 0, 1]])
    P, _ = compose(K, R, np.array([1.0, 2.0, -6.0]))
    d = decompose(P)
    assert d.handedness == "left" and d.fy < 0 and d.fx > 0
    assert abs(np.linalg.det(d.rotation) - 1) < 1e-12
    assert_close(d.camera_matrix, P, scale=1000.0)


# --- agreement with OpenCV -------------------------------------------------------------------------------------


def cv2_parts(P):
    """cv2.decomposeProjectionMatrix with its signs normalized: positive-diagonal K, proper R, centre C."""
    K, R, t = cv2.decomposeProjectionMatrix(P)[:3]
    K = K / K[2, 2]
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    if np.linalg.det(R) < 0:  # P was given with the negative sign
        R = -R
    return K, R, (t[:3] / t[3]).ravel()


def test_agrees_with_opencv_decompose_projection_matrix(rng):
    K, R, C, T, P = random_cameras(rng, 30, skew=True)
    d = decompose(-7.0 * P, method="rq")
    for i in range(30):
        Kc, Rc, Cc = cv2_parts(-7.0 * P[i])
        assert_close(d.K[i], Kc, scale=Kc[0, 0])
        assert_close(d.rotation[i], Rc, rel=1e-8, scale=1.0)
        assert_close(d.camera_center[i], Cc, scale=50.0)


# --- bad input ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("M, err, msg", [
    (np.zeros((3, 3)), InputError, r"shape \(3, 4\) or \(N, 3, 4\), got \(3, 3\)"),
    (np.ones((2, 3, 3)), InputError, r"got \(2, 3, 3\)"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, np.nan, 1]], InputError, "non-finite"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], DegenerateDataError, "third row"),
    ([[1, 2, 3, 4], [2, 4, 6, 8], [0, 0, 1, 1]], DegenerateDataError, "rank < 3"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [1, 1, 0, 1]], DegenerateDataError, "singular"),
])
def test_degenerate_and_malformed_matrices(M, err, msg):
    with pytest.raises(err, match=msg):
        decompose(M)


def test_stack_error_names_the_matrix():
    M = np.tile(np.hstack([np.eye(3), [[0], [0], [1]]]), (4, 1, 1))
    M[2, 1] = 2 * M[2, 0]
    with pytest.raises(DegenerateDataError, match=r"camera matrix 2 \(of 4"):
        decompose(M)


@pytest.mark.parametrize("kw, msg", [
    ({"method": "svd"}, "method must be one of trucco, rq"),
    ({"world_up": "up"}, "world up axis"),
    ({"points": np.zeros((3, 2))}, r"points must have shape \(K, 3\)"),
    ({"points": [[0, 0, np.inf]]}, "non-finite"),
    ({"image_size": (640, -1)}, "positive integers"),
    ({"frame": "opengl"}, "camera frame"),
])
def test_bad_arguments(kw, msg):
    with pytest.raises(InputError, match=msg):
        decompose(np.hstack([np.eye(3), [[0], [0], [1]]]), **kw)


# --- world orientation: sign tests ------------------------------------------------------------------------------


def camera_rotation(pan_deg, tilt_deg, roll_deg=0.0, world_up="z"):
    """World-to-camera R of a camera with the given world orientation, built from the documented rule."""
    right, fwd, up = world_axes(world_up)
    p, t, r = np.radians([pan_deg, tilt_deg, roll_deg])
    d = np.cos(t) * (np.sin(p) * right + np.cos(p) * fwd) + np.sin(t) * up
    x0 = np.cos(p) * right - np.sin(p) * fwd  # level, to the right of the heading
    y0 = np.cross(d, x0)
    x = np.cos(r) * x0 + np.sin(r) * y0
    return np.stack([x, np.cross(d, x), d])


def orientation_of(R, world_up="z"):
    P, _ = compose(np.diag([1000.0, 1000.0, 1.0]), R, -5.0 * R[2])
    d = decompose(P, world_up=world_up)
    return d.pan_deg, d.tilt_deg, d.roll_deg


def test_sign_level_camera_up_z_looks_along_plus_y_with_zero_angles():
    # up = +z, pan 0: optical axis +Y, camera x (right) = +X, camera y (down) = -Z
    R = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    assert np.allclose(orientation_of(R), (0, 0, 0), atol=1e-12)


def test_sign_camera_looking_up_has_positive_tilt():
    up_tilted = base_from_camera(0.0, np.radians(20)).T @ camera_rotation(0, 0)  # the head tilts up by 20 deg
    pan, tilt, roll = orientation_of(up_tilted)
    assert abs(tilt - 20) < 1e-9 and abs(pan) < 1e-9 and abs(roll) < 1e-9
    assert up_tilted[2, 2] > 0  # the optical axis has a positive z (up) component


def test_sign_camera_turned_towards_plus_x_has_positive_pan():
    # compass-like: pan +90 looks along +X (east of +Y north), i.e. the head panned right
    R = base_from_camera(np.radians(90), 0.0).T @ camera_rotation(0, 0)
    assert np.allclose(R[2], [1, 0, 0], atol=1e-12)
    pan, tilt, roll = orientation_of(R)
    assert abs(pan - 90) < 1e-9 and abs(tilt) < 1e-9 and abs(roll) < 1e-9


def test_sign_positive_roll_turns_camera_x_towards_camera_y():
    R = Rz(np.radians(15)).T @ camera_rotation(0, 0)  # camera rotated +15 deg about its own optical axis
    assert R[0, 2] < 0  # the camera's x axis (right) now dips down: towards camera y
    pan, tilt, roll = orientation_of(R)
    assert abs(roll - 15) < 1e-9 and abs(pan) < 1e-9 and abs(tilt) < 1e-9


@settings(deadline=None)
@given(pt=pan_tilt(max_tilt_deg=85))
def test_world_up_minus_y_reads_back_the_head_pan_and_tilt(pt):
    # a world aligned with the head's base frame (x right, y down, z forward): R = B(pan, tilt)^T
    pan, tilt = pt
    p, t, r = orientation_of(base_from_camera(pan, tilt).T, world_up="-y")
    assert abs(((p - np.degrees(pan)) + 180) % 360 - 180) < 1e-8
    assert abs(t - np.degrees(tilt)) < 1e-8 and abs(r) < 1e-8


@settings(deadline=None)
@given(up=st.sampled_from(WORLD_UP), pan=st.floats(-179, 179), tilt=st.floats(-85, 85), roll=st.floats(-179, 179))
def test_orientation_round_trip_for_every_up_axis(up, pan, tilt, roll):
    R = camera_rotation(pan, tilt, roll, up)
    assert abs(np.linalg.det(R) - 1) < 1e-12
    p, t, r = orientation_of(R, world_up=up)
    assert abs(p - pan) < 1e-7 and abs(t - tilt) < 1e-7 and abs(r - roll) < 1e-7


def test_world_axes_are_right_handed_and_documented():
    assert world_axes("z").tolist() == np.eye(3).tolist()  # right +X, forward +Y, up +Z
    assert world_axes("-y")[0].tolist() == [1, 0, 0] and world_axes("-y")[1].tolist() == [0, 0, 1]
    for up in WORLD_UP:
        assert abs(np.linalg.det(world_axes(up)) - 1) < 1e-15
    assert world_axes("+z").tolist() == world_axes("z").tolist()


@pytest.mark.parametrize("tilt, expect_pan", [(90.0, 30.0), (-90.0, 30.0)])
def test_looking_straight_up_or_down_gives_finite_angles(tilt, expect_pan):
    # the head panned to 30 then tilted to +-90: pan is read from the camera's y axis, roll is 0
    R = (base_from_camera(np.radians(30), np.radians(tilt)).T @ camera_rotation(0, 0))
    p, t, r = orientation_of(R)
    assert abs(t - tilt) < 1e-9 and abs(p - expect_pan) < 1e-6 and abs(r) < 1e-9


# --- frames, fields ----------------------------------------------------------------------------------------------


def test_trucco_frame_negates_x_and_y_and_keeps_the_camera():
    K = np.array([[900.0, 0, 320], [0, 950, 240], [0, 0, 1]])
    R = base_from_camera(0.2, 0.1).T
    C = np.array([0.1, 0.2, -4.0])
    P, _ = compose(K, R, C)
    cv = decompose(P)
    tr = decompose(P, frame="trucco")
    assert np.allclose(tr.rotation, np.diag([-1, -1, 1]) @ cv.rotation, atol=1e-15)
    assert np.allclose(tr.camera_center, cv.camera_center) and tr.fx == cv.fx and tr.pan_deg == cv.pan_deg
    X = np.array([0.3, -0.2, 1.0])
    xt = tr.rotation @ X + tr.translation  # Trucco model: u = -fx x/z + ox
    u = -tr.fx * xt[0] / xt[2] + tr.ox
    p = P @ np.append(X, 1)
    assert abs(u - p[0] / p[2]) < 1e-9
    assert np.allclose(tr.camera_matrix, P / np.linalg.norm(P[2, :3]))
    assert tr.as_dict()["frame"] == "trucco"


def test_fields_intrinsics_rotation_vector_and_dict():
    K = np.array([[900.0, 1.5, 320], [0, 950, 240], [0, 0, 1]])
    R = base_from_camera(0.2, 0.1).T
    P, _ = compose(K, R, np.array([0.1, 0.2, -4.0]))
    d = decompose(P, method="rq", image_size=(640, 480))
    intr = d.intrinsics
    assert (intr.image_width, intr.image_height) == (640, 480)
    assert np.allclose(intr.K, K)
    assert np.allclose(rotation_from_rotvec(d.rotation_vector), R, atol=1e-12)
    out = d.as_dict()
    assert list(out) == ["intrinsics", "rotation", "translation", "camera_center", "rotation_vector", "orientation",
                         "orthogonality_error", "handedness", "sign_rule", "method", "image_width", "image_height"]
    assert set(out["orientation"]) == {"pan_deg", "tilt_deg", "roll_deg", "world_up"}
    stack = decompose(np.stack([P, 2 * P]))
    assert len(stack.intrinsics) == 2 and stack.rotation_vector.shape == (2, 3)


# --- real data ---------------------------------------------------------------------------------------------------


def test_templering_all_views_batched_and_scaled(shared_data, rng):
    path = shared_data("templering", "templeR_par.txt")
    rows = np.loadtxt(path, skiprows=1, usecols=range(1, 22))
    K = rows[:, :9].reshape(-1, 3, 3)
    R = rows[:, 9:18].reshape(-1, 3, 3)
    t = rows[:, 18:21]
    assert len(rows) == 47
    P = K @ np.concatenate([R, t[..., None]], axis=-1)
    scale = rng.uniform(1e-3, 1e3, 47) * rng.choice([-1, 1], 47)
    C = -np.einsum("nji,nj->ni", R, t)
    for method in ("trucco", "rq"):
        d = decompose(P * scale[:, None, None], method=method, image_size=(640, 480))
        assert_close(d.K, K, rel=REL)
        assert_close(d.rotation, R, rel=REL, scale=1.0)
        assert_close(d.translation, t, rel=REL)
        assert_close(d.camera_center, C, rel=REL)
        assert set(d.handedness) == {"right"} and set(d.sign_rule) == {"origin"}


MERTON = {1: (1116.0, 1101.8, 435.7, 351.6), 2: (1132.5, 1111.7, 448.7, 359.7), 3: (1094.5, 1093.1, 432.1, 364.4)}


@pytest.mark.parametrize("view", [1, 2, 3])
def test_merton_authors_matrices_give_the_published_intrinsics(shared_data, view):
    P = np.loadtxt(shared_data("merton1", "2D", f"00{view}.P"))
    d = decompose(P)
    # the reference values are given to 0.1 px: agree within rounding (0.05 px) plus 0.01 px
    assert np.allclose([d.fx, d.fy, d.ox, d.oy], MERTON[view], atol=0.06, rtol=0)
    rq = decompose(P, method="rq")
    Kc, Rc, Cc = cv2_parts(P)
    assert_close(rq.K, Kc, rel=1e-9, scale=Kc[0, 0])
    assert_close(rq.camera_center, Cc, rel=1e-9)
    assert abs(rq.fx - d.fx) < 0.01 and abs(rq.ox - d.ox) < 1e-9  # the authors' P has (almost) no skew
    assert d.handedness == "right"


def test_a_singular_matrix_written_to_ten_digits_is_refused_as_singular():
    from ptzcal.synth.rig import make_rig

    M = make_rig(2024, n_points=20, noise_px=0.3).P
    rank2 = np.array([[float(f"{v:.10g}") for v in row] for row in np.r_[M[:2], [M[0] + M[1]]]])
    with pytest.raises(DegenerateDataError, match="rank < 3"):
        decompose(rank2)
    affine = M.copy()
    affine[2, :3] = np.array([float(f"{v:.10g}") for v in (0.3 * M[0, :3] + 0.7 * M[1, :3])])  # M[:, :3] singular
    with pytest.raises(DegenerateDataError, match="singular|rank"):
        decompose(affine)


@pytest.mark.parametrize("focal_px", [1e3, 1e6, 1e9])
def test_long_lenses_are_not_taken_for_singular(focal_px):
    K = np.array([[focal_px, 0, 640], [0, focal_px, 480], [0, 0, 1.0]])
    R = np.eye(3)
    M = K @ np.c_[R, [0.1, -0.2, 5.0]]
    d = decompose(M)
    assert d.fx == pytest.approx(focal_px, rel=1e-9) and d.ox == pytest.approx(640, rel=1e-6)
