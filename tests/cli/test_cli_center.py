"""``ptzcal center``: exit codes, messages, output files re-read and checked against the geometry."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml

from ptzcal.geometry.aim import predict
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.kinematics import axis_move_time
from tests.conftest import ROOT

F, OX, OY, W, H = 1000.0, 640.0, 360.0, 1281, 721
CAM = Intrinsics(fx=F, fy=F, ox=OX, oy=OY, image_width=W, image_height=H)

MODEL = """ptzcal_model: 1
camera_name: test-ptz
image_width: 1280
image_height: 720
ptz:
  pan: {scale_deg_per_unit: 170.0, offset_deg: 0.0, direction: 1, range: [-1.0, 1.0]}
  tilt: {scale_deg_per_unit: 45.0, offset_deg: -45.0, direction: 1, range: [-1.0, 1.0]}
  zoom:
  - {zoom: 0.0, fx: 1400.0, fy: 1400.0, ox: 639.5, oy: 359.5, skew: 0.0}
  - {zoom: 1.0, fx: 4200.0, fy: 4200.0, ox: 641.5, oy: 358.5, skew: 0.0}
"""


def write_camera(folder, image_size=True, fx=F):
    text = f"intrinsics: {{fx: {fx}, fy: {F}, ox: {OX}, oy: {OY}, skew: 0.0}}\n"
    if image_size:
        text += f"image_width: {W}\nimage_height: {H}\n"
    path = folder / "camera.yaml"
    path.write_text(text)
    return str(path)


def write_model(folder):
    path = folder / "model.yaml"
    path.write_text(MODEL)
    return str(path)


def run(runner, cli, args, **kw):
    return runner.invoke(cli, ["center", *args], catch_exceptions=False, **kw)


def test_single_pixel_yaml_to_file(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    out = tmp_path / "aim.yaml"
    res = run(runner, cli, ["740", "260", "--intrinsics", cam, "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    d = yaml.safe_load(out.read_text())
    assert list(d) == ["u", "v", "pan_deg", "tilt_deg", "delta_pan_deg", "delta_tilt_deg"]
    # truth: the ray (0.1, -0.1, 1) has azimuth atan(0.1) and elevation atan(0.1 / hypot(0.1, 1))
    assert d["pan_deg"] == pytest.approx(np.degrees(np.arctan(0.1)), abs=1e-9)
    assert d["tilt_deg"] == pytest.approx(np.degrees(np.arctan2(0.1, np.hypot(0.1, 1))), abs=1e-9)
    assert d["delta_pan_deg"] == pytest.approx(d["pan_deg"], abs=1e-9)


def test_sign_right_and_up(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    right = yaml.safe_load(run(runner, cli, ["900", "360", "--intrinsics", cam]).stdout)
    up = yaml.safe_load(run(runner, cli, ["640", "100", "--intrinsics", cam]).stdout)
    assert right["delta_pan_deg"] > 0 and right["delta_tilt_deg"] == 0.0
    assert up["delta_tilt_deg"] > 0 and up["delta_pan_deg"] == 0.0


def test_pixels_table_csv_lands_on_principal_point(runner, cli, tmp_path, rng):
    cam = write_camera(tmp_path)
    px = rng.uniform([0, 0], [W - 1, H - 1], (25, 2))
    table = tmp_path / "pixels.txt"
    table.write_text("u v\n" + "\n".join(f"{u} {v}" for u, v in px) + "\n")
    res = run(runner, cli, ["--pixels", str(table), "--intrinsics", cam, "--pan", "30", "--tilt", "-20",
                            "--format", "csv"])
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(res.stdout.splitlines()))
    assert len(rows) == 25
    got = np.array([[float(r["u"]), float(r["v"]), float(r["pan_deg"]), float(r["tilt_deg"])] for r in rows])
    np.testing.assert_allclose(got[:, :2], px, rtol=1e-12)
    # CSV keeps full precision: every target pose brings its pixel to the principal point within 1e-6 px
    p = predict(CAM, px, (np.radians(30), np.radians(-20)), (np.radians(got[:, 2]), np.radians(got[:, 3])))
    np.testing.assert_allclose(p.pixels, np.tile([OX, OY], (25, 1)), rtol=0, atol=1e-6)


def test_pixels_from_stdin_json(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["--pixels", "-", "--intrinsics", cam, "--format", "json"],
              input="640 360\n1640 360\n")
    assert res.exit_code == 0, res.stderr
    rows = json.loads(res.stdout)
    assert [round(r["pan_deg"], 9) for r in rows] == [0.0, 45.0]


def test_negative_pixel_coordinates_are_values(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["-360", "360", "--intrinsics", cam])
    assert res.exit_code == 0, res.stderr
    assert yaml.safe_load(res.stdout)["pan_deg"] == pytest.approx(-45.0, abs=1e-9)


def test_wrap_around_180(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    u = OX + F * np.tan(np.radians(10))
    d = yaml.safe_load(run(runner, cli, [str(u), "360", "--intrinsics", cam, "--pan", "175"]).stdout)
    assert d["pan_deg"] == pytest.approx(-175.0, abs=1e-9)
    assert d["delta_pan_deg"] == pytest.approx(10.0, abs=1e-9)


def test_slew_time_per_axis(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["1640", "0", "--intrinsics", cam, "--max-rate", "100,20", "--max-accel", "50"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["pan_time_s"] == pytest.approx(float(axis_move_time(d["delta_pan_deg"], 100, 50)), rel=1e-12)
    assert d["tilt_time_s"] == pytest.approx(float(axis_move_time(d["delta_tilt_deg"], 20, 50)), rel=1e-12)
    assert d["slew_time_s"] == max(d["pan_time_s"], d["tilt_time_s"])
    # 45 deg of pan at v = 100, a = 50: bang-bang, 2 sqrt(45 / 50)
    assert d["pan_time_s"] == pytest.approx(2 * np.sqrt(0.9), rel=1e-9)


def test_trajectory_csv(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    traj = tmp_path / "move.csv"
    res = run(runner, cli, ["1000", "100", "--intrinsics", cam, "--pan", "170", "--tilt", "10",
                            "--max-rate", "60,30", "--max-accel", "120,60", "--trajectory", str(traj),
                            "--dt", "0.01"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["trajectory"] == str(traj)
    with open(traj) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t", "pan_deg", "tilt_deg", "pan_rate", "tilt_rate", "u", "v", "input_pan",
                             "input_tilt"]
    a = np.array([[float(x) for x in r.values()] for r in rows])
    assert len(a) == d["trajectory_steps"] + 1
    np.testing.assert_allclose(np.diff(a[:, 0]), 0.01, atol=1e-9)
    # starts at the current pose with the pixel where it was; ends on target, at rest, pixel at the centre
    np.testing.assert_allclose(a[0, 1:7], [170, 10, 0, 0, 1000, 100], atol=1e-6)
    np.testing.assert_allclose(a[-1, [1, 2]], [d["pan_deg"], d["tilt_deg"]], atol=1e-6)
    np.testing.assert_allclose(a[-1, [3, 4]], 0, atol=1e-6)
    np.testing.assert_allclose(a[-1, [5, 6]], [OX, OY], atol=1e-4)
    # limits hold, and the duration is the closed-form slew time within 2 steps
    assert np.all(np.abs(a[:, 3]) <= 60 + 1e-6) and np.all(np.abs(a[:, 4]) <= 30 + 1e-6)
    assert np.all(np.abs(a[:, 7:]) <= 1 + 1e-9)
    assert d["slew_time_s"] <= a[-1, 0] <= d["slew_time_s"] + 0.02 + 1e-9
    # the pan crosses 180 the short way (pan reported wrapped to (-180, 180])
    assert a[:, 1].max() <= 180 and a[-1, 1] < 0 and np.all(a[:, 3] >= -1e-9)


def test_tilt_range_unreachable_exit_1_and_clamp(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    out = tmp_path / "o.yaml"
    res = run(runner, cli, ["640", "0", "--intrinsics", cam, "--tilt-range", "-30", "10", "-o", str(out)])
    assert res.exit_code == 1
    assert "outside the head's range (tilt [-30, 10] deg)" in res.stderr
    assert "tilt 19.799" in res.stderr
    d = yaml.safe_load(out.read_text())  # the answer says why
    assert d["reachable"] is False and d["clamped"] is False
    res = run(runner, cli, ["640", "0", "--intrinsics", cam, "--tilt-range", "-30", "10", "--clamp"])
    assert res.exit_code == 0
    assert "warning" in res.stderr and "clamped" in res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["reachable"] is False and d["clamped"] is True and d["tilt_deg"] == pytest.approx(10.0)


def test_pixels_table_reports_unreachable_rows(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    table = tmp_path / "px.txt"
    table.write_text("640 360\n640 0\n640 720\n")
    res = run(runner, cli, ["--pixels", str(table), "--intrinsics", cam, "--tilt-range", "-10", "10"])
    assert res.exit_code == 1
    assert f"{table}: 2 of 3 targets (first: row 2)" in res.stderr
    assert [r["reachable"] for r in yaml.safe_load(res.stdout)] == [True, False, False]


def test_pan_range_goes_the_long_way(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    u = OX + F * np.tan(np.radians(40))
    d = yaml.safe_load(run(runner, cli, [str(u), "360", "--intrinsics", cam, "--pan", "160",
                                         "--pan-range", "-170", "170"]).stdout)
    assert d["delta_pan_deg"] == pytest.approx(-320.0, abs=1e-9) and d["reachable"] is True


def test_model_file_zoom_and_device_units(runner, cli, tmp_path):
    model = write_model(tmp_path)
    # at zoom 1 the focal length is 4200 px: the ray of a pixel 420 px right of ox is (0.1, 0, 1); at
    # tilt -10 its base direction is (0.1, sin 10, cos 10), azimuth atan2(0.1, cos 10)
    res = run(runner, cli, [str(641.5 + 420), "358.5", "--intrinsics", model, "--zoom", "1", "--tilt", "-10"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["delta_pan_deg"] == pytest.approx(np.degrees(np.arctan2(0.1, np.cos(np.radians(10)))), abs=1e-9)
    assert d["reachable"] is True  # the model's ranges apply: pan -170..170, tilt -90..0
    # device units: tilt = -45 + 45 x, pan = 170 x; current pose (0.1, 0.5) = (17, -22.5) deg
    res = run(runner, cli, [str(641.5 + 420), "358.5", "--intrinsics", model, "--zoom", "1", "--units", "device",
                            "--pan", "0.1", "--tilt", "0.5"])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["pan_device"] == pytest.approx(d["pan_deg"] / 170.0, rel=1e-12)
    assert d["tilt_device"] == pytest.approx((d["tilt_deg"] + 45.0) / 45.0, rel=1e-12)
    assert d["delta_pan_device"] == pytest.approx(d["delta_pan_deg"] / 170.0, rel=1e-12)
    assert d["pan_deg"] - d["delta_pan_deg"] == pytest.approx(17.0, abs=1e-9)
    # zoom outside the table: refused, file named
    res = run(runner, cli, ["700", "300", "--intrinsics", model, "--zoom", "2"])
    assert res.exit_code == 1 and "model.yaml" in res.stderr and "outside the zoom table" in res.stderr


def test_units_device_needs_a_model(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    res = run(runner, cli, ["700", "300", "--intrinsics", cam, "--units", "device"])
    assert res.exit_code == 1
    assert "camera.yaml: --units device needs the pan and tilt unit mappings" in res.stderr


@pytest.mark.parametrize("case, message", [
    ("nan_arg", "pixels contain a non-finite value (nan)"),
    ("nan_file", "px.txt: pixels contain a non-finite value (nan) at row 1"),
    ("missing", "nope.yaml: file not found"),
    ("broken", "broken.yaml:2: cannot parse YAML"),
    ("zero_focal", "must be non-zero"),
])
def test_bad_input_exit_1_with_message(runner, cli, tmp_path, case, message):
    cam = write_camera(tmp_path)
    out = tmp_path / "out.yaml"
    args = ["640", "360", "--intrinsics", cam]
    if case == "nan_arg":
        args[0] = "nan"
    elif case == "nan_file":
        (tmp_path / "px.txt").write_text("1 2\nnan 3\n")
        args = ["--pixels", str(tmp_path / "px.txt"), "--intrinsics", cam]
    elif case == "missing":
        args[3] = str(tmp_path / "nope.yaml")
    elif case == "broken":
        (tmp_path / "broken.yaml").write_text("intrinsics: {fx: [1000\n")
        args[3] = str(tmp_path / "broken.yaml")
    elif case == "zero_focal":
        args[3] = write_camera(tmp_path, fx=0.0)
    res = run(runner, cli, [*args, "-o", str(out)])
    assert res.exit_code == 1
    assert res.stderr.startswith("ptzcal: error: ") and message in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()  # nothing written on failure


def test_usage_errors_exit_2(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    assert run(runner, cli, ["640", "360"]).exit_code == 2  # no --intrinsics
    assert run(runner, cli, ["--intrinsics", cam]).exit_code == 2  # no pixel
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--max-rate", "100"])
    assert res.exit_code == 2 and "go together" in res.stderr
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--max-rate", "100,0", "--max-accel", "1"])
    assert res.exit_code == 2 and "positive" in res.stderr
    res = run(runner, cli, ["640", "360", "--intrinsics", cam, "--trajectory", str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and not (tmp_path / "t.csv").exists()


def test_no_trajectory_to_an_unreachable_pose(runner, cli, tmp_path):
    cam = write_camera(tmp_path)
    traj = tmp_path / "move.csv"
    args = ["640", "0", "--intrinsics", cam, "--tilt-range", "-30", "10", "--max-rate", "100", "--max-accel", "100",
            "--trajectory", str(traj)]
    res = run(runner, cli, args)
    assert res.exit_code == 1 and not traj.exists()
    res = run(runner, cli, [*args, "--clamp"])
    assert res.exit_code == 0 and traj.exists()
    last = traj.read_text().strip().splitlines()[-1].split(",")
    assert float(last[2]) == pytest.approx(10.0, abs=1e-9)  # ends at the tilt limit


def test_units_device_outside_the_device_range_is_refused(runner, cli):
    # samples/ptz_model.yaml: tilt device range -1..1 (-90..0 deg); -20 device would be -945 deg
    res = run(runner, cli, ["700", "300", "--intrinsics", str(ROOT / "samples" / "ptz_model.yaml"), "--tilt", "-20",
                            "--units", "device"])
    assert res.exit_code == 1 and not res.stdout
    assert ("ptz_model.yaml: key 'ptz.tilt.range': --tilt: device tilt -20 is outside the head's device range "
            "-1..1") in res.stderr


# --- absurd angles (issue 12) --------------------------------------------------------------------------------------

@pytest.mark.parametrize("tilt", ["1e6", "90.5", "-91"])
def test_tilt_beyond_the_physical_range_is_refused(runner, cli, tmp_path, tilt):
    # --tilt 1e6 answered a delta of -1000055 deg
    cam = write_camera(tmp_path)
    out = tmp_path / "out.yaml"
    res = run(runner, cli, ["700", "300", "--intrinsics", cam, "--tilt", tilt, "-o", str(out)])
    assert res.exit_code == 1 and not out.exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--tilt" in lines[0] and "beyond the physical range of a tilt, -90..90 deg" in lines[0]
    assert run(runner, cli, ["700", "300", "--intrinsics", cam, "--tilt", "90"]).exit_code == 0  # straight up is fine


def test_huge_pans_are_reduced_exactly(runner, cli, tmp_path):
    # 10^17 = 280 (mod 360) exactly: --pan 1e17 is --pan -80 (it was 5.7 deg off after the modulo in radians)
    cam = write_camera(tmp_path)
    big = yaml.safe_load(run(runner, cli, ["900", "300", "--intrinsics", cam, "--pan", "1e17"]).stdout)
    ref = yaml.safe_load(run(runner, cli, ["900", "300", "--intrinsics", cam, "--pan", "-80"]).stdout)
    assert big == ref
    big = yaml.safe_load(run(runner, cli, ["900", "300", "--intrinsics", cam, "--pan", "-1.2345e300"]).stdout)
    ref = yaml.safe_load(run(runner, cli, ["900", "300", "--intrinsics", cam, "--pan",
                                           repr(__import__("math").remainder(-1.2345e300, 360.0))]).stdout)
    assert big == ref


def test_the_current_pan_is_read_inside_the_heads_travel(runner, cli, tmp_path):
    # the pan is reduced to (-180, 180] exactly, then read as the angle inside the head's travel: on a 0..340 deg
    # head (device 0..2 at 170 deg per unit) device 1.9 is 323 deg, the target 10 deg right is device 1.9588...,
    # not -37 + 10 = -27 deg (device -0.159, which the head refuses)
    model = tmp_path / "model.yaml"
    model.write_text(MODEL.replace("range: [-1.0, 1.0]}\n  tilt", "range: [0.0, 2.0]}\n  tilt"))
    u = 639.5 + 1400.0 * np.tan(np.radians(10))  # 10 deg right at zoom 0, level
    res = run(runner, cli, [str(u), "359.5", "--intrinsics", str(model), "--zoom", "0", "--pan", "1.9", "--tilt",
                            "1", "--units", "device"])
    d = yaml.safe_load(res.stdout)
    assert res.exit_code == 0 and d["delta_pan_deg"] == pytest.approx(10.0, abs=1e-9) and d["reachable"] is True
    assert d["pan_device"] == pytest.approx((1.9 * 170 + 10) / 170, rel=1e-12)
    # in degrees the same: --pan 323 (or 323 + 3600) on the 0..340 head goes 10 deg right, not the long way
    for pan in ("323", "3923"):
        d = yaml.safe_load(run(runner, cli, [str(u), "359.5", "--intrinsics", str(model), "--zoom", "0", "--pan", pan,
                                             "--tilt", "0"]).stdout)
        assert d["delta_pan_deg"] == pytest.approx(10.0, abs=1e-9) and d["reachable"] is True


# --- continuous-pan heads (issue 11 item 4) ------------------------------------------------------------------------

CONTINUOUS = """ptzcal_model: 1
image_width: 1281
image_height: 721
intrinsics: {fx: 1000.0, fy: 1000.0, ox: 640.0, oy: 360.0, skew: 0.0}
ptz:
  pan: {scale_deg_per_unit: 0.01, offset_deg: 0.0, direction: 1, range: [0, 35999], continuous: true}
  tilt: {scale_deg_per_unit: 0.01, offset_deg: 0.0, direction: 1, range: [-9000, 9000]}
