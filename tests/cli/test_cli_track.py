"""``ptzcal synth video`` and ``ptzcal track`` through the CLI: a short rendered video (a few seconds) tracked end to
end and compared with its truth (the video regression case CI runs), the pictures, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from ptzcal.io.track_csv import read_track_csv
from tests.conftest import data_path


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    from click.testing import CliRunner

    from ptzcal.cli.main import cli

    d = tmp_path_factory.mktemp("video")
    photo = data_path("sf-pair", "San_Francisco_2315.jpg")
    res = CliRunner().invoke(cli, ["synth", "video", str(photo), "-o", str(d / "v.mp4"), "--truth", str(d / "t.csv"),
                                   "--frames", "60", "--size", "400x224", "--focal", "360", "--pan-amplitude", "5",
                                   "--tilt-amplitude", "1.5", "--occluders", "0.1", "--cut", "40:44", "--seed", "2",
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    return d, json.loads(res.stdout)


def test_synth_video_writes_the_video_and_its_truth(video):
    import cv2

    d, summary = video
    truth = read_track_csv(d / "t.csv")
    assert summary["frames"] == 60 and len(truth) == 60 and summary["cuts"] == [[40, 44]]
    assert truth[0]["pan_deg"] == 0.0 and truth[0]["tilt_deg"] == -5.0 and truth[0]["focal_px"] == 360.0
    assert [r["status"] for r in truth[39:46]] == ["truth"] + ["lost"] * 5 + ["truth"]
    cap = cv2.VideoCapture(str(d / "v.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 60 and int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 400
    cap.release()


def test_track_the_video_against_its_truth(runner, cli, video):
    import cv2

    d, _ = video
    out = d / "track.csv"
    res = runner.invoke(cli, ["track", str(d / "v.mp4"), "--focal", "360", "--start-tilt", "-5", "-o", str(out),
                              "--plot", str(d / "plot.png"), "--draw", str(d / "overlay.mp4")])
    assert res.exit_code == 0, res.output
    summary = yaml.safe_load(res.stdout)
    rows, truth = read_track_csv(out), read_track_csv(d / "t.csv")
    assert summary["frames"] == len(rows) == 60 and summary["statuses"]["lost"] == 5
    status = [r["status"] for r in rows]
    assert status[40:45] == ["lost"] * 5 and "lost" not in status[:40] + status[46:]
    good = [k for k, s in enumerate(status) if s != "lost"]
    err = [max(abs(rows[k]["pan_deg"] - truth[k]["pan_deg"]), abs(rows[k]["tilt_deg"] - truth[k]["tilt_deg"]))
           for k in good]
    ferr = [abs(rows[k]["focal_px"] / truth[k]["focal_px"] - 1) for k in good]
    # MPEG-4 at 400x224 and f 360 px: a pixel is 0.16 deg; the targets still hold
    assert np.median(err) <= 0.02 and max(err) <= 0.1 and np.median(ferr) <= 0.003, (np.median(err), max(err))
    assert np.isnan(rows[42]["pan_deg"]) and rows[42]["inliers"] == 0
    plot = cv2.imread(str(d / "plot.png"))
    assert plot is not None and plot.shape[1] == 1200
    cap = cv2.VideoCapture(str(d / "overlay.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 60
    cap.release()


def test_track_frames_given_as_files(runner, cli, video, tmp_path):
    import cv2

    d, _ = video
    cap = cv2.VideoCapture(str(d / "v.mp4"))
    for k in range(5):
        cv2.imwrite(str(tmp_path / f"frame{k}.png"), cap.read()[1])
    cap.release()
    files = [str(tmp_path / f"frame{k}.png") for k in range(5)]
    res = runner.invoke(cli, ["track", *files, "--focal", "360", "-o", str(tmp_path / "a.csv"), "--fps", "10",
                              "--format", "json", "--quiet"])
    assert res.exit_code == 0, res.output
    rows = read_track_csv(tmp_path / "a.csv")
    assert [r["time_s"] for r in rows] == [0.0, 0.1, 0.2, 0.3, 0.4]
    assert json.loads(res.stdout)["statuses"]["lost"] == 0


def test_bad_input(runner, cli, video, tmp_path):
    d, _ = video
    out = tmp_path / "t.csv"
    res = runner.invoke(cli, ["track", str(d / "v.mp4"), "--focal", "360", "--intrinsics", str(d / "t.csv"),
                              "-o", str(out)])
    assert res.exit_code == 2 and "not both" in res.stderr
    bad = tmp_path / "bad.mp4"
    bad.write_text("not a video")
    res = runner.invoke(cli, ["track", str(bad), "--focal", "300", "-o", str(out)])
    assert res.exit_code == 1 and "bad.mp4" in res.stderr and "cannot read as a video" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()
    res = runner.invoke(cli, ["track", str(tmp_path / "none*.png"), "--focal", "300", "-o", str(out)])
    assert res.exit_code == 1 and "no frames match" in res.stderr
    res = runner.invoke(cli, ["synth", "video", str(tmp_path / "missing.jpg"), "-o", str(tmp_path / "v.mp4"),
                              "--truth", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and "missing.jpg" in res.stderr and not (tmp_path / "v.mp4").exists()
    res = runner.invoke(cli, ["synth", "video", str(d / "t.csv"), "-o", str(tmp_path / "v.mp4"), "--truth",
                              str(tmp_path / "t.csv"), "--cut", "5-9"])
    assert res.exit_code == 2 and "FIRST:LAST" in res.stderr


def test_track_self_calibrates_the_first_focal_without_focal_or_intrinsics(runner, cli, tmp_path):
    # the camera turns several degrees before it zooms much (the fixture's video zooms 1.4x in 10 frames while it
    # turns 1 deg: frame 0 leaves the view before its focal length shows, and track says so)
    photo, v, out = data_path("sf-pair", "San_Francisco_2315.jpg"), tmp_path / "v.mp4", tmp_path / "t.csv"
    res = runner.invoke(cli, ["synth", "video", str(photo), "-o", str(v), "--truth", str(tmp_path / "truth.csv"),
                              "--frames", "40", "--size", "400x224", "--focal", "360", "--zoom-ratio", "1.1",
                              "--pan-amplitude", "8", "--seed", "2"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(cli, ["track", str(v), "--start-tilt", "-5", "-o", str(out), "--format", "json"])
    assert res.exit_code == 0, res.output
    cal = json.loads(res.stdout)["first_focal_self_calibrated"]
    assert abs(cal["focal_px"] - 360.0) <= max(3 * cal["focal_se_px"], 0.05) and 0 < cal["frame"] < 40, cal
    rows, truth = read_track_csv(out), read_track_csv(tmp_path / "truth.csv")
    assert rows[0]["focal_px"] == pytest.approx(cal["focal_px"]) and len(rows) == 40
    assert max(abs(r["pan_deg"] - t["pan_deg"]) for r, t in zip(rows, truth, strict=True)) <= 0.1


def test_track_undistorts_with_distorted_intrinsics(runner, cli, tmp_path):
    photo, v = data_path("sf-pair", "San_Francisco_2315.jpg"), tmp_path / "v.mp4"
    res = runner.invoke(cli, ["synth", "video", str(photo), "-o", str(v), "--truth", str(tmp_path / "truth.csv"),
                              "--frames", "30", "--size", "400x224", "--focal", "360", "--zoom-ratio", "1.0",
                              "--pan-amplitude", "6", "--distortion", "-0.25,0.08,0,0", "--format", "json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["distortion"] == [-0.25, 0.08, 0.0, 0.0]
    cam = tmp_path / "cam.yaml"
    cam.write_text("image_width: 400\nimage_height: 224\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
                   "  data: [360, 0, 199.5, 0, 360, 111.5, 0, 0, 1]\ndistortion_model: plumb_bob\n"
                   "distortion_coefficients:\n  rows: 1\n  cols: 4\n  data: [-0.25, 0.08, 0, 0]\n")
    out = tmp_path / "t.csv"
    res = runner.invoke(cli, ["track", str(v), "--intrinsics", str(cam), "--start-tilt", "-5", "-o", str(out),
                              "--draw", str(tmp_path / "o.mp4"), "--format", "json"])
    assert res.exit_code == 0, res.output
    rows, truth = read_track_csv(out), read_track_csv(tmp_path / "truth.csv")
    assert all(r["status"] != "lost" for r in rows)
    assert max(max(abs(r["pan_deg"] - t["pan_deg"]), abs(r["tilt_deg"] - t["tilt_deg"]))
               for r, t in zip(rows, truth, strict=True)) <= 0.02
    res = runner.invoke(cli, ["synth", "video", str(photo), "-o", str(v), "--truth", str(tmp_path / "t2.csv"),
                              "--frames", "3", "--distortion", "-0.2,0.1"])
    assert res.exit_code == 2 and "coefficients" in res.stderr


def test_track_with_a_selfcal_model_names_the_head_errors_it_does_not_apply(runner, cli, tmp_path):
    """Without --start-tilt track does not know the head's readings at the first frame: a selfcal model's head
    errors are named on stderr with what to give, not dropped silently."""
    from tests.conftest import ROOT

    photo, v = data_path("sf-pair", "San_Francisco_2315.jpg"), tmp_path / "v.mp4"
    res = runner.invoke(cli, ["synth", "video", str(photo), "-o", str(v), "--truth", str(tmp_path / "t.csv"),
                              "--frames", "8", "--size", "200x150", "--focal", "230", "--pan-amplitude", "2"])
    assert res.exit_code == 0, res.output
    model = ROOT / "tests" / "regression" / "inputs" / "selfcal_model.yaml"
    res = runner.invoke(cli, ["track", str(v), "--intrinsics", str(model), "--zoom", "0", "-o",
                              str(tmp_path / "track.csv"), "--force"])
    assert res.exit_code == 0, res.output
    assert ("selfcal.head_errors: tilt-axis error 0.297 deg (+-0.012) and base roll -0.203 deg (+-0.011) not "
            "applied: track without --start-tilt does not know the head's readings") in res.stderr
    assert ("give --start-tilt (and --start-pan), the head's readings at the first frame, to apply them"
            in res.stderr)


def test_track_refuses_a_start_pan_without_the_start_tilt(runner, cli, tmp_path):
    """--start-pan alone would read a tilted first frame as level: the pans after it are off by degrees (4.6 deg
    after a pan at 30 deg of tilt) while looking like absolute readings. Refused naming both options, before any
    output is written."""
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "--start-pan", "10", "-o",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 2, res.output
    assert "--start-pan needs --start-tilt" in res.stderr
    assert not (tmp_path / "t.csv").exists()
    ok = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "--start-pan", "10", "--start-tilt",
                             "30", "-o", str(tmp_path / "t.csv")])
    assert ok.exit_code == 1 and "--start-pan" not in ok.stderr, ok.output  # no frames: past the usage check


HEAD_ERRORS_MODEL = ("intrinsics: {fx: 420, fy: 420, ox: 239.5, oy: 134.5, skew: 0}\nimage_width: 480\n"
                     "image_height: 270\nselfcal:\n  head_errors: {tilt_axis_error_deg: 0.3, tilt_axis_error_deg_se: "
                     "0.012, base_roll_deg: -0.2, base_roll_deg_se: 0.011}\n")


def test_track_applies_a_selfcal_models_head_errors_from_the_start_readings(runner, cli, tmp_path):
    """Frames of a head with a tilt-axis error of 0.3 deg and a base roll of -0.2 deg panning 30 deg at 35 deg of
    tilt (tests/test_track_head.py): with --start-pan/--start-tilt the CSV holds the head's readings within 0.01 deg
    and no roll (the ideal head's tilt is 0.068 deg off at the end), with the errors' SEs in the angles'."""
    import warnings

    import cv2

    from tests.test_track_head import head_sweep, render_head_sweep

    for k, frame in enumerate(render_head_sweep()):
        cv2.imwrite(str(tmp_path / f"f{k:03d}.png"), frame)
    (tmp_path / "model.yaml").write_text(HEAD_ERRORS_MODEL)
    pan, tilt = head_sweep()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--intrinsics", str(tmp_path / "model.yaml"),
                                  "--start-pan", "5", "--start-tilt", "35", "-o", str(tmp_path / "real.csv")])
    assert res.exit_code == 0, res.output
    assert "not applied" not in res.stderr
    assert yaml.safe_load(res.stdout)["head_errors_applied"] == {"tilt_axis_error_deg": 0.3, "base_roll_deg": -0.2}
    rows = read_track_csv(tmp_path / "real.csv")
    assert np.abs([r["pan_deg"] for r in rows] - pan).max() < 0.01
    assert np.abs([r["tilt_deg"] for r in rows] - tilt).max() < 0.01
    assert max(abs(r["roll_deg"]) for r in rows) < 0.03
    assert rows[-1]["tilt_se_deg"] > 0.007  # 30 deg of pan: (0.012, 0.011 cos 35) x sin 30 from the head errors
    ideal = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "420", "--start-pan", "5",
                                "--start-tilt", "35", "-o", str(tmp_path / "ideal.csv")])
    assert ideal.exit_code == 0, ideal.output
    assert "head_errors_applied" not in yaml.safe_load(ideal.stdout)
    assert abs(read_track_csv(tmp_path / "ideal.csv")[-1]["tilt_deg"] - tilt[-1]) > 0.06


