"""``ptzcal pan`` and ``ptzcal synth pair`` through click's CliRunner."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from tests.conftest import ROOT, data_path


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A 640x480 crop of a real photograph and its rendered view after pan 4, tilt -2 (f 800, first tilt 10)."""
    from click.testing import CliRunner

    from ptzcal.cli.main import cli

    src = data_path("sf-pair", "San_Francisco_2315.jpg")
    d = tmp_path_factory.mktemp("pair")
    out = d / "view2.png"
    res = CliRunner().invoke(cli, ["synth", "pair", str(src), "--pan", "4", "--tilt", "-2", "--focal", "800",
                                   "--first-tilt", "10", "--image-size", "640x480", "-o", str(out)])
    assert res.exit_code == 0, res.output
    return d


def test_synth_pair_writes_views_and_truth(rendered):
    import cv2

    truth = yaml.safe_load((rendered / "view2.truth.yaml").read_text())
    assert truth["pan_deg"] == 4.0 and truth["tilt_deg"] == -2.0 and truth["first_tilt_deg"] == 10.0
    assert cv2.imread(str(rendered / "view2_view1.png")).shape == (480, 640, 3)
    assert cv2.imread(str(rendered / "view2.png")).shape == (480, 640, 3)


def test_pan_json_to_file(runner, cli, rendered, tmp_path):
    out = tmp_path / "pan.json"
    res = runner.invoke(cli, ["pan", str(rendered / "view2_view1.png"), str(rendered / "view2.png"), "--focal", "800",
                              "--tilt", "10", "--format", "json", "-o", str(out)])
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    assert abs(r["pan_deg"] - 4.0) < 0.01 and abs(r["tilt_deg"] + 2.0) < 0.01
    assert r["focal_estimated"] is False and r["pure_rotation"] is True and r["inliers"] <= r["matches"]
    assert set(r["standard_errors"]) == {"pan_deg", "tilt_deg"}


def test_pan_self_calibrated_full_yaml_and_draw(runner, cli, rendered, tmp_path):
    import cv2

    png = tmp_path / "m.png"
    res = runner.invoke(cli, ["pan", str(rendered / "view2_view1.png"), str(rendered / "view2.png"), "--model", "full",
                              "--tilt", "10", "--draw", str(png)])
    assert res.exit_code == 0, res.output
    r = yaml.safe_load(res.stdout)
    assert r["focal_estimated"] is True and abs(r["focal_px"] - 800) / 800 < 0.01
    assert abs(r["pan_deg"] - 4.0) < 0.02 and abs(r["roll_deg"]) < 0.02 and "focal_px" in r["standard_errors"]
    picture = cv2.imread(str(png))
    assert picture.shape == (64 + 480, 640 + 4 + 640, 3)  # banner, then the two views with a 4 px gap
    assert (picture[:64] == 30).mean() > 0.8 and picture[64:].std() > 20  # a dark banner with text, then content


def test_pan_intrinsics_file_and_matches(runner, cli, tmp_path, rng):
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    cam = Intrinsics(fx=1000, fy=1010, ox=630, oy=470)
    x1 = rng.uniform([100, 100], [1180, 860], (80, 2))
    x2 = transfer(rotation_homography(cam.K, relative_rotation(0, 0, np.radians(-3), np.radians(1))), x1)
    m = tmp_path / "m.txt"
    np.savetxt(m, np.c_[x1, x2 + rng.normal(0, 0.2, x2.shape)], header="u1 v1 u2 v2")
    intr = tmp_path / "cam.yaml"
    intr.write_text(yaml.safe_dump({"intrinsics": cam.as_dict(), "image_width": 1280, "image_height": 960}))
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--intrinsics", str(intr)])
    assert res.exit_code == 0, res.output
    r = yaml.safe_load(res.stdout)
    assert abs(r["pan_deg"] + 3) < 0.01 and abs(r["tilt_deg"] - 1) < 0.01 and r["intrinsics"]["fy"] == 1010