"""


def write_continuous(folder, text=CONTINUOUS):
    path = folder / "endless.yaml"
    path.write_text(text)
    return str(path)


U_3142 = OX + F * np.tan(np.radians(31.42))  # a target 31.42 deg to the right (at level)


@pytest.mark.parametrize("units, pan", [("device", "35900"), ("deg", "359"), ("deg", "-1")])
def test_continuous_head_takes_the_short_way_across_zero(runner, cli, tmp_path, units, pan):
    # from 359 deg, 31.42 deg to the right: +31.42 (it went -328.58 the long way round the range 0..35999)
    model = write_continuous(tmp_path)
    res = run(runner, cli, [str(U_3142), str(OY), "--intrinsics", model, "--pan", pan, "--units", units])
    assert res.exit_code == 0, res.stderr
    d = yaml.safe_load(res.stdout)
    assert d["delta_pan_deg"] == pytest.approx(31.42, abs=1e-9) and d["pan_deg"] == pytest.approx(30.42, abs=1e-9)
    assert d["reachable"] is True  # no pan travel to stop it
    if units == "device":
        assert d["delta_pan_device"] == pytest.approx(3142.0, abs=1e-6)
        assert d["pan_device"] == pytest.approx(3042.0, abs=1e-6)  # wrapped into one turn


def test_continuous_head_device_values_wrap_into_one_turn(runner, cli, tmp_path):
    # without a range the device values wrap into [0, 36000) (pan_device came out as -3106.9)
    model = write_continuous(tmp_path, CONTINUOUS.replace("range: [0, 35999], ", ""))
    res = run(runner, cli, [str(OX - F * np.tan(np.radians(40))), str(OY), "--intrinsics", model, "--pan", "10",
                            "--units", "device"])
    d = yaml.safe_load(res.stdout)
    assert res.exit_code == 0 and d["delta_pan_deg"] == pytest.approx(-40.0, abs=1e-9)
    assert d["pan_device"] == pytest.approx(36000 - 3990.0, abs=1e-6) and d["delta_pan_device"] == pytest.approx(-4000)


def test_continuous_head_trajectory_goes_the_short_way(runner, cli, tmp_path):
    model = write_continuous(tmp_path)
    traj = tmp_path / "move.csv"
    res = run(runner, cli, [str(U_3142), str(OY), "--intrinsics", model, "--pan", "35900", "--units", "device",
                            "--max-rate", "100", "--max-accel", "100", "--trajectory", str(traj)])
    assert res.exit_code == 0, res.stderr
    a = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert np.all(a[:, 3] >= -1e-9)  # pan rate never negative: +31.42 through 0, not -328.58
    assert a[-1, 1] == pytest.approx(30.42, abs=1e-7)
    assert yaml.safe_load(res.stdout)["slew_time_s"] == pytest.approx(2 * np.sqrt(31.42 / 100), rel=1e-9)


def test_continuous_head_with_a_pan_range_is_a_contradiction(runner, cli, tmp_path):
    model = write_continuous(tmp_path)
    res = run(runner, cli, ["700", "300", "--intrinsics", model, "--pan-range", "-170", "170"])
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "endless.yaml: key 'ptz.pan.continuous'" in lines[0] and "pan range" in lines[0]


def test_predict_on_a_continuous_head(runner, cli, tmp_path):
    model = write_continuous(tmp_path)
    dev = runner.invoke(cli, ["predict", str(U_3142), str(OY), "--intrinsics", model, "--units", "device",
                              "--from", "35900", "0", "--to", "3042", "0"])
    assert dev.exit_code == 0, dev.stderr
    d = yaml.safe_load(dev.stdout)
    assert (d["u_to"], d["v_to"]) == (pytest.approx(OX, abs=1e-6), pytest.approx(OY, abs=1e-6))
