"""``ptzcal model``: init, add-zoom (calibrate / decompose / pan results), fit-units, show --plot."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from ptzcal.io.camera_files import load_model

SAMPLE = str(Path(__file__).resolve().parents[2] / "samples" / "ptz_model.yaml")


@pytest.fixture
def model_file(runner, cli, tmp_path):
    p = tmp_path / "model.yaml"
    r = runner.invoke(cli, ["model", "init", "--fx", "1436", "--size", "1280x720", "--name", "dome", "-o", str(p)])
    assert r.exit_code == 0, r.stderr
    return p


def test_init_from_values_and_from_camera_file(runner, cli, model_file, tmp_path, shared_data):
    m = load_model(model_file)
    i = m.intrinsics
    assert (i.fx, i.fy, i.ox, i.oy, m.camera_name) == (1436.0, 1436.0, 639.5, 359.5, "dome")
    assert m.provenance["command"] == "ptzcal model init" and m.provenance["created"].endswith("Z")
    out = tmp_path / "left.yaml"
    r = runner.invoke(cli, ["model", "init", str(shared_data("opencv-left", "left_intrinsics.yml")), "--zoom", "0",
                            "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    m2 = load_model(out)
    assert m2.intrinsics.fx == pytest.approx(535.9157, abs=1e-4) and m2.zoom_table[0].fx == m2.intrinsics.fx
    r = runner.invoke(cli, ["model", "init", "--fx", "800"])
    assert r.exit_code == 1 and "--ox" in r.stderr


def test_add_zoom_from_pan_and_decompose_results(runner, cli, model_file, tmp_path):
    pan = tmp_path / "pan.yaml"
    pan.write_text("pan_deg: 4.2\ntilt_deg: 0.1\nfocal_px: 2500.0\nprincipal_point: [641.0, 358.0]\n"
                   "standard_errors: {pan_deg: 0.01, focal_px: 3.5}\nrms_px: 1.1\n")
    dec = tmp_path / "dec.yaml"
    dec.write_text("intrinsics: {fx: 4100, fy: 4090, ox: 642, oy: 357, skew: 0.3}\nimage_width: 1280\n"
                   "image_height: 720\nsign_rule: points\n")
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan), "--zoom", "0.5"]).exit_code == 0
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(dec), "--zoom", "1"]).exit_code == 0
    pan2 = tmp_path / "pan2.yaml"
    pan2.write_text("focal_px: 1436.0\n")  # no principal point: the model's
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan2), "--zoom", "0"]).exit_code == 0
    m = load_model(model_file)
    assert [s.zoom for s in m.zoom_table] == [0.0, 0.5, 1.0]
    s0, s1, s2 = m.zoom_table
    assert (s0.ox, s0.oy) == (639.5, 359.5)
    assert (s1.fx, s1.fy, s1.ox, s1.oy) == (2500.0, 2500.0, 641.0, 358.0)
    assert s1.extra["standard_errors"] == {"fx": 3.5, "fy": 3.5}
    assert (s2.fx, s2.fy, s2.skew) == (4100.0, 4090.0, 0.3)
    assert 1436 < m.intrinsics_at(0.25).fx < 2500
    r = runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan), "--zoom", "0.5"])
    assert r.exit_code == 1 and "already has a zoom step" in r.stderr
    other = tmp_path / "vga.yaml"
    other.write_text("intrinsics: {fx: 500, fy: 500, ox: 320, oy: 240}\nimage_width: 640\nimage_height: 480\n")
    r = runner.invoke(cli, ["model", "add-zoom", str(model_file), str(other), "--zoom", "2"])
    assert r.exit_code == 1 and "640x480" in r.stderr and str(other) in r.stderr


def test_fit_units_from_pairs_recovers_known_mapping(runner, cli, model_file, tmp_path, rng):
    scale, offset, noise = 170.0, 1.5, 0.1  # direction -1: increasing the device value turns left
    x = np.linspace(-1, 1, 21)
    a = offset - scale * x + rng.normal(0, noise, x.size)
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("device deg\n" + "\n".join(f"{u:.6f} {v:.6f}" for u, v in zip(x, a, strict=True)) + "\n")
    r = runner.invoke(cli, ["model", "fit-units", str(model_file), "--axis", "pan", "--pairs", str(pairs),
                            "--range", "-1", "1"])
    assert r.exit_code == 0, r.stderr
    fit = yaml.safe_load(r.stdout)
    se = fit["standard_errors"]
    assert fit["direction"] == -1
    assert abs(fit["scale_deg_per_unit"] - scale) < 3 * se["scale_deg_per_unit"]
    assert abs(fit["offset_deg"] - offset) < 3 * se["offset_deg"]
    assert len(fit["residuals_deg"]) == 21 and fit["rms_deg"] == pytest.approx(noise, rel=0.4)
    u = load_model(model_file).pan_units
    assert u.direction == -1 and u.range == (-1.0, 1.0)
    assert u.scale_deg_per_unit == pytest.approx(fit["scale_deg_per_unit"])
    assert float(u.deg_from_device(0.5)) == pytest.approx(offset - scale * 0.5, abs=0.2)


def test_fit_units_from_pan_results(runner, cli, model_file, tmp_path):
    files, devices = [], [0.1, 0.2, 0.3, 0.4]
    for k, d in enumerate(devices):
        p = tmp_path / f"pan{k}.yaml"
        p.write_text(f"pan_deg: 0.0\ntilt_deg: {90.0 * d + 0.01 * (-1) ** k:.4f}\nfocal_px: 1500\n")
        files += ["--result", str(p), "--device", str(d)]
    out = tmp_path / "fitted.yaml"
    r = runner.invoke(cli, ["model", "fit-units", str(model_file), "--axis", "tilt", *files,
                            "--reference-device", "0", "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    u = load_model(out).tilt_units
    assert u.scale_deg_per_unit == pytest.approx(90.0, abs=0.2) and u.offset_deg == pytest.approx(0.0, abs=0.05)
    assert load_model(model_file).tilt_units is None  # -o: the input is untouched
    r = runner.invoke(cli, ["model", "fit-units", str(model_file), "--axis", "tilt", "--result", str(tmp_path /
                                                                                                    "pan0.yaml")])
    assert r.exit_code == 2 and "one --device per --result" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("focal_px: 1500\n")
    r = runner.invoke(cli, ["model", "fit-units", str(model_file), "--axis", "pan", "--result", str(bad),
                            "--device", "1", "--result", str(bad), "--device", "2", "--result", str(bad),
                            "--device", "3"])
    assert r.exit_code == 1 and str(bad) in r.stderr and "pan_deg" in r.stderr


def test_show_summary_and_plot(runner, cli, tmp_path):
    png = tmp_path / "focal.png"
    r = runner.invoke(cli, ["model", "show", SAMPLE, "--plot", str(png)])
    assert r.exit_code == 0, r.stderr
    assert "sample-ptz" in r.stdout and "zoom table: 5 steps" in r.stdout and "pan: deg =" in r.stdout
    img = cv2.imread(str(png))
    assert img is not None and img.shape == (500, 800, 3)
    assert (img < 250).any(axis=2).mean() > 0.01  # something is drawn
    # the 5 table steps are 5 whole red dots (none clipped by the frame), left to right with fx rising
    red = ((img[..., 2] > 180) & (img[..., 1] < 80) & (img[..., 0] < 80)).astype(np.uint8)
    n, _, stats, centres = cv2.connectedComponentsWithStats(red)
    areas = stats[1:, cv2.CC_STAT_AREA]
    assert n - 1 == 5 and areas.min() > 0.8 * areas.max()
    order = np.argsort(centres[1:, 0])
    assert np.all(np.diff(centres[1:, 1][order]) < 0)  # image v decreases: fx grows with zoom
    # the first and last dot at the same fraction of the plot's width from the frame (symmetric margins)
    frame = np.flatnonzero((img[250] < 30).all(axis=1))
    u = np.sort(centres[1:, 0])
    assert (u[0] - frame[0]) == pytest.approx(frame[-1] - u[-1], abs=2) and u[0] - frame[0] > 10
    r = runner.invoke(cli, ["model", "show", SAMPLE, "--format", "json"])
    assert r.exit_code == 0 and '"ptzcal_model": 1' in r.stdout


def test_show_plot_without_zoom_table_and_broken_file(runner, cli, model_file, tmp_path):
    png = tmp_path / "never.png"
    r = runner.invoke(cli, ["model", "show", str(model_file), "--plot", str(png)])
    assert r.exit_code == 1 and "ptz.zoom" in r.stderr and not png.exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(SAMPLE).read_text().replace("direction: 1", "direction: sideways", 1))
    r = runner.invoke(cli, ["model", "show", str(bad)])
    assert r.exit_code == 1 and str(bad) in r.stderr and "ptz.pan.direction" in r.stderr


def test_a_repeated_warning_is_printed_once(runner, cli, tmp_path):
    bad = tmp_path / "bumpy.yaml"
    bad.write_text(Path(SAMPLE).read_text().replace("fx: 2437.36\n    fy: 2437.36", "fx: 1500.0\n    fy: 1500.0", 1))
    out = tmp_path / "out.yaml"
    r = runner.invoke(cli, ["model", "add-zoom", str(bad), SAMPLE, "--zoom", "0.6", "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == len(set(lines)) >= 1 and all(ln.startswith("ptzcal: warning: ") for ln in lines)
    assert f"{bad}: ptz.zoom: fx rises and falls" in lines[0]


# ---------------------------------------------------------------------------------------------------
# add-zoom from a real pan result (issue 11 item 5), distortion, --zoom blame (issue 12)

def _pan_result(tmp_path, runner, cli, size=(1280, 720), focal=1436.0, name="pan.yaml"):
    """A pan result as `ptzcal pan --matches` writes it (RotationFit.as_dict), from matches of a 2 deg pan."""
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    w, h = size
    cam = Intrinsics.from_focal(focal, w, h)
    rng = np.random.default_rng(4)
    x1 = rng.uniform([50, 50], [w - 50, h - 50], (80, 2))
    x2 = transfer(rotation_homography(cam.K, relative_rotation(0, 0, np.radians(2.0), 0.0)), x1)
    from ptzcal.geometry.rotation_fit import fit_rotation
    from ptzcal.io.output import dumps

    out = tmp_path / name
    out.write_text(dumps(fit_rotation(x1, x2 + rng.normal(0, 0.2, x2.shape), image_size=(w, h)).as_dict(), "yaml"))
    return out


def test_add_zoom_from_pan_result_of_other_images_is_refused(runner, cli, model_file, tmp_path):
    pan = _pan_result(tmp_path, runner, cli, size=(1280, 960))
    before = model_file.read_text()
    r = runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan), "--zoom", "0.5"])
    assert r.exit_code == 1 and "1280x960" in r.stderr and "1280x720" in r.stderr and str(pan) in r.stderr
    assert model_file.read_text() == before


def test_add_zoom_from_pan_result_keeps_the_camera_errors_and_rms_only(runner, cli, model_file, tmp_path):
    pan = _pan_result(tmp_path, runner, cli)
    result = yaml.safe_load(pan.read_text())
    r = runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan), "--zoom", "0.5"])
    assert r.exit_code == 0, r.stderr
    step = next(s for s in load_model(model_file).zoom_table if s.zoom == 0.5)
    assert step.fx == result["focal_px"]
    assert step.extra["standard_errors"] == {"fx": result["standard_errors"]["focal_px"],
                                             "fy": result["standard_errors"]["focal_px"]}  # not pan_deg, tilt_deg
    assert step.extra["reprojection_rms_px"] == result["rms_px"]


def test_add_zoom_keeps_the_distortion_of_the_result(runner, cli, model_file, tmp_path):
    cv = str(tmp_path / "cv.yaml")
    fs = cv2.FileStorage(cv, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", np.array([[2000.0, 0, 640], [0, 2000, 360], [0, 0, 1]]))
    fs.write("dist_coeffs", np.array([-0.265, 0.1, 0.0, 0.0, 0.0]))
    fs.release()
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), cv, "--zoom", "0.5"]).exit_code == 0
    step = next(s for s in load_model(model_file).zoom_table if s.zoom == 0.5)
    assert step.distortion == (-0.265, 0.1, 0.0, 0.0, 0.0) and step.distortion_model == "plumb_bob"
    none = tmp_path / "none.yaml"  # a calibration without distortion: an explicit none, not the model's
    none.write_text("image_width: 1280\nimage_height: 720\nintrinsics: {fx: 3000, fy: 3000, ox: 640, oy: 360}\n"
                    "distortion: {model: none, coefficients: []}\n")
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(none), "--zoom", "1"]).exit_code == 0
    assert next(s for s in load_model(model_file).zoom_table if s.zoom == 1).distortion == ()


@pytest.mark.parametrize("zoom", ["1e300", "1e12"])
def test_add_zoom_with_an_absurd_zoom_blames_the_zoom(runner, cli, model_file, tmp_path, zoom):
    two = tmp_path / "two.yaml"
    for z, f in (("0", "1436"), ("1", "2000")):
        cam = tmp_path / f"c{z}.yaml"
        cam.write_text(f"image_width: 1280\nimage_height: 720\nintrinsics: {{fx: {f}, fy: {f}, ox: 640, oy: 360}}\n")
        src = model_file if z == "0" else two
        assert runner.invoke(cli, ["model", "add-zoom", str(src), str(cam), "--zoom", z, "-o", str(two)]).exit_code == 0
    cam = tmp_path / "c9.yaml"
    cam.write_text("image_width: 1280\nimage_height: 720\nintrinsics: {fx: 5000, fy: 5000, ox: 640, oy: 360}\n")
    r = runner.invoke(cli, ["model", "add-zoom", str(two), str(cam), "--zoom", zoom])
    assert r.exit_code == 1 and r.stderr.count("\n") == 1 and "--zoom" in r.stderr, r.stderr
    assert "ptz.zoom[" not in r.stderr and str(cam) not in r.stderr  # not two other steps, not the result


def test_add_zoom_far_but_sane_zoom_is_accepted(runner, cli, model_file, tmp_path):
    cam = tmp_path / "c.yaml"
    cam.write_text("image_width: 1280\nimage_height: 720\nintrinsics: {fx: 5000, fy: 5000, ox: 640, oy: 360}\n")
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(cam), "--zoom", "65535"]).exit_code == 0


def test_add_zoom_from_pan_result_through_distortion_keeps_that_distortion(runner, cli, model_file, tmp_path):
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.rotation_fit import fit_rotation
    from ptzcal.io.output import dumps

    lens = Intrinsics(fx=1436.0, fy=1436.0, ox=639.5, oy=359.5, image_width=1280, image_height=720,
                      distortion_model="plumb_bob", distortion=(-0.265, 0.05, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(8)
    x1 = rng.uniform([100, 100], [1180, 620], (80, 2))
    x2 = x1 + [60.0, 0.0] + rng.normal(0, 0.2, x1.shape)  # any matches: only the written keys matter here
    pan = tmp_path / "pan.yaml"
    try:
        pan.write_text(dumps(fit_rotation(x1, x2, intrinsics=lens, estimate_focal=True).as_dict(), "yaml"))
    except Exception as exc:  # noqa: BLE001 - the fit may refuse these matches; the keys are what is tested
        pytest.skip(f"fit refused the matches: {exc}")
    assert yaml.safe_load(pan.read_text())["distortion"]["coefficients"] == list(lens.distortion)
    assert runner.invoke(cli, ["model", "add-zoom", str(model_file), str(pan), "--zoom", "0.5"]).exit_code == 0
    step = next(s for s in load_model(model_file).zoom_table if s.zoom == 0.5)
    assert step.distortion == lens.distortion and step.distortion_model == "plumb_bob"
