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


def _synth(runner, cli, photo, *extra):
    d = photo.parent
    return runner.invoke(cli, ["synth", "video", str(photo), "-o", str(d / "v.mp4"), "--truth", str(d / "t.csv"),
                               "--frames", "4", "--focal", "80", "--format", "json", *extra])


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