@pytest.fixture(scope="module")
def small_video(tmp_path_factory):
    """8 frames of 200x150, a 2 deg pan at f 230 px (a second of tracking)."""
    from click.testing import CliRunner

    from ptzcal.cli.main import cli

    d = tmp_path_factory.mktemp("small")
    res = CliRunner().invoke(cli, ["synth", "video", str(data_path("sf-pair", "San_Francisco_2315.jpg")), "-o",
                                   str(d / "v.mp4"), "--truth", str(d / "t.csv"), "--frames", "8", "--size",
                                   "200x150", "--focal", "230", "--pan-amplitude", "2"])
    assert res.exit_code == 0, res.output
    return d / "v.mp4"


@pytest.mark.parametrize("option, name", [("-o", "v.csv"), ("--plot", "v.png"), ("--draw", "v.mp4"),
                                          ("--summary", "v.mp4")])
def test_track_refuses_to_overwrite_the_video(runner, cli, small_video, tmp_path, option, name):
    """(The video named with the suffix of the output's format: FFmpeg reads it by its content.)"""
    import shutil

    v = tmp_path / name
    shutil.copy(small_video, v)
    before = v.read_bytes()
    args = ["track", str(v), "--focal", "230"] + ([] if option == "-o" else ["-o", str(tmp_path / "t.csv")])
    res = runner.invoke(cli, args + [option, str(v)])
    assert res.exit_code == 1, res.output
    assert f"refusing to overwrite {v}: it is an input" in res.stderr
    assert v.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_track_refuses_a_model_of_another_image_size(runner, cli, small_video, tmp_path):
    """A model of 400x300 images on 200x150 frames: fx twice the frames' and the principal point off-centre. Refused
    naming the file and both sizes; a model without an image size is used as it is."""
    cam = "intrinsics: {fx: %g, fy: %g, ox: %g, oy: %g, skew: 0}\n"
    (tmp_path / "big.yaml").write_text(cam % (460, 460, 199.5, 149.5) + "image_width: 400\nimage_height: 300\n")
    res = runner.invoke(cli, ["track", str(small_video), "--intrinsics", str(tmp_path / "big.yaml"), "-o",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 1, res.output
    assert "big.yaml" in res.stderr and "400x300" in res.stderr and "200x150" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "t.csv").exists()
    (tmp_path / "nosize.yaml").write_text(cam % (230, 230, 99.5, 74.5))
    res = runner.invoke(cli, ["track", str(small_video), "--intrinsics", str(tmp_path / "nosize.yaml"), "-o",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output


def test_track_warns_when_the_video_stops_decoding(runner, cli, tmp_path):
    """30 frames with 20 kB zeroed at 30 % of the file: OpenCV's reader ends after 10 frames while the container
    declares 30. The CSV has the 10 and the summary's warnings say so (exit 0: the frames read are tracked)."""
    import cv2

    v = tmp_path / "v.mp4"
    res = runner.invoke(cli, ["synth", "video", str(data_path("sf-pair", "San_Francisco_2315.jpg")), "-o", str(v),
                              "--truth", str(tmp_path / "t.csv"), "--frames", "30", "--size", "200x150", "--focal",
                              "230", "--pan-amplitude", "2"])
    assert res.exit_code == 0, res.output
    data = bytearray(v.read_bytes())
    at = int(0.3 * len(data))
    data[at:at + 20000] = bytes(20000)
    (tmp_path / "c.mp4").write_bytes(bytes(data))
    cap = cv2.VideoCapture(str(tmp_path / "c.mp4"))
    declared, read = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), 0
    while cap.read()[0]:
        read += 1
    cap.release()
    assert declared == 30 and 0 < read < 30, (declared, read)
    res = runner.invoke(cli, ["track", str(tmp_path / "c.mp4"), "--focal", "230", "-o", str(tmp_path / "c.csv")])
    assert res.exit_code == 0, res.output
    summary = yaml.safe_load(res.stdout)
    assert summary["frames"] == read == len(read_track_csv(tmp_path / "c.csv"))
    assert any(f"read {read} of the 30 frames" in w for w in summary["warnings"]), summary


def test_track_starts_at_the_first_frame_with_texture(runner, cli, small_video, tmp_path):
    """Three black frames before the 8 of the video: they are lost, frame 3 is the first keyframe with the start
    readings (the old tracker keyframed the black frame 0, 0 corners, and lost every frame after it, silently); a
    video without texture at all is all lost with a warning."""
    import cv2

    cap = cv2.VideoCapture(str(small_video))
    frames = [np.zeros((150, 200, 3), np.uint8)] * 3 + [cap.read()[1] for _ in range(8)]
    cap.release()
    for k, frame in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"f{k:02d}.png"), frame)
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "--start-pan", "10",
                              "--start-tilt", "-5", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    rows = read_track_csv(tmp_path / "t.csv")
    assert [r["status"] for r in rows[:4]] == ["lost"] * 3 + ["keyframe"]
    assert all(r["status"] != "lost" for r in rows[4:]), [r["status"] for r in rows]
    assert rows[3]["pan_deg"] == pytest.approx(10) and rows[3]["tilt_deg"] == pytest.approx(-5)
    warned = yaml.safe_load(res.stdout)["warnings"]
    assert any("frames 0 to 2 have fewer than 30 corners" in w and "frame 3" in w for w in warned), warned
    (tmp_path / "f00.png").unlink()
    (tmp_path / "f01.png").unlink()
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "-o", str(tmp_path / "t.csv")])
    assert any(w.startswith("frame 0 has fewer than 30 corners") for w in yaml.safe_load(res.stdout)["warnings"])
    for k in range(3, 11):
        (tmp_path / f"f{k:02d}.png").unlink()
    cv2.imwrite(str(tmp_path / "f00.png"), frames[0])
    cv2.imwrite(str(tmp_path / "f01.png"), frames[0])
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    assert any("none of the 3 frames has 30 corners" in w for w in yaml.safe_load(res.stdout)["warnings"])