def test_pan_matches_file_errors(runner, cli, tmp_path):
    m = tmp_path / "m.txt"
    m.write_text("1 2 3\n")
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--image-size", "640x480"])
    assert res.exit_code == 1 and f"{m}:1: expected 4 columns" in res.stderr
    m.write_text("1 2 3 4\n" * 10)
    res = runner.invoke(cli, ["pan", "--matches", str(m)])
    assert res.exit_code == 1 and "image_size" in res.stderr


def test_pan_usage_and_bad_images(runner, cli, tmp_path, rendered):
    res = runner.invoke(cli, ["pan", str(rendered / "view2.png")])
    assert res.exit_code == 2 and "at least two images" in res.stderr
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\x00garbage")
    out = tmp_path / "never.yaml"
    res = runner.invoke(cli, ["pan", str(bad), str(rendered / "view2.png"), "-o", str(out)])
    assert res.exit_code == 1 and f"ptzcal: error: {bad}: cannot read as an image" in res.stderr
    assert "Traceback" not in res.stderr and not out.exists()


def test_alcatraz_refused_cli(runner, cli, shared_data):
    d = shared_data("alcatraz-pair")
    res = runner.invoke(cli, ["pan", str(d / "alcatraz1.jpg"), str(d / "alcatraz2.jpg"), "--fast"])
    assert res.exit_code == 1
    assert "rotation model leaves" in res.stderr and "the camera moved, or the scene is too close" in res.stderr
    assert str(d / "alcatraz1.jpg") in res.stderr


def test_estimate_center_refuses_a_pair_and_a_single_axis(runner, cli, rendered, tmp_path):
    v1, v2 = str(rendered / "view2_view1.png"), str(rendered / "view2.png")
    out = tmp_path / "never.yaml"
    res = runner.invoke(cli, ["pan", v1, v2, "--estimate-center", "-o", str(out)])
    assert res.exit_code == 1 and "principal point cannot be estimated: a pair has only one rotation axis" in res.stderr
    assert not out.exists()
    # three views turning about the vertical axis only (pan 0, 2, 4 deg): the principal point is not determined
    import cv2

    from ptzcal.synth.pair import render_pair

    img = cv2.imread(v1)
    paths = [v1]
    for k, pan in enumerate((2.0, 4.0)):
        view, _ = render_pair(img, np.radians(pan), 0.0, 800.0, np.radians(10.0))
        paths.append(str(tmp_path / f"p{k}.png"))
        cv2.imwrite(paths[-1], view)
    res = runner.invoke(cli, ["pan", *paths, "--estimate-center", "--tilt", "10"])
    assert res.exit_code == 1 and "all rotations are about one axis" in res.stderr, res.stderr


def test_identical_and_differently_sized_images(runner, cli, rendered, tmp_path):
    import cv2

    v1 = str(rendered / "view2_view1.png")
    res = runner.invoke(cli, ["pan", v1, v1, "--focal", "800", "--format", "json"])
    assert res.exit_code == 0, res.output
    r = json.loads(res.stdout)
    assert abs(r["pan_deg"]) < 1e-9 and abs(r["tilt_deg"]) < 1e-9 and r["rms_px"] < 1e-9
    res = runner.invoke(cli, ["pan", v1, v1])  # no rotation: the focal length is not observable
    assert res.exit_code == 1 and "too small" in res.stderr and "--focal" in res.stderr
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), cv2.imread(v1)[:400, :600])
    res = runner.invoke(cli, ["pan", v1, str(small), "--focal", "800"])
    assert res.exit_code == 1 and "images must all have the same size" in res.stderr and "600x400" in res.stderr


# ---- issue 11 (pan items) and issue 12 (image size)
def _pan_match_file(tmp_path, rng, pan_deg=3.0, tilt_deg=0.0, tilt1_deg=0.0, cam=None, n=80):
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    cam = cam or Intrinsics(fx=1000, fy=1000, ox=639.5, oy=359.5)
    x1 = rng.uniform([100, 100], [1180, 620], (n, 2))
    R = relative_rotation(0, np.radians(tilt1_deg), np.radians(pan_deg), np.radians(tilt1_deg + tilt_deg))
    x2 = transfer(rotation_homography(cam.K, R), x1)
    m = tmp_path / "m.txt"
    np.savetxt(m, np.c_[x1, x2], header="u1 v1 u2 v2")
    return m


