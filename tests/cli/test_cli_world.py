"""CLI of the world commands: register, locate, footprint, center --world (exit codes, outputs reread)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.world import Mount, aim_at_world, border_pixels, project
from ptzcal.io.camera_files import load_model

CAM = Intrinsics(fx=1500.0, fy=1500.0, ox=959.5, oy=539.5, image_width=1920, image_height=1080)
TRUTH = Mount.from_angles([12.0, -7.0, 9.5], np.radians(35.0), np.radians(1.5), np.radians(-0.8))
CAMERA_YAML = "intrinsics: {fx: 1500, fy: 1500, ox: 959.5, oy: 539.5, skew: 0}\nimage_width: 1920\nimage_height: 1080\n"


def observations(rng, noise=0.0):
    X = np.column_stack([rng.uniform(-40, 60, 12), rng.uniform(-30, 70, 12), rng.uniform(0, 3, 12)])
    pan0, tilt0 = aim_at_world(TRUTH, X[:8])
    pan, tilt, Xr = np.repeat(pan0, 12), np.repeat(tilt0, 12), np.tile(X, (8, 1))
    p = project(CAM, TRUTH, pan, tilt, Xr)
    k = p.in_view
    uv = p.pixels[k] + rng.normal(0, noise, (k.sum(), 2)) if noise else p.pixels[k]
    return np.column_stack([np.degrees(pan[k]), np.degrees(tilt[k]), uv, Xr[k]])


@pytest.fixture
def mounted(runner, cli, tmp_path, rng):
    """A registered camera file (noise-free observations) in tmp_path."""
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML)
    np.savetxt(tmp_path / "obs.txt", observations(rng), fmt="%.10f")
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "camera.yaml"),
                            "-o", str(tmp_path / "mounted.yaml"), "--origin", "48.1", "11.5", "520"])
    assert r.exit_code == 0, r.output
    return tmp_path / "mounted.yaml"


def test_register_writes_the_camera_file_with_its_mount(mounted, tmp_path):
    m = load_model(mounted)
    assert np.abs(m.mount.position - TRUTH.position).max() < 1e-3
    assert np.allclose(m.mount.world_from_base, TRUTH.world_from_base, atol=1e-6)
    assert m.intrinsics.fx == 1500 and m.mount.origin == (48.1, 11.5, 520.0)
    data = yaml.safe_load(mounted.read_text())
    assert set(data["mount"]) >= {"position", "orientation", "standard_errors", "rms_px", "covariance"}


def test_register_reports_outliers_and_residuals(runner, cli, tmp_path, rng):
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML)
    obs = observations(rng, noise=0.3)
    obs[[2, 9], 2] += 60.0
    np.savetxt(tmp_path / "obs.txt", obs, fmt="%.10f")
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "camera.yaml"),
                            "-o", str(tmp_path / "m.yaml"), "--residuals", str(tmp_path / "res.csv")])
    assert r.exit_code == 0, r.output
    rep = yaml.safe_load(r.stdout)
    assert rep["outlier_rows"] == [3, 10] and rep["inliers"] == len(obs) - 2
    assert rep["rms_px"] < 1.0 and all(v > 0 for v in rep["standard_errors"].values())
    res = np.loadtxt(tmp_path / "res.csv", delimiter=",", skiprows=1)
    assert res.shape == (len(obs), 5) and res[[2, 9], 4].tolist() == [0, 0] and res[2, 3] > 50


def test_register_from_one_camera_matrix(runner, cli, tmp_path):
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML)
    pan, tilt = np.radians(20.0), np.radians(-12.0)
    from ptzcal.geometry.world import world_from_camera

    R = world_from_camera(TRUTH, pan, tilt).T
    P = CAM.K @ np.hstack([R, -R @ TRUTH.position[:, None]])
    centroid = TRUTH.position + R.T @ [0, 0, 20.0]
    (tmp_path / "est.yaml").write_text(yaml.safe_dump({"camera_matrix": P.tolist(),
                                                       "points_centroid": centroid.tolist()}))
    r = runner.invoke(cli, ["register", "--camera-matrix", str(tmp_path / "est.yaml"), "--pan", "20", "--tilt", "-12",
                            "--intrinsics", str(tmp_path / "camera.yaml"), "-o", str(tmp_path / "m.yaml")])
    assert r.exit_code == 0, r.output
    assert "no standard errors" in r.stderr
    m = load_model(tmp_path / "m.yaml").mount
    assert np.allclose(m.position, TRUTH.position, atol=1e-6)
    assert np.allclose(m.world_from_base, TRUTH.world_from_base, atol=1e-9)


def test_register_usage_errors(runner, cli, tmp_path):
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML)
    r = runner.invoke(cli, ["register", "--intrinsics", str(tmp_path / "camera.yaml"), "-o", str(tmp_path / "m.yaml")])
    assert r.exit_code == 2 and "OBSERVATIONS or --camera-matrix" in r.stderr
    (tmp_path / "obs.txt").write_text("1 2 3 4 5 6\n")
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "camera.yaml"),
                            "-o", str(tmp_path / "m.yaml")])
    assert r.exit_code == 1 and "obs.txt" in r.stderr and not (tmp_path / "m.yaml").exists()


def test_locate_returns_the_world_point(runner, cli, mounted):
    m = load_model(mounted)
    X = np.array([[30.0, 40.0, 0.0]])
    pan, tilt = np.radians(10.0), np.radians(-15.0)
    uv = project(CAM, m.mount, pan, tilt, X).pixels[0]
    r = runner.invoke(cli, ["locate", repr(float(uv[0])), repr(float(uv[1])), "--intrinsics", str(mounted),
                            "--pan", "10", "--tilt", "-15"])
    assert r.exit_code == 0, r.output
    out = yaml.safe_load(r.stdout)
    assert np.allclose(out["world"], X[0], atol=1e-6)
    assert np.isclose(out["range_m"], np.linalg.norm(X[0] - m.mount.position))
    assert out["uncertainty"]["semi_major_m"] >= out["uncertainty"]["semi_minor_m"] > 0


def test_locate_a_table_and_the_horizon(runner, cli, mounted, tmp_path):
    (tmp_path / "px.txt").write_text("960 1000\n100 900\n")
    r = runner.invoke(cli, ["locate", "--pixels", str(tmp_path / "px.txt"), "--intrinsics", str(mounted), "--pan", "0",
                            "--tilt", "-20", "--format", "csv", "-o", str(tmp_path / "out.csv")])
    assert r.exit_code == 0, r.output
    rows = (tmp_path / "out.csv").read_text().splitlines()
    assert rows[0].startswith("u,v,world_x_m") and len(rows) == 3
    r = runner.invoke(cli, ["locate", "960", "100", "--intrinsics", str(mounted), "--pan", "0", "--tilt", "0"])
    assert r.exit_code == 1 and "above the horizon" in r.stderr and "elevation" in r.stderr


def test_locate_needs_a_mount(runner, cli, tmp_path):
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML)
    r = runner.invoke(cli, ["locate", "1", "2", "--intrinsics", str(tmp_path / "camera.yaml"), "--pan", "0", "--tilt",
                            "0"])
    assert r.exit_code == 1 and "ptzcal register" in r.stderr


def test_malformed_mount_is_refused(runner, cli, tmp_path):
    (tmp_path / "m.yaml").write_text(CAMERA_YAML + "mount: {position: [1, 2], orientation: {heading_deg: 0}}\n")
    r = runner.invoke(cli, ["locate", "1", "2", "--intrinsics", str(tmp_path / "m.yaml"), "--pan", "0", "--tilt", "0"])
    assert r.exit_code == 1 and "m.yaml" in r.stderr and "mount.position" in r.stderr


def test_footprint_geojson_in_metres_and_lonlat(runner, cli, mounted, tmp_path):
    m = load_model(mounted)
    (tmp_path / "t.txt").write_text("30 40 0\n-100 -100 0\n")
    args = ["footprint", "--intrinsics", str(mounted), "--pan", "5", "--tilt", "-25", "--targets",
            str(tmp_path / "t.txt"), "--plot", str(tmp_path / "fp.png")]
    r = runner.invoke(cli, [*args, "--world-frame", "-o", str(tmp_path / "fp.json")])
    assert r.exit_code == 0, r.output
    gj = json.loads((tmp_path / "fp.json").read_text())
    ring = np.array(gj["features"][0]["geometry"]["coordinates"][0])
    assert np.allclose(ring[0], ring[-1]) and gj["features"][0]["properties"]["clipped"] is False
    V = np.column_stack([ring[:-1], np.zeros(len(ring) - 1)])
    uv = project(CAM, m.mount, np.radians(5), np.radians(-25), V).pixels
    w, h = CAM.image_size
    edge = np.min(np.abs(np.column_stack([uv[:, 0] + 0.5, uv[:, 0] - w + 0.5, uv[:, 1] + 0.5, uv[:, 1] - h + 0.5])), 1)
    assert edge.max() < 1e-6
    targets = [f["properties"] for f in gj["features"] if f["properties"].get("role") == "target"]
    assert [t["in_view"] for t in targets] == [True, False]
    import cv2

    img = cv2.imread(str(tmp_path / "fp.png"))
    assert img is not None and img.shape == (800, 800, 3)
    pytest.importorskip("pyproj")
    r = runner.invoke(cli, args)
    assert r.exit_code == 0, r.output
    lonlat = np.array(json.loads(r.stdout)["features"][0]["geometry"]["coordinates"][0])
    assert np.all(np.abs(lonlat[:, 0] - 11.5) < 0.01) and np.all(np.abs(lonlat[:, 1] - 48.1) < 0.01)


def test_center_world_lands_on_the_principal_point(runner, cli, mounted):
    m = load_model(mounted)
    r = runner.invoke(cli, ["center", "--world", "30", "40", "0", "--intrinsics", str(mounted), "--pan", "3",
                            "--tilt", "-2", "--max-rate", "100", "--max-accel", "100"])
    assert r.exit_code == 0, r.output
    out = yaml.safe_load(r.stdout)
    uv = project(CAM, m.mount, np.radians(out["pan_deg"]), np.radians(out["tilt_deg"]), [[30, 40, 0]]).pixels
    assert np.abs(uv - [CAM.ox, CAM.oy]).max() < 1e-9
    assert np.isclose(out["delta_pan_deg"], out["pan_deg"] - 3) and out["slew_time_s"] > 0
    assert np.isclose(out["range_m"], np.linalg.norm([30, 40, 0] - m.mount.position))


def test_center_world_field_width_picks_the_zoom(runner, cli, mounted, tmp_path):
    data = yaml.safe_load(mounted.read_text())
    data.pop("intrinsics")
    data["ptz"] = {"zoom": [{"zoom": 0, "fx": 1500, "fy": 1500, "ox": 959.5, "oy": 539.5},
                            {"zoom": 1, "fx": 15000, "fy": 15000, "ox": 959.5, "oy": 539.5}]}
    (tmp_path / "zoomed.yaml").write_text(yaml.safe_dump(data))
    r = runner.invoke(cli, ["center", "--world", "30", "40", "0", "--intrinsics", str(tmp_path / "zoomed.yaml"),
                            "--field-width", "10"])
    assert r.exit_code == 0, r.output
    out = yaml.safe_load(r.stdout)
    fx = load_model(tmp_path / "zoomed.yaml").intrinsics_at(out["zoom"]).fx
    assert np.isclose(out["range_m"] * 1920 / fx, 10.0, rtol=1e-4) and np.isclose(out["field_width_m"], 10, rtol=1e-4)
    r = runner.invoke(cli, ["center", "--world", "30", "40", "0", "--intrinsics", str(tmp_path / "zoomed.yaml"),
                            "--field-width", "1000"])
    assert r.exit_code == 0 and "beyond the zoom table" in r.stderr
    r = runner.invoke(cli, ["center", "10", "10", "--world", "30", "40", "0", "--intrinsics", str(mounted)])
    assert r.exit_code == 2


def test_border_pixels_helper_is_on_the_border():
    uv = border_pixels(np.linspace(0, 4, 9), (10, 5))
    assert np.all(np.isclose(uv[:, 0], -0.5) | np.isclose(uv[:, 0], 9.5) | np.isclose(uv[:, 1], -0.5)
                   | np.isclose(uv[:, 1], 4.5))


def test_register_device_units_and_a_zoom_column(runner, cli, tmp_path, rng):
    """Rows in device units with an 8th zoom column: each row's intrinsics from the zoom table."""
    model = {"image_width": 1920, "image_height": 1080,
             "ptz": {"pan": {"scale_deg_per_unit": 180.0, "offset_deg": 2.0, "direction": -1},
                     "tilt": {"scale_deg_per_unit": 90.0, "offset_deg": -1.0},
                     "zoom": [{"zoom": 0, "fx": 1500, "fy": 1500, "ox": 959.5, "oy": 539.5},
                              {"zoom": 1, "fx": 6000, "fy": 6000, "ox": 961.0, "oy": 538.0}]}}
    (tmp_path / "model.yaml").write_text(yaml.safe_dump(model))
    from ptzcal.io.camera_files import load_model as load

    m = load(tmp_path / "model.yaml")
    rows = []
    for z in (0.0, 0.5, 1.0):
        cam = m.intrinsics_at(z)
        X = np.column_stack([rng.uniform(-40, 60, 12), rng.uniform(-30, 70, 12), rng.uniform(0, 3, 12)])
        pan0, tilt0 = aim_at_world(TRUTH, X[:4])
        for p, t in zip(pan0, tilt0, strict=True):  # four poses per zoom
            pr = project(cam, TRUTH, p, t, X)
            k = pr.in_view
            dev_p = m.pan_units.device_from_deg(np.degrees(p))
            dev_t = m.tilt_units.device_from_deg(np.degrees(t))
            rows += [[dev_p, dev_t, *uv, *x, z] for uv, x in zip(pr.pixels[k], X[k], strict=True)]
    np.savetxt(tmp_path / "obs.txt", np.array(rows), fmt="%.12g")
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "model.yaml"),
                            "--units", "device", "-o", str(tmp_path / "m.yaml")])
    assert r.exit_code == 0, r.output
    got = load(tmp_path / "m.yaml")
    assert np.abs(got.mount.position - TRUTH.position).max() < 1e-4 and len(got.zoom_table) == 2
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "model.yaml"),
                            "--units", "device", "--zoom", "0", "-o", str(tmp_path / "m2.yaml")])
    assert r.exit_code == 1 and "zoom column" in r.stderr


