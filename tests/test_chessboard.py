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


# ---- the pipeline on image files: rendered views of a drawn board with a known camera

TRUE_K = np.array([[700.0, 0, 322.0], [0, 700.0, 236.0], [0, 0, 1]])


def rendered_boards(folder, n=6, seed=5, size=(640, 480)):
    """``n`` PNG views of :func:`drawn_board` (9x6 inner corners, 25 mm squares) seen by TRUE_K without
    distortion, the board tilted up to ~25 degrees about its centre 0.45 m in front; returns the paths."""
    rng = np.random.default_rng(seed)
    board = drawn_board()
    # board pixel -> board metres: corner (i, j) at pixel 99.5 + 40 i (see the test above), 0.025 m per 40 px
    A = np.array([[0.025 / 40, 0, -99.5 * 0.025 / 40], [0, 0.025 / 40, -99.5 * 0.025 / 40], [0, 0, 1]])
    centre = np.array([4 * 0.025, 2.5 * 0.025, 0.0])
    paths = []
    for k in range(n):
        R = cv2.Rodrigues(rng.uniform(-0.45, 0.45, 3) * np.array([1, 1, 0.3]))[0]
        t = np.array([0.0, 0.0, 0.45]) + rng.normal(0, 0.01, 3) - R @ centre
        H = TRUE_K @ np.column_stack([R[:, 0], R[:, 1], t]) @ A
        img = cv2.warpPerspective(board, H, size, flags=cv2.INTER_LINEAR, borderValue=255)
        path = folder / f"view{k}.png"
        cv2.imwrite(str(path), cv2.GaussianBlur(img, (3, 3), 0.7))
        paths.append(str(path))
    return paths


def test_calibrate_images_recovers_the_rendering_camera(tmp_path):
    from ptzcal.chessboard import calibrate_images

    paths = rendered_boards(tmp_path)
    seen = []
    res = calibrate_images(paths, (9, 6), square_m=0.025, dist_model="k1k2",
                           on_image=lambda k, p, gray, corners: seen.append((k, p, corners is not None)))
    assert seen == [(k + 1, p, True) for k, p in enumerate(paths)]
    got, se = res.calibration.intrinsics, res.calibration.standard_errors
    for name, true in (("fx", 700.0), ("fy", 700.0), ("ox", 322.0), ("oy", 236.0)):
        assert abs(getattr(got, name) - true) < max(4 * se[name], 0.005 * 700), (name, getattr(got, name), se[name])
    assert res.calibration.rms_px < 0.2  # rendered corners: interpolation error only
    block = res.calibration_block()
    assert block["chessboard"] == "9x6" and block["square_size_m"] == 0.025 and block["views"] == 6
    assert [p["file"] for p in block["per_image"]] == paths and block["not_found"] == []
    drawn = list(res.drawings())
    assert [f for f, _ in drawn] == paths and drawn[0][1].shape == (480, 640, 3)
    model = res.as_model("cam", zoom=2.0)
    assert model.zoom_table[0].zoom == 2.0 and model.intrinsics.fx == got.fx and model.image_width == 640


def test_no_board_found_says_the_size_counts_inner_corners(tmp_path):
    from ptzcal.chessboard import calibrate_images
    from ptzcal.errors import DegenerateDataError

    paths = rendered_boards(tmp_path, n=2)
    with pytest.raises(DegenerateDataError, match=r"found in 0 of 2 images.*inner corners.*11x8 squares is 10x7"):
        calibrate_images(paths, (10, 7))  # the board has 10 x 7 squares, 9 x 6 inner corners


def test_a_square_size_needs_its_unit():
    assert parse_length("25mm") == pytest.approx(0.025) and parse_length("0.025 m") == pytest.approx(0.025)
    with pytest.raises(PtzcalError, match=r"'25' has no unit; give 25mm, 25cm or 25m"):
        parse_length("25")