def test_pan_image_size_is_the_shared_wxh_option(runner, cli, tmp_path, rng):
    m = _pan_match_file(tmp_path, rng)
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--image-size", "1280x720", "--focal", "1000"])
    assert res.exit_code == 0, res.output
    assert abs(yaml.safe_load(res.stdout)["pan_deg"] - 3.0) < 1e-6
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--image-size", "1280", "720", "--focal", "1000"])
    assert res.exit_code == 2 and "expected WIDTHxHEIGHT" in res.stderr


def test_pan_tilt_in_device_units_through_the_model_file(runner, cli, tmp_path, rng):
    # samples/ptz_model.yaml: tilt = 45 deg/unit * device - 45 deg; device 0.6 is tilt -18 deg
    from ptzcal.io.camera_files import load_model

    model = ROOT / "samples" / "ptz_model.yaml"
    cam = load_model(model).intrinsics_at(0.0).replace(distortion_model="none", distortion=())
    m = _pan_match_file(tmp_path, rng, pan_deg=4.0, tilt_deg=2.0, tilt1_deg=-18.0, cam=cam)
    nodist = tmp_path / "cam.yaml"
    text = model.read_text().replace("coefficients: [-0.12, 0.05, 0.0, 0.0, 0.0]", "coefficients: [0, 0, 0, 0, 0]")
    nodist.write_text(text)
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--intrinsics", str(nodist), "--zoom", "0", "--units",
                              "device", "--tilt", "0.6"])
    assert res.exit_code == 0, res.output
    r = yaml.safe_load(res.stdout)
    assert abs(r["first_tilt_deg"] + 18.0) < 1e-9 and abs(r["pan_deg"] - 4.0) < 1e-6 and abs(r["tilt_deg"] - 2) < 1e-6
    # the same tilt in degrees gives the same answer; a device value outside the range is refused naming the key
    res_deg = runner.invoke(cli, ["pan", "--matches", str(m), "--intrinsics", str(nodist), "--zoom", "0", "--tilt",
                                  "-18"])
    assert yaml.safe_load(res_deg.stdout)["pan_deg"] == r["pan_deg"]
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--intrinsics", str(nodist), "--zoom", "0", "--units",
                              "device", "--tilt", "1.5"])
    assert res.exit_code == 1 and f"{nodist}: key 'ptz.tilt.range': --tilt: device tilt 1.5" in res.stderr
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--focal", "1000", "--image-size", "1280x720", "--units",
                              "device", "--tilt", "0.6"])
    assert res.exit_code == 2 and "--units device needs --intrinsics" in res.stderr


def test_pan_intrinsics_for_another_image_size_name_both(runner, cli, tmp_path, rendered):
    # 640x480 images with intrinsics for 1280x960: refused before any matching, naming the file and both sizes
    intr = tmp_path / "cam.yaml"
    intr.write_text(yaml.safe_dump({"intrinsics": {"fx": 1600.0, "fy": 1600.0, "ox": 639.5, "oy": 479.5},
                                    "image_width": 1280, "image_height": 960}))
    res = runner.invoke(cli, ["pan", str(rendered / "view2_view1.png"), str(rendered / "view2.png"), "--intrinsics",
                              str(intr)])
    assert res.exit_code == 1
    assert f"{intr}: the intrinsics are for 1280x960 images, but the images are 640x480" in res.stderr
    assert "camera moved" not in res.stderr