def test_track_warns_when_nothing_after_the_first_keyframe_is_found_again(runner, cli, small_video, tmp_path):
    """Frame 0 of the video, then 5 frames of another texture (seeded, smoothed noise: corners everywhere, none of
    frame 0's): every frame after the keyframe is lost, and the rows hold one pose; the summary says so (it said
    nothing). The video itself gives no such warning."""
    import cv2

    cap = cv2.VideoCapture(str(small_video))
    first = cap.read()[1]
    cap.release()
    rng = np.random.default_rng(5)
    other = [cv2.GaussianBlur(rng.integers(0, 256, first.shape, dtype=np.uint8), (0, 0), 2) for _ in range(5)]
    for k, frame in enumerate([first, *other]):
        cv2.imwrite(str(tmp_path / f"f{k:02d}.png"), frame)
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    assert [r["status"] for r in read_track_csv(tmp_path / "t.csv")] == ["keyframe"] + ["lost"] * 5
    warned = yaml.safe_load(res.stdout)["warnings"]
    assert any("every frame after frame 0 is lost (5 frames)" in w for w in warned), warned
    res = runner.invoke(cli, ["track", str(small_video), "--focal", "230", "-o", str(tmp_path / "v.csv")])
    assert not any("is lost" in w for w in yaml.safe_load(res.stdout).get("warnings", [])), res.stdout