def test_lonlat_without_pyproj_says_how_to_install(monkeypatch):
    import sys

    from ptzcal.errors import InputError
    from ptzcal.world import lonlat_from_world

    monkeypatch.setitem(sys.modules, "pyproj", None)
    with pytest.raises(InputError, match=r"pip install 'ptzcal\[geo\]'"):
        lonlat_from_world((48.0, 11.0, 500.0), [[0.0, 0.0, 0.0]])


def test_lonlat_matches_a_small_offset():
    pytest.importorskip("pyproj")
    from ptzcal.world import lonlat_from_world

    ll = lonlat_from_world((48.0, 11.0, 500.0), [[0.0, 0.0, 0.0], [0.0, 1000.0, 0.0], [1000.0, 0.0, 0.0]])
    assert np.allclose(ll[0], [11.0, 48.0, 500.0], atol=1e-9)
    assert ll[1, 1] > 48.0 and np.isclose(ll[1, 0], 11.0, atol=1e-9)  # north: latitude grows
    assert ll[2, 0] > 11.0  # east: longitude grows
    assert np.isclose((ll[1, 1] - 48.0) * 111_200, 1000, rtol=0.01)


def test_registering_a_mounted_file_again_warns(runner, cli, mounted, tmp_path):
    r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(mounted), "-o",
                            str(tmp_path / "again.yaml")])
    assert r.exit_code == 0 and "is replaced" in r.stderr


