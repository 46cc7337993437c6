"""ptzcal.chessboard on synthetic truth: corner positions on a drawn board, intrinsics of a known camera."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ptzcal.chessboard import board_points, calibrate, detect_corners, parse_board, parse_length
from ptzcal.errors import PtzcalError


def drawn_board(cols=9, rows=6, square=40, margin=60):
    """A fronto-parallel board of (cols + 1) x (rows + 1) squares drawn as whole pixel blocks."""
    h, w = (rows + 1) * square + 2 * margin, (cols + 1) * square + 2 * margin
    img = np.full((h, w), 255, np.uint8)
    iy, ix = np.mgrid[0:rows + 1, 0:cols + 1]
    for y, x in zip(iy.ravel(), ix.ravel(), strict=True):  # the squares of a test image, not points
        if (x + y) % 2 == 0:
            img[margin + y * square:margin + (y + 1) * square, margin + x * square:margin + (x + 1) * square] = 0
    return img


def test_corners_of_a_drawn_board_are_found_at_the_pixel_block_edges():
    # squares fill whole pixels [m + k s, m + (k + 1) s): the edge between two blocks is half a pixel before
    # m + k s in ptzcal's (OpenCV's) coordinates, whose integers are pixel centres
    img = cv2.GaussianBlur(drawn_board(), (5, 5), 1.0)  # a little blur, as a lens would
    corners = detect_corners(img, (9, 6))
    assert corners is not None and corners.shape == (54, 2)
    expect = 60 + 40 * (board_points(9, 6, 1.0)[:, :2] + 1) - 0.5
    # OpenCV may start the rows at either end of a symmetric board: compare as sets of points
    d = np.linalg.norm(corners[:, None, :] - expect[None, :, :], axis=2).min(axis=1)
    assert d.max() < 0.05


def test_no_board_gives_none():
    assert detect_corners(np.full((200, 300), 128, np.uint8), (9, 6)) is None


def test_calibrate_recovers_a_known_camera(rng):
    K = np.array([[800.0, 0, 330.0], [0, 790.0, 235.0], [0, 0, 1]])
    dist = np.array([-0.2, 0.05, 0.0, 0.0, 0.0])
    obj = board_points(9, 6, 0.025)
    views = []
    centre = obj.mean(axis=0)
    for _ in range(8):  # 8 views: random tilts of the board about its centre, 0.5 m in front of the camera
        rvec = rng.normal(0, 0.3, 3)
        tvec = np.array([0.0, 0.0, 0.5]) + rng.normal(0, 0.02, 3) - cv2.Rodrigues(rvec)[0] @ centre
        px = cv2.projectPoints(obj, rvec, tvec, K, dist)[0].reshape(-1, 2)
        assert px.min() > 0 and px[:, 0].max() < 640 and px[:, 1].max() < 480  # the board is in the image
        views.append(px + rng.normal(0, 0.1, px.shape))
    cal = calibrate([obj] * 8, views, (640, 480), dist_model="k1k2")
    got = cal.intrinsics
    for name, true in (("fx", 800.0), ("fy", 790.0), ("ox", 330.0), ("oy", 235.0)):
        se = cal.standard_errors[name]
        assert abs(getattr(got, name) - true) < 4 * se and se < 2.0, (name, getattr(got, name), se)
    assert got.distortion[0] == pytest.approx(-0.2, abs=4 * cal.standard_errors["k1"])
    # 2 x 432 residuals of sigma 0.1 px less 54 parameters (4 + 2 + 6 per view); the RMS is OpenCV's per point
    # (x and y together), known to about 1 / sqrt(2 * 864) = 2.4 %
    assert cal.rms_px == pytest.approx(0.1 * np.sqrt(2) * np.sqrt(1 - 54 / 864), rel=0.08)
    assert cal.per_view_rms_px.shape == (8,) and cal.views == 8 and cal.points == 8 * 54


@pytest.mark.parametrize("call, message", [
    (lambda: detect_corners(np.zeros((48, 64)), (9, 6)), "gray uint8 image"),
    (lambda: board_points(1, 6, 1.0), "at least 2x2"),
    (lambda: board_points(9, 6, 0.0), "square size"),
    (lambda: calibrate([board_points(3, 3, 1.0)] * 2, [np.zeros((9, 2))] * 2, (0, 480)), "image size"),
    (lambda: calibrate([board_points(3, 3, 1.0)], [np.zeros((9, 2))], (640, 480)), "at least 2 views"),
    (lambda: parse_board("9*6"), "COLSxROWS"),
    (lambda: parse_length("-3mm"), "square size"),
])
def test_bad_arguments_say_what_they_got(call, message):
    with pytest.raises(PtzcalError, match=message):
        call()


def test_drawn_marks_scale_with_the_image():
    from ptzcal.drawing import draw_corners

    small = cv2.GaussianBlur(drawn_board(), (5, 5), 1.0)
    corners = detect_corners(small, (9, 6))
    big = cv2.resize(small, None, fx=4, fy=4, interpolation=cv2.INTER_CUBIC)  # 2320 x 1520 px

    def coloured_fraction(img):
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        return float(((hsv[..., 1] > 100) & (hsv[..., 2] > 100)).mean())

    opencv_big = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)
    cv2.drawChessboardCorners(opencv_big, (9, 6), (4 * corners + 1.5).astype(np.float32).reshape(-1, 1, 2), True)
    ours_big = draw_corners(big, (9, 6), 4 * corners + 1.5)
    ours_small = draw_corners(small, (9, 6), corners)
    # on the small image the picture is OpenCV's; on the 4x image the lines are 3 px (2320 / 800) instead of 1:
    # measured 1.9x the area OpenCV's own marks cover there, and 0.35x the small image's fraction
    assert coloured_fraction(ours_big) > 1.5 * coloured_fraction(opencv_big)
    assert coloured_fraction(ours_big) > 0.25 * coloured_fraction(ours_small)
