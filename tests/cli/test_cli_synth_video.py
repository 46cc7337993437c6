"""``ptzcal synth video``: what the video written holds (read back with cv2.VideoCapture) and the options it refuses."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.fixture
def photo(tmp_path):
    import cv2

    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur(rng.integers(0, 256, (240, 360, 3), dtype=np.uint8), (5, 5), 1.5)
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), img)
    return path


def _synth(runner, cli, photo, *extra, generated=("--frames", "4", "--focal", "80")):
    d = photo.parent
    return runner.invoke(cli, ["synth", "video", str(photo), "-o", str(d / "v.mp4"), "--truth", str(d / "t.csv"),
                               *generated, "--format", "json", *extra])


def _written_size(path) -> tuple[int, int]:
    import cv2

    cap = cv2.VideoCapture(str(path))
    ok, frame = cap.read()
    cap.release()
    assert ok
    return frame.shape[1], frame.shape[0]


def test_the_summary_states_the_size_written(runner, cli, photo):
    res = _synth(runner, cli, photo, "--image-size", "98x66")
    assert res.exit_code == 0, res.output
    assert tuple(json.loads(res.stdout)["image_size"]) == _written_size(photo.parent / "v.mp4") == (98, 66)


@pytest.mark.parametrize(("size", "nearest"), [("321x181", "320x180"), ("97x66", "96x66"), ("17x17", "16x16")])
def test_an_odd_size_the_writer_cannot_keep_is_refused_naming_the_nearest(runner, cli, photo, size, nearest):
    res = _synth(runner, cli, photo, "--image-size", size)
    assert res.exit_code == 2 and "--image-size" in res.stderr and size in res.stderr and nearest in res.stderr, \
        res.output
    assert not (photo.parent / "v.mp4").exists() and not (photo.parent / "t.csv").exists()


def test_a_negative_seed_is_a_usage_error_naming_the_option(runner, cli, photo):
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--seed", "-1")
    assert res.exit_code == 2 and "--seed" in res.stderr and "internal error" not in res.stderr, res.output
    assert not (photo.parent / "v.mp4").exists()


@pytest.fixture
def trajectory(tmp_path):
    path = tmp_path / "traj.txt"
    path.write_text("".join(f"{0.5 * k} {-5 + 0.1 * k} {90 + k}\n" for k in range(4)), encoding="utf-8")
    return path


@pytest.mark.parametrize("option", [("--focal", "300"), ("--zoom-ratio", "3"), ("--pan-amplitude", "50"),
                                    ("--tilt-amplitude", "2"), ("--start-tilt", "20"), ("--seed", "5")])
def test_a_generated_trajectory_option_with_trajectory_is_refused_naming_both(runner, cli, photo, trajectory, option):
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--trajectory", str(trajectory), *option, generated=())
    assert res.exit_code == 2 and option[0] in res.stderr and "--trajectory" in res.stderr, res.output
    assert not (photo.parent / "v.mp4").exists()


def test_the_seed_with_a_trajectory_draws_the_occluders(runner, cli, photo, trajectory):
    import cv2

    def first_frame(seed):
        res = runner.invoke(cli, ["synth", "video", str(photo), "-o", str(photo.parent / f"v{seed}.mp4"), "--truth",
                                  str(photo.parent / f"t{seed}.csv"), "--image-size", "64x48", "--trajectory",
                                  str(trajectory), "--step", "2", "--occluders", "0.3", "--seed", seed])
        assert res.exit_code == 0, res.output
        return cv2.VideoCapture(str(photo.parent / f"v{seed}.mp4")).read()[1]

    assert not np.array_equal(first_frame("1"), first_frame("2"))


@pytest.mark.parametrize("option", [("--focal-scale", "2"), ("--step", "3")])
def test_a_recorded_trajectory_option_without_trajectory_is_refused(runner, cli, photo, option):
    res = _synth(runner, cli, photo, "--image-size", "64x48", *option)
    assert res.exit_code == 2 and option[0] in res.stderr and "--trajectory" in res.stderr, res.output


def test_a_cut_past_the_last_frame_is_refused_naming_both(runner, cli, photo, trajectory):
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--cut", "3:5")
    assert res.exit_code == 2 and "--cut" in res.stderr and "3:5" in res.stderr and "4 frames" in res.stderr, \
        res.output
    # a recorded trajectory's frame count is known once it is read: 4 rows every 2 frames = 7 frames
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--trajectory", str(trajectory), "--step", "2", "--cut",
                 "6:7", generated=())
    assert res.exit_code == 1 and "6:7" in res.stderr and "7 frames" in res.stderr, res.output
    assert not (photo.parent / "v.mp4").exists()
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--cut", "2:3")
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("option", [("--start-tilt", "95"), ("--start-tilt", "90"), ("--tilt-amplitude", "100")])
def test_a_path_whose_tilt_reaches_the_pole_is_refused(runner, cli, photo, option):
    res = _synth(runner, cli, photo, "--image-size", "64x48", *option)
    assert res.exit_code == 1 and "tilt" in res.stderr and "90" in res.stderr, res.output
    assert not (photo.parent / "v.mp4").exists() and not (photo.parent / "t.csv").exists()


def test_a_recorded_path_at_the_pole_is_refused_naming_the_file(runner, cli, photo, tmp_path):
    path = tmp_path / "pole.txt"
    path.write_text("0 85 100\n1 90 100\n2 85 100\n", encoding="utf-8")
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--trajectory", str(path), generated=())
    assert res.exit_code == 1 and "pole.txt" in res.stderr and "frame 10" in res.stderr, res.output


def test_a_path_near_the_pole_is_written(runner, cli, photo):
    from ptzcal.io.track_csv import read_track_csv

    res = _synth(runner, cli, photo, "--image-size", "64x48", "--start-tilt", "85", "--tilt-amplitude", "1")
    assert res.exit_code == 0, res.output
    tilts = [r["tilt_deg"] for r in read_track_csv(photo.parent / "t.csv")]
    assert tilts[0] == 85.0 and max(tilts) < 90


@pytest.mark.parametrize(("fps", "nearest"), [("1e-9", "0.001"), ("70000", "65535"), ("6553.51", "6553.5")])
def test_a_frame_rate_the_writer_cannot_store_is_a_usage_error_naming_the_nearest(runner, cli, photo, fps, nearest):
    res = _synth(runner, cli, photo, "--image-size", "64x48", "--fps", fps)
    assert res.exit_code == 2 and "--fps" in res.stderr and nearest in res.stderr, res.output
    assert "cannot write" not in res.stderr and not (photo.parent / "v.mp4").exists()


def test_a_frame_rate_the_writer_rounds_is_stated_and_the_truth_follows_it(runner, cli, photo):
    import cv2

    from ptzcal.io.track_csv import read_track_csv

    res = _synth(runner, cli, photo, "--image-size", "64x48", "--fps", "12.3456")
    assert res.exit_code == 0, res.output
    assert "12.346 fps, not 12.3456" in res.stderr and json.loads(res.stdout)["fps"] == 12.346
    cap = cv2.VideoCapture(str(photo.parent / "v.mp4"))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(12.346, abs=1e-9)
    cap.release()
    assert read_track_csv(photo.parent / "t.csv")[3]["time_s"] == pytest.approx(3 / 12.346, abs=1e-9)
