"""Sign tests for the pixel, camera-frame, projection and intrinsics conventions (docs/conventions.md).

Each test pins one choice numerically, against OpenCV where OpenCV defines it.
"""

from __future__ import annotations

import cv2
import numpy as np

from ptzcal.geometry.aim import pixels_from_rays, rays_from_pixels
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.decompose import decompose
from ptzcal.synth.rig import make_rig

K = np.array([[1000.0, 0.0, 640.0], [0.0, 1000.0, 480.0], [0.0, 0.0, 1.0]])


def test_sign_pixel_origin_is_the_centre_of_the_top_left_pixel():
    # OpenCV's image moments put a one-pixel dot at row 1, column 2 at (u, v) = (2, 1) exactly:
    # integer coordinates are pixel centres, u counts columns (right), v rows (down)
    img = np.zeros((3, 4), np.float64)
    img[1, 2] = 1.0
    m = cv2.moments(img)
    assert (m["m10"] / m["m00"], m["m01"] / m["m00"]) == (2.0, 1.0)
    # so the centre of a W x H image is ((W - 1) / 2, (H - 1) / 2)
    cam = Intrinsics.from_focal(1000.0, 640, 480)
    assert (cam.ox, cam.oy) == (319.5, 239.5)


def test_sign_camera_x_right_y_down_maps_to_u_right_v_down():
    # a ray to the right of (x > 0) and below (y > 0) the optical axis lands right of and below (ox, oy)
    u, v = pixels_from_rays(K, np.array([[0.1, 0.2, 1.0]]))[0]
    assert u == 640.0 + 100.0 and v == 480.0 + 200.0
    # the same as OpenCV's projection (its camera frame is ptzcal's)
    cv_uv = cv2.projectPoints(np.array([[0.1, 0.2, 1.0]]), np.zeros(3), np.zeros(3), K, None)[0].ravel()
    np.testing.assert_allclose([u, v], cv_uv, atol=1e-9)
    np.testing.assert_allclose(rays_from_pixels(K, [[u, v]]), [[0.1, 0.2, 1.0]], atol=1e-15)


def test_sign_positive_skew_moves_points_below_the_axis_right():
    # K[0, 1] = skew: u = ox + fx x/z + skew y/z
    skewed = Intrinsics(fx=1000.0, fy=1000.0, ox=640.0, oy=480.0, skew=5.0)
    assert skewed.K[0, 1] == 5.0
    below, above = pixels_from_rays(skewed, np.array([[0.0, 0.2, 1.0], [0.0, -0.2, 1.0]]))
    assert below[0] == 640.0 + 1.0 and above[0] == 640.0 - 1.0


def test_sign_rotation_and_translation_are_world_to_camera():
    # X_cam = R X_world + T, P = K [R | T]: the decomposition gives back the camera the rig was made with,
    # every rig point at positive depth, and the camera centre C = -R^T T in the null space of P
    rig = make_rig(3, noise_px=0.0)
    d = decompose(-2.5 * rig.P, points=rig.world)  # any scale and sign
    X_cam = rig.world @ d.rotation.T + d.translation
    assert np.all(X_cam[:, 2] > 0)
    np.testing.assert_allclose(d.rotation, rig.R, atol=1e-9)
    np.testing.assert_allclose(d.camera_center, -rig.R.T @ rig.T, rtol=1e-9)
    np.testing.assert_allclose(rig.P @ np.append(d.camera_center, 1.0), 0.0, atol=1e-9)
    # and OpenCV's projectPoints with the same rvec/tvec reproduces the pixels (its extrinsics are world-to-camera)
    rvec = cv2.Rodrigues(d.rotation)[0]
    cv_uv = cv2.projectPoints(rig.world, rvec, d.translation, rig.K, None)[0].reshape(-1, 2)
    np.testing.assert_allclose(cv_uv, rig.image_clean, atol=1e-6)