def test_pan_honours_the_distortion_of_the_intrinsics(runner, cli, tmp_path, rng):
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotation_fit import distorted_pixels
    from ptzcal.geometry.rotations import relative_rotation

    cam = Intrinsics(fx=1000.0, fy=1000.0, ox=639.5, oy=479.5, image_width=1280, image_height=960,
                     distortion_model="plumb_bob", distortion=(-0.265, 0.0, 0.0, 0.0, 0.0))
    ideal = rng.uniform([150, 100], [1000, 860], (200, 2))
    seen1 = distorted_pixels(cam, ideal)
    seen2 = distorted_pixels(cam, transfer(rotation_homography(cam.K, relative_rotation(0, 0, np.radians(5), 0)),
                                           ideal))
    m = tmp_path / "m.txt"
    np.savetxt(m, np.c_[seen1, seen2], fmt="%.12f")
    intr = tmp_path / "cam.yaml"
    intr.write_text(yaml.safe_dump({"intrinsics": cam.as_dict(), "image_width": 1280, "image_height": 960,
                                    "distortion": {"model": "plumb_bob", "coefficients": list(cam.distortion)}}))
    res = runner.invoke(cli, ["pan", "--matches", str(m), "--intrinsics", str(intr)])
    assert res.exit_code == 0, res.output
    r = yaml.safe_load(res.stdout)
    assert f"{r['pan_deg']:.6f}" == "5.000000" and abs(r["tilt_deg"]) < 1e-6


def test_three_real_images_the_joint_fit_stands_and_coverage_is_reported(runner, cli, shared_data, tmp_path):
    # panorama-outdoor1 with the default features: images 1 and 3 share 102 matches that no homography explains;
    # the optional 1-3 check used to throw the joint fit away ("too few inlier matches: 6 of 102")
    d = shared_data("panorama-outdoor1")
    out = tmp_path / "pan.yaml"
    res = runner.invoke(cli, ["pan", *[str(d / f"img{k}.jpg") for k in (1, 2, 3)], "--motion", "full", "-o", str(out)])
    assert res.exit_code == 0, res.output
    r = yaml.safe_load(out.read_text())
    assert 1250 < r["focal_px"] < 1350 and len(r["images"]) == 2 and "consistency_residual_deg" not in r
    assert f"{d / 'img1.jpg'} and {d / 'img3.jpg'} do not overlap enough; the joint fit stands" in res.stderr
    # the inliers of 1-2 sit on a small part of the image: reported, warned, and the errors grown accordingly
    assert r["inlier_coverage"]["cells_fraction"] < 0.25 and "the inliers cover" in res.stderr
    assert r["standard_error_factor"] > 1.5


@pytest.mark.parametrize("tilt", [[], ["--tilt", "0"]])
def test_pan_draw_with_three_images(runner, cli, tmp_path, tilt):
    """--draw with 3 images (also in the head's readings) titles image 2's angles from its row (it crashed with
    KeyError 'pan_deg': a fit of 3+ images has no top-level angles) and writes the PNG of images 1-2."""
    import cv2

    inputs = ROOT / "tests" / "regression" / "inputs"
    frames = [str(inputs / f"frame_0{k}.png") for k in range(3)]
    res = runner.invoke(cli, ["pan", *frames, "--intrinsics", str(inputs / "selfcal_model.yaml"), "--zoom", "0",
                              "--motion", "full", *tilt, "--draw", str(tmp_path / "d.png"), "-o",
                              str(tmp_path / "p.yaml")])
    assert res.exit_code == 0, res.output
    assert len(yaml.safe_load((tmp_path / "p.yaml").read_text())["images"]) == 2
    assert cv2.imread(str(tmp_path / "d.png")).shape[1] > 2 * 200 - 1


def test_pan_with_a_selfcal_model_names_the_head_errors_it_does_not_apply(runner, cli):
    """A selfcal model's head errors (0.30 and -0.20 deg, SE 0.01) without --tilt: pan does not know the first
    image's tilt reading, so it says so on stderr and in the result's warnings, with what to give."""
    inputs = ROOT / "tests" / "regression" / "inputs"
    res = runner.invoke(cli, ["pan", str(inputs / "frame_00.png"), str(inputs / "frame_01.png"), "--intrinsics",
                              str(inputs / "selfcal_model.yaml"), "--zoom", "0", "--motion", "full"])
    assert res.exit_code == 0, res.output
    wanted = ("selfcal.head_errors: tilt-axis error 0.297 deg (+-0.012) and base roll -0.203 deg (+-0.011) not "
              "applied: pan without --tilt does not know the head's readings")
    assert wanted in res.stderr
    assert "give --tilt, the head's tilt reading at the first image, to apply them" in res.stderr
    assert any(wanted in w for w in yaml.safe_load(res.stdout)["warnings"])