@pytest.mark.parametrize("tilt", ["90", "-90", "95", "-180"])
def test_track_refuses_a_start_tilt_at_or_past_straight_up_or_down(runner, cli, small_video, tmp_path, tilt):
    """At +-90 deg the pan is undefined (the old tracker returned pan 103 deg on frame 1), past it the first row
    was another reading (pan 180, tilt 85 for 95): refused as a usage error, and by the library."""
    from ptzcal.errors import InputError
    from ptzcal.tracking import track

    res = runner.invoke(cli, ["track", str(small_video), "--focal", "230", "--start-tilt", tilt, "-o",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and "--start-tilt" in res.stderr and "-90..90" in res.stderr, res.output
    assert not (tmp_path / "t.csv").exists()
    with pytest.raises(InputError, match="start tilt"):
        next(track(str(small_video), focal_px=230, start_tilt_deg=float(tilt)))
    res = runner.invoke(cli, ["track", str(small_video), "--focal", "230", "--start-tilt", "89", "-o",
                              str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output


def test_track_library_refuses_no_frames_and_odd_channels(small_video):
    """No frames (a list or an iterator): InputError, not IndexError; (H, W, 1) is gray (tracked as the 2-D
    frame), (H, W, 2) an InputError naming the shape, not OpenCV's error."""
    import cv2

    from ptzcal.errors import InputError
    from ptzcal.tracking import track

    for empty in ([], iter([])):
        with pytest.raises(InputError, match="no frames could be read"):
            list(track(empty, focal_px=230))
    cap = cv2.VideoCapture(str(small_video))
    gray = [cv2.cvtColor(cap.read()[1], cv2.COLOR_BGR2GRAY) for _ in range(4)]
    cap.release()
    plain = [(r.pan_deg, r.status) for r in track(gray, focal_px=230)]
    assert [(r.pan_deg, r.status) for r in track([g[:, :, None] for g in gray], focal_px=230)] == plain
    with pytest.raises(InputError, match=r"frame 0 must be .*\(150, 200, 2\)"):
        list(track([np.dstack([g, g]) for g in gray], focal_px=230))


def test_track_draw_leaves_nothing_behind_on_an_error(runner, cli, small_video, tmp_path):
    """Frame 3 of another size fails the command after the overlay was started: neither the overlay nor its
    temporary file is left (the old temporary was outside the output session and stayed); an overlay that cannot
    be written is named as given, not by its temporary; a suffix other than MPEG-4's is refused before tracking."""
    import os

    import cv2

    cap = cv2.VideoCapture(str(small_video))
    frames = [cap.read()[1] for _ in range(5)]
    cap.release()
    frames[3] = cv2.resize(frames[3], (210, 150))
    out = tmp_path / "out"
    out.mkdir()
    for k, frame in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), frame)
    res = runner.invoke(cli, ["track", str(tmp_path / "f*.png"), "--focal", "230", "-o", str(out / "t.csv"),
                              "--draw", str(out / "m.mp4")])
    assert res.exit_code == 1 and "frame 3 is 210x150" in res.stderr, res.output
    assert os.listdir(out) == []
    if os.path.isdir("/proc/self"):
        res = runner.invoke(cli, ["track", str(small_video), "--focal", "230", "-o", str(out / "t.csv"), "--draw",
                                  "/proc/a.mp4"])
        assert res.exit_code == 1 and "cannot write /proc/a.mp4" in res.stderr, res.stderr
    res = runner.invoke(cli, ["track", str(small_video), "--focal", "230", "-o", str(out / "t.csv"), "--draw",
                              str(out / "d.png")])
    assert res.exit_code == 1 and "MPEG-4" in res.stderr and os.listdir(out) == []


def test_track_draw_leaves_nothing_behind_on_sigint(small_video, tmp_path):
    """^C while the overlay is being written: exit 130 and no file, not even the overlay's temporary."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import cv2

    from tests.conftest import ROOT

    cap = cv2.VideoCapture(str(small_video))
    cv2_frames = [cap.read()[1] for _ in range(8)]
    cap.release()
    long = cv2.VideoWriter(str(tmp_path / "long.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30, (200, 150))
    for k in range(400):
        long.write(cv2_frames[k % 8])
    long.release()
    out = tmp_path / "out"
    out.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "ptzcal", "track", str(tmp_path / "long.mp4"), "--focal", "230",
                             "-o", str(out / "t.csv"), "--draw", str(out / "d.mp4")], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not any(n.startswith(".d.mp4") for n in os.listdir(out)) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert any(n.startswith(".d.mp4") for n in os.listdir(out)), "the overlay was never started"
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and b"no output file written" in err, err
    assert os.listdir(out) == []


def test_track_refuses_options_it_would_ignore(runner, cli, small_video, tmp_path):
    """--zoom / --extrapolate without --intrinsics were read and ignored; --format json --summary s.yaml wrote JSON
    into a .yaml file: usage errors naming both. Without --format the summary follows its file's suffix."""
    import json

    base = ["track", str(small_video), "--focal", "230", "-o", str(tmp_path / "t.csv")]
    for extra, named in ((["--zoom", "0.5"], "--zoom"), (["--extrapolate"], "--extrapolate"),
                         (["--format", "json", "--summary", str(tmp_path / "s.yaml")], "--format json")):
        res = runner.invoke(cli, base + extra)
        assert res.exit_code == 2 and named in res.stderr, res.output
    assert not (tmp_path / "t.csv").exists() and not (tmp_path / "s.yaml").exists()
    res = runner.invoke(cli, base + ["--summary", str(tmp_path / "s.json")])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "s.json").read_text())["frames"] == 8
    res = runner.invoke(cli, base + ["--format", "yaml", "--summary", str(tmp_path / "s.yml")])
    assert res.exit_code == 0 and yaml.safe_load((tmp_path / "s.yml").read_text())["frames"] == 8


