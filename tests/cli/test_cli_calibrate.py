"""``ptzcal calibrate``: OpenCV's left*.jpg chessboards and Zhang's corner files against published values."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml

from ptzcal.io.camera_files import load_model


def _zhang_args(shared_data):
    z = shared_data("zhang")
    args = ["calibrate", "--model-points", str(z / "Model.txt"), "--image-size", "640x480"]
    for i in range(1, 6):
        args += ["--corners", str(z / f"data{i}.txt")]
    return args


def test_opencv_left_chessboards(runner, cli, shared_data, tmp_path):
    folder = shared_data("opencv-left")
    images = sorted(str(p) for p in folder.glob("left*.jpg"))
    out, draw = tmp_path / "cam.yaml", tmp_path / "draw"
    draw.mkdir()
    r = runner.invoke(cli, ["calibrate", *images, "--chessboard", "9x6", "--square", "25mm", "--fix-aspect",
                            "--draw", str(draw), "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    m = load_model(out)
    i = m.intrinsics
    # reference: left_intrinsics.yml (OpenCV's sample, aspect ratio fixed): fx = fy = 535.916, (342.283, 235.571),
    # average reprojection error 0.393 px. Tolerance 1 px on f and c: the corner refinement may differ slightly.
    assert i.fx == pytest.approx(535.916, abs=1.0) and i.fy == pytest.approx(535.916, abs=1.0)
    assert i.ox == pytest.approx(342.283, abs=1.0) and i.oy == pytest.approx(235.571, abs=1.0)
    assert m.reprojection_rms_px == pytest.approx(0.393, abs=0.05)
    assert i.distortion_model == "plumb_bob" and i.distortion[0] == pytest.approx(-0.266, abs=0.01)
    # standard errors present and plausible (about 1 px on f and c for 13 views)
    assert 0.1 < m.standard_errors["fx"] < 3 and 0.1 < m.standard_errors["ox"] < 3
    cal = yaml.safe_load(out.read_text())["calibration"]
    assert cal["views"] == 13 and cal["not_found"] == [] and len(cal["per_image"]) == 13
    worst = max(cal["per_image"], key=lambda p: p["rms_px"])
    assert worst["file"].endswith("left02.jpg")  # as in the reference file (1.18 px)
    assert len(list(draw.glob("*_corners.png"))) == 13


def test_board_not_found_is_listed(runner, cli, shared_data, tmp_path):
    folder = shared_data("opencv-left")
    imgs = [str(folder / f"left0{i}.jpg") for i in (1, 3, 4)]
    blank = tmp_path / "blank.png"
    import cv2

    cv2.imwrite(str(blank), np.full((480, 640), 128, np.uint8))
    r = runner.invoke(cli, ["calibrate", *imgs, str(blank), "--chessboard", "9x6", "--square", "2.5cm",
                            "--dist-model", "k1k2", "--progress"])
    assert r.exit_code == 0, r.stderr
    data = yaml.safe_load(r.stdout)
    assert data["calibration"]["not_found"] == [str(blank)] and data["calibration"]["views"] == 3
    assert data["calibration"]["square_size_m"] == pytest.approx(0.025)


def test_zhang_corner_files_two_radial_terms(runner, cli, shared_data):
    r = runner.invoke(cli, [*_zhang_args(shared_data), "--dist-model", "k1k2"])
    assert r.exit_code == 0, r.stderr
    d = yaml.safe_load(r.stdout)
    i, se = d["intrinsics"], d["standard_errors"]
    # Zhang (MSR-TR-98-71): alpha 832.5, beta 832.53, u0 303.96, v0 206.59, k1 -0.2286, k2 0.1904, RMS 0.336 px.
    # OpenCV has zero skew (Zhang 0.2 px): within 1 px on f and c, 0.002 on k1, 0.005 on k2 -- and within 1 sigma.
    for key, ref in (("fx", 832.5), ("fy", 832.53), ("ox", 303.959), ("oy", 206.585)):
        assert i[key] == pytest.approx(ref, abs=1.0) and abs(i[key] - ref) < se[key]
    k1, k2 = d["distortion"]["coefficients"][:2]
    assert k1 == pytest.approx(-0.228601, abs=0.002) and k2 == pytest.approx(0.190353, abs=0.005)
    assert d["distortion"]["coefficients"][2:] == [0.0, 0.0, 0.0]
    assert d["reprojection_rms_px"] == pytest.approx(0.336, abs=0.01)
    assert set(se) == {"fx", "fy", "ox", "oy", "k1", "k2"}


def test_zhang_without_distortion(runner, cli, shared_data):
    r = runner.invoke(cli, [*_zhang_args(shared_data), "--dist-model", "none"])
    d = yaml.safe_load(r.stdout)
    # Zhang without distortion: 867.307, 867.194, 299.159, 218.676 (his skew 0.054): within 0.2 px
    assert [d["intrinsics"][k] for k in ("fx", "fy", "ox", "oy")] == pytest.approx(
        [867.307, 867.194, 299.159, 218.676], abs=0.2)
    assert d["distortion"] == {"model": "none", "coefficients": []}


def test_adds_zoom_step_to_model_in_place(runner, cli, shared_data, tmp_path):
    model = tmp_path / "model.yaml"
    r = runner.invoke(cli, ["model", "init", "--fx", "800", "--size", "640x480", "-o", str(model)])
    assert r.exit_code == 0, r.stderr
    r = runner.invoke(cli, [*_zhang_args(shared_data), "--dist-model", "k1k2", "--zoom", "3", "--model", str(model)])
    assert r.exit_code == 0, r.stderr
    m = load_model(model)
    assert [s.zoom for s in m.zoom_table] == [3.0]
    step = m.zoom_table[0]
    assert step.fx == pytest.approx(832.5, abs=1.0) and step.extra["reprojection_rms_px"] == pytest.approx(0.336,
                                                                                                           abs=0.01)
    assert m.intrinsics.fx == 800.0  # the reference camera is untouched
    r = runner.invoke(cli, [*_zhang_args(shared_data), "--zoom", "3", "--model", str(model)])
    assert r.exit_code == 1 and "already has a zoom step at 3" in r.stderr and str(model) in r.stderr


@pytest.mark.parametrize("args, code, message", [
    (["--chessboard", "9by6"], 1, "COLSxROWS"),
    (["--chessboard", "9x6", "--square", "25 inch"], 1, "mm, cm or m"),
    ([], 2, "--chessboard"),
])
def test_bad_options(runner, cli, shared_data, args, code, message):
    img = str(shared_data("opencv-left", "left01.jpg"))
    r = runner.invoke(cli, ["calibrate", img, img, *args])
    assert r.exit_code == code and message in r.stderr


def test_bad_corner_file_and_unreadable_image(runner, cli, shared_data, tmp_path):
    z = shared_data("zhang")
    short = tmp_path / "short.txt"
    short.write_text("\n".join((z / "data1.txt").read_text().splitlines()[:10]))
    r = runner.invoke(cli, ["calibrate", "--model-points", str(z / "Model.txt"), "--image-size", "640x480",
                            "--corners", str(short), "--corners", str(z / "data2.txt")])
    assert r.exit_code == 1 and str(short) in r.stderr and "40 corners" in r.stderr
    notimg = tmp_path / "x.jpg"
    notimg.write_text("hello")
    out = tmp_path / "never.yaml"
    r = runner.invoke(cli, ["calibrate", str(notimg), "--chessboard", "9x6", "-o", str(out)])
    assert r.exit_code == 1 and str(notimg) in r.stderr and not out.exists()
    one = tmp_path / "one"
    one.mkdir()
    shutil.copy(shared_data("opencv-left", "left01.jpg"), one / "a.jpg")
    r = runner.invoke(cli, ["calibrate", str(one / "a.jpg"), "--chessboard", "9x6"])
    assert r.exit_code == 1 and "at least 2 views" in r.stderr


def test_draw_shows_corners_errors_and_captions(runner, cli, shared_data, tmp_path):
    import cv2

    folder = shared_data("opencv-left")
    imgs = [str(folder / f"left0{i}.jpg") for i in (1, 2, 3)]
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 128, np.uint8))
    draw = tmp_path / "draw"
    draw.mkdir()
    r = runner.invoke(cli, ["calibrate", *imgs, str(blank), "--chessboard", "9x6", "--draw", str(draw),
                            "--progress", "-o", str(tmp_path / "cam.yaml")])
    assert r.exit_code == 0, r.stderr
    # --progress into a non-terminal: one line per image, found or not
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("detecting corners")]
    assert len(lines) == 4 and lines[1].endswith("left02.jpg: found") and lines[3].endswith("blank.png: not found")
    assert sorted(p.name for p in draw.iterdir()) == ["blank_corners.png", "left01_corners.png",
                                                      "left02_corners.png", "left03_corners.png"]
    drawn = cv2.imread(str(draw / "left02_corners.png"))
    src = cv2.imread(imgs[1])
    assert drawn.shape == src.shape
    # magenta reprojection-error lines (B and R high, G low) only on the found boards
    magenta = (drawn[..., 0] > 200) & (drawn[..., 2] > 200) & (drawn[..., 1] < 80)
    assert magenta.sum() > 100
    # the caption band at the top is darkened and carries text
    band, under = drawn[:20].astype(int), src[:20].astype(int)
    assert np.median(band - 0.35 * under) == pytest.approx(0, abs=1) and band.max() > 200
    empty = cv2.imread(str(draw / "blank_corners.png"))
    assert not ((empty[..., 0] > 200) & (empty[..., 2] > 200) & (empty[..., 1] < 80)).any()
    assert (empty[:20, :, 2] > 200).any()  # the red "board not found" caption


def test_corner_file_with_odd_columns_is_named(runner, cli, shared_data, tmp_path):
    z = shared_data("zhang")
    odd = tmp_path / "odd.txt"
    odd.write_text("1 2 3\n4 5 6\n")
    r = runner.invoke(cli, ["calibrate", "--model-points", str(z / "Model.txt"), "--image-size", "640x480",
                            "--corners", str(odd), "--corners", str(z / "data2.txt")])
    assert r.exit_code == 1 and r.stderr.startswith(f"ptzcal: error: {odd}: rows must hold a multiple of 2")


def test_draw_refuses_images_that_would_draw_over_each_other(runner, cli, shared_data, tmp_path):
    for k, name in ((1, "left01.jpg"), (2, "left02.jpg")):
        (tmp_path / f"cam{k}").mkdir()
        shutil.copy(shared_data("opencv-left", name), tmp_path / f"cam{k}" / "a.jpg")
    (tmp_path / "draw").mkdir()
    r = runner.invoke(cli, ["calibrate", str(tmp_path / "cam1" / "a.jpg"), str(tmp_path / "cam2" / "a.jpg"),
                            "--chessboard", "9x6", "--draw", str(tmp_path / "draw")])
    assert r.exit_code == 2 and "--draw needs distinct image names: 'a' appears 2 times" in r.stderr
    assert list((tmp_path / "draw").iterdir()) == []


# ---- rough edges of the first day (issue 11), on rendered boards (no real data needed)


def test_draw_creates_its_folder_and_a_failed_run_removes_it(runner, cli, tmp_path):
    from tests.test_chessboard import rendered_boards

    paths = rendered_boards(tmp_path, n=4)
    draw = tmp_path / "corners"
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "9x6", "--square", "25mm", "--draw", f"{draw}/",
                            "-o", str(tmp_path / "cam.yaml")])
    assert r.exit_code == 0, r.stderr
    assert sorted(p.name for p in draw.iterdir()) == [f"view{k}_corners.png" for k in range(4)]
    again = tmp_path / "again"
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "8x6", "--draw", str(again)])
    assert r.exit_code == 1 and "inner corners" in r.stderr and not again.exists()
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "9x6", "--draw", str(tmp_path / "no" / "dir")])
    assert r.exit_code == 1 and "does not exist" in r.stderr


def test_square_without_unit_and_missing_model_file(runner, cli, tmp_path):
    from tests.test_chessboard import rendered_boards

    paths = rendered_boards(tmp_path, n=2)
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "9x6", "--square", "25"])
    assert r.exit_code == 1 and "'25' has no unit; give 25mm" in r.stderr
    missing = tmp_path / "ptz.yaml"
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "9x6", "--zoom", "1", "--model", str(missing)])
    assert r.exit_code == 1 and str(missing) in r.stderr and "ptzcal model init" in r.stderr
    assert not missing.exists()
    # without --square the extrinsics are in squares, and the output says so by a null square size
    r = runner.invoke(cli, ["calibrate", *paths, "--chessboard", "9x6", "--dist-model", "k1"])
    assert r.exit_code == 0, r.stderr
    assert yaml.safe_load(r.stdout)["calibration"]["square_size_m"] is None