HEAD_ERRORS_YAML = ("selfcal:\n  head_errors: {tilt_axis_error_deg: 0.3, tilt_axis_error_deg_se: 0.01, "
                    "base_roll_deg: -0.2, base_roll_deg_se: 0.01}\n")


def test_the_world_chain_applies_a_selfcal_models_head_errors(runner, cli, tmp_path):
    """register, locate, center --world, footprint and follow from a camera file whose selfcal block carries a
    tilt-axis error of 0.3 deg and a base roll of -0.2 deg, on a survey seen at 35-65 deg down: each recovers the
    truth seen through that head (the ideal head is off by > 0.5 px RMS, 5 cm, 3 px:
    tests/geometry/test_world_head.py)."""
    import warnings

    from ptzcal.geometry.head import head_rotation
    from ptzcal.synth.survey import survey_scene

    errors = np.radians([0.3, -0.2])
    base = Mount.from_angles([5.0, -3.0, 30.0], np.radians(10.0), np.radians(0.8), np.radians(-0.4))
    s = survey_scene(11, 15, 8, camera=CAM, mount=base, head_errors=errors,
                     box=((-15.0, 25.0), (12.0, 35.0), (0.0, 2.0)))
    truth = s.mount
    (tmp_path / "camera.yaml").write_text(CAMERA_YAML + HEAD_ERRORS_YAML)
    np.savetxt(tmp_path / "obs.txt", s.table(), fmt="%.12f")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing "not applied" any more
        r = runner.invoke(cli, ["register", str(tmp_path / "obs.txt"), "--intrinsics", str(tmp_path / "camera.yaml"),
                                "-o", str(tmp_path / "m.yaml")])
    assert r.exit_code == 0, r.output
    assert "not applied" not in r.stderr and yaml.safe_load(r.stdout)["rms_px"] < 1e-6
    m = load_model(tmp_path / "m.yaml")
    assert np.abs(m.mount.position - base.position).max() < 1e-6
    assert np.allclose(m.mount.world_from_base, base.world_from_base, atol=1e-9)
    assert m.head_errors_rad() == tuple(errors)  # the selfcal block is kept, the mount block has no head errors
    assert m.mount.head_error_jacobian.shape == (6, 2)  # the errors' SEs are in the file: how the fit moves
    model = str(tmp_path / "m.yaml")

    X = np.array([[8.0, 22.0, 0.0]])
    uv = project(CAM, truth, np.radians(4.0), np.radians(-50.0), X).pixels[0]
    r = runner.invoke(cli, ["locate", repr(float(uv[0])), repr(float(uv[1])), "--intrinsics", model, "--pan", "4",
                            "--tilt", "-50"])
    assert r.exit_code == 0, r.output
    assert np.allclose(yaml.safe_load(r.stdout)["world"], X[0], atol=1e-6)

    r = runner.invoke(cli, ["center", "--world", "8", "22", "0", "--intrinsics", model])
    assert r.exit_code == 0, r.output
    out = yaml.safe_load(r.stdout)
    axis = truth.world_from_base @ head_rotation(np.radians(out["pan_deg"]), np.radians(out["tilt_deg"]),
                                                 *errors)[:, 2]
    to_point = (X[0] - truth.position) / np.linalg.norm(X[0] - truth.position)
    assert np.linalg.norm(np.cross(axis, to_point)) < 1e-9 and axis @ to_point > 0  # on the real optical axis
    assert 0 < out["pan_se_deg"] < 0.02 and out["tilt_se_deg"] > 0  # 0.01 deg SEs through the registration

    r = runner.invoke(cli, ["footprint", "--intrinsics", model, "--pan", "-8", "--tilt", "-45", "--world-frame",
                            "-o", str(tmp_path / "fp.json")])
    assert r.exit_code == 0, r.output
    ring = np.array(json.loads((tmp_path / "fp.json").read_text())["features"][0]["geometry"]["coordinates"][0])
    V = np.column_stack([ring[:-1], np.zeros(len(ring) - 1)])
    uv = project(CAM, truth, np.radians(-8), np.radians(-45), V).pixels
    w, h = CAM.image_size
    edge = np.min(np.abs(np.column_stack([uv[:, 0] + 0.5, uv[:, 0] - w + 0.5, uv[:, 1] + 0.5, uv[:, 1] - h + 0.5])), 1)
    assert edge.max() < 1e-6

    t = np.linspace(0, 6, 31)
    np.savetxt(tmp_path / "track.txt", np.column_stack([t, -10 + 4 * t, 20 + 0 * t]), fmt="%.6f")
    r = runner.invoke(cli, ["follow", str(tmp_path / "track.txt"), "--intrinsics", model, "--max-rate", "60",
                            "--max-accel", "80", "--pan", "-20", "--tilt", "-45", "-o", str(tmp_path / "f.csv"),
                            "--summary", str(tmp_path / "f.yaml")])
    assert r.exit_code == 0, r.output
    rows = np.genfromtxt(tmp_path / "f.csv", delimiter=",", names=True)
    T = np.column_stack([rows["target_x_m"], rows["target_y_m"], rows["target_z_m"]])
    assert np.allclose(T[:, 0], np.interp(rows["t_s"], t, -10 + 4 * t))
    seen = project(CAM, truth, np.radians(rows["pan_deg"]), np.radians(rows["tilt_deg"]), T).pixels
    centred = rows["t_s"] >= yaml.safe_load((tmp_path / "f.yaml").read_text())["first_centred_s"]
    assert centred.sum() > 100 and np.hypot(*(seen[centred] - [CAM.ox, CAM.oy]).T).max() < 1.0