def test_track_errors_name_the_source(runner, cli, small_video, tmp_path):
    """A frame of another size and a first focal length that cannot be self-calibrated name the frames / the video;
    --zoom beyond a zoom table with --extrapolate says that a distortion per zoom is not extrapolated (it said to
    give --zoom, which was given)."""
    import cv2

    from tests.conftest import ROOT

    cap = cv2.VideoCapture(str(small_video))
    frames = [cap.read()[1] for _ in range(3)]
    cap.release()
    (tmp_path / "mixed").mkdir()
    for k, frame in enumerate(frames[:2] + [cv2.resize(frames[2], (210, 150))]):
        cv2.imwrite(str(tmp_path / "mixed" / f"{k}.png"), frame)
    res = runner.invoke(cli, ["track", str(tmp_path / "mixed"), "--focal", "230", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and f"{tmp_path / 'mixed'}: frame 2 is 210x150" in res.stderr, res.stderr
    res = runner.invoke(cli, ["track", str(tmp_path / "mixed" / "0.png"), "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and f"{tmp_path / 'mixed' / '0.png'}: the first frame's focal length could not be" \
        in res.stderr, res.stderr
    model = ROOT / "tests" / "regression" / "inputs" / "selfcal_model.yaml"
    res = runner.invoke(cli, ["track", str(small_video), "--intrinsics", str(model), "--zoom", "1.5",
                              "--extrapolate", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and "extrapolation cannot be used with a zoom table's distortion" in res.stderr
    assert "selfcal_model.yaml" in res.stderr and "(--zoom)" not in res.stderr, res.stderr


@pytest.mark.parametrize("bad, match", [({"fps": 0}, "fps must be a positive"),
                                        ({"head_errors": (1.0, 0.0)}, "head_errors must be .* radians"),
                                        ({"head_error_se": (0.001, -0.001)}, r"head_error_se must be .*\[0, ")])
def test_track_library_boundary_has_the_clis_limits(small_video, tmp_path, bad, match):
    """fps=0 was taken as the video's (the CLI refuses it), head errors of 1 rad (57 deg: degrees passed as radians)
    were applied while model files stop at 10 deg."""
    from ptzcal.errors import InputError
    from ptzcal.tracking import TrackOutputs, run_track, track

    with pytest.raises(InputError, match=match):
        next(track(str(small_video), focal_px=230, start_tilt_deg=10, **bad))
    with pytest.raises(InputError, match=match):
        run_track(str(small_video), TrackOutputs(csv=str(tmp_path / "t.csv")), focal_px=230, start_tilt_deg=10,
                  **bad)
    assert not (tmp_path / "t.csv").exists()


def test_track_a_frames_folder_skips_what_is_not_an_image(runner, cli, small_video, tmp_path):
    """A README.txt and a subfolder next to the frames are not frames (they were refused: "is a folder, not an
    image file"); a folder without images is "no frames found"."""
    import cv2

    cap = cv2.VideoCapture(str(small_video))
    for k in range(4):
        cv2.imwrite(str(tmp_path / f"{k}.png"), cap.read()[1])
    cap.release()
    (tmp_path / "README.txt").write_text("frames of camera 3\n")
    (tmp_path / "sub").mkdir()
    res = runner.invoke(cli, ["track", str(tmp_path), "--focal", "230", "-o", str(tmp_path / "sub" / "t.csv")])
    assert res.exit_code == 0, res.output
    assert yaml.safe_load(res.stdout)["frames"] == 4
    res = runner.invoke(cli, ["track", str(tmp_path / "sub"), "--focal", "230", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and "no frames found" in res.stderr, res.output


@pytest.mark.parametrize("args, named", [(["-o", "-"], "standard output"), (["-o", "a.json"], "CSV"),
                                         (["-o", "a.csv", "--plot", "p.jpg"], "PNG")])
def test_track_outputs_are_named_for_their_format(runner, cli, small_video, tmp_path, monkeypatch, args, named):
    """-o - wrote a file named "-", -o a.json a CSV, --plot p.jpg a PNG: usage errors naming the option, nothing
    written."""
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(cli, ["track", str(small_video), "--focal", "230"] + args)
    assert res.exit_code == 2 and named in res.stderr, res.output
    assert list(tmp_path.iterdir()) == []