HEAD_MODEL = ("intrinsics: {fx: 1000, fy: 1000, ox: 639.5, oy: 479.5, skew: 0}\nimage_width: 1280\n"
              "image_height: 960\n")
HEAD_ERRORS = ("selfcal:\n  head_errors: {tilt_axis_error_deg: 0.3, tilt_axis_error_deg_se: 0.012, "
               "base_roll_deg: -0.2, base_roll_deg_se: 0.011}\n")


@pytest.mark.parametrize("motion", ["pan-tilt", "full", "pan"])
def test_pan_with_the_first_tilt_reports_the_head_readings(runner, cli, tmp_path, motion):
    """Correspondences of a head with a tilt-axis error of 0.3 deg and a base roll of -0.2 deg turning by pan 30,
    tilt 0 from 35 deg up (tests/test_pan_head.py): with --tilt 35 pan gives the head's readings within their
    standard errors; the same camera as an ideal head is 0.068 deg off in tilt."""
    import warnings

    from tests.test_pan_head import head_pair

    np.savetxt(tmp_path / "m.txt", np.hstack(head_pair(30.0, 0.0, 4)), header="u1 v1 u2 v2")
    (tmp_path / "real.yaml").write_text(HEAD_MODEL + HEAD_ERRORS)
    (tmp_path / "ideal.yaml").write_text(HEAD_MODEL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = runner.invoke(cli, ["pan", "--matches", str(tmp_path / "m.txt"), "--intrinsics",
                                  str(tmp_path / "real.yaml"), "--tilt", "35", "--motion", motion, "-o",
                                  str(tmp_path / "real.json"), "--format", "json"])
    assert res.exit_code == 0, res.output
    r = json.loads((tmp_path / "real.json").read_text())
    se = r["standard_errors"]
    assert r["model"] == motion and r["first_tilt_deg"] == 35.0 and "warnings" not in r
    assert r["head_errors_applied"] == pytest.approx({"tilt_axis_error_deg": 0.3, "base_roll_deg": -0.2}, abs=1e-12)
    assert [h["reading"] for h in r.get("held_readings", [])] == {"pan": ["tilt", "roll"], "pan-tilt": ["roll"],
                                                                   "full": []}[motion]
    assert abs(r["pan_deg"] - 30.0) < 4 * se["pan_deg"]
    if motion == "pan":
        assert r["tilt_deg"] == 0.0 and "tilt_deg" not in se
    else:
        assert abs(r["tilt_deg"]) < 4 * se["tilt_deg"] and se["tilt_deg"] > 0.006  # with the head errors' SEs
    if motion == "full":
        assert abs(r["roll_deg"]) < 4 * se["roll_deg"]
    res = runner.invoke(cli, ["pan", "--matches", str(tmp_path / "m.txt"), "--intrinsics", str(tmp_path / "ideal.yaml"),
                              "--tilt", "35", "--motion", "full"])
    assert res.exit_code == 0, res.output
    ideal = yaml.safe_load(res.stdout)
    assert abs(ideal["tilt_deg"] - 0.068) < 0.005 and "head_errors_applied" not in ideal


def test_pan_zoom_changed_with_the_first_tilt_reports_the_head_readings(runner, cli, tmp_path):
    from tests.test_pan_head import head_pair

    np.savetxt(tmp_path / "m.txt", np.hstack(head_pair(20.0, 3.0, 5)), header="u1 v1 u2 v2")
    (tmp_path / "real.yaml").write_text(HEAD_MODEL + HEAD_ERRORS)
    res = runner.invoke(cli, ["pan", "--matches", str(tmp_path / "m.txt"), "--intrinsics", str(tmp_path / "real.yaml"),
                              "--tilt", "35", "--zoom-changed", "--format", "json"])
    assert res.exit_code == 0, res.output
    r = json.loads(res.stdout)
    assert r["model"] == "pan-tilt" and "warnings" not in r and r["head_errors_applied"]["base_roll_deg"] == -0.2
    assert abs(r["pan_deg"] - 20.0) < 0.005 and abs(r["tilt_deg"] - 3.0) < 0.005  # the ideal head: 0.046 deg off
    assert abs(r["images"][1]["focal_px"] - 1000.0) < 1.0


def test_pan_device_tilt_one_rule_and_its_standard_error(runner, cli, tmp_path):
    """--units device converts --tilt through ptz.tilt (one rule for both pan paths): without --tilt it is refused
    (the old code took device 0, i.e. 35 deg here, then said it had no tilt); with it the mapping's offset SE
    (0.036 deg) widens the head's readings' SEs, and for an ideal head it is named as not included."""
    from tests.test_pan_head import head_pair

    np.savetxt(tmp_path / "m.txt", np.hstack(head_pair(30.0, 0.0, 4)), header="u1 v1 u2 v2")
    ptz = ("ptz:\n  tilt: {scale_deg_per_unit: 0.01, offset_deg: 35.0, direction: 1, range: [-1000, 1000], "
           "standard_errors: {offset_deg: 0.036, scale_deg_per_unit: 0.0}}\n")
    (tmp_path / "real.yaml").write_text(HEAD_MODEL + HEAD_ERRORS + ptz)
    (tmp_path / "ideal.yaml").write_text(HEAD_MODEL + ptz)
    base = ["pan", "--matches", str(tmp_path / "m.txt"), "--format", "json"]
    for extra in ([], ["--zoom-changed"]):
        res = runner.invoke(cli, [*base, "--intrinsics", str(tmp_path / "real.yaml"), "--units", "device", *extra])
        assert res.exit_code == 2 and "--units device gives the units of --tilt: give --tilt" in res.stderr, res.output
    deg = json.loads(runner.invoke(cli, [*base, "--intrinsics", str(tmp_path / "real.yaml"), "--tilt", "35"]).stdout)
    res = runner.invoke(cli, [*base, "--intrinsics", str(tmp_path / "real.yaml"), "--units", "device", "--tilt", "0"])
    assert res.exit_code == 0, res.output
    dev = json.loads(res.stdout)
    assert dev["first_tilt_deg"] == 35.0 and dev["pan_deg"] == deg["pan_deg"]
    # pan moves 0.30 deg per deg of first tilt here: the SE from 0.036 deg is ~0.011 deg, 9x the rest
    added = np.sqrt(dev["standard_errors"]["pan_deg"] ** 2 - deg["standard_errors"]["pan_deg"] ** 2)
    assert 0.009 < added < 0.013 and dev["standard_errors"]["pan_deg"] > 5 * deg["standard_errors"]["pan_deg"]
    res = runner.invoke(cli, [*base, "--intrinsics", str(tmp_path / "ideal.yaml"), "--units", "device", "--tilt", "0"])
    assert res.exit_code == 0, res.output
    assert "the tilt mapping's standard error (0.036 deg at --tilt, ptz.tilt.standard_errors) is not in" in res.stderr


def test_pan_with_head_errors_refuses_a_centre_the_asked_motion_cannot_estimate(runner, cli, tmp_path):
    # the head's readings come from a full-motion fit: --motion pan still cannot estimate the principal point
    (tmp_path / "real.yaml").write_text(HEAD_MODEL + HEAD_ERRORS)
    res = runner.invoke(cli, ["pan", *[str(tmp_path / f"{k}.png") for k in range(3)], "--intrinsics",
                              str(tmp_path / "real.yaml"), "--tilt", "35", "--motion", "pan", "--estimate-center"])
    assert res.exit_code == 1 and "the pan model turns about one axis" in res.stderr, res.output
