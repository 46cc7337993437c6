"""ptzcal.synth.video at the Python boundary: the rules write_video checks before it renders anything."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.synth.video import write_video

PHOTO = np.random.default_rng(4).integers(0, 256, (120, 180, 3), dtype=np.uint8)


def test_write_video_refuses_an_odd_size_the_writer_would_change(tmp_path):
    with pytest.raises(InputError, match="320x180"):
        write_video(PHOTO, str(tmp_path / "v.mp4"), str(tmp_path / "t.csv"), size=(321, 181), n_frames=3,
                    focal_px=80.0)
    assert not list(tmp_path.iterdir())


def test_write_video_refuses_a_negative_seed_as_every_synth_generator_does(tmp_path):
    with pytest.raises(InputError, match="random seed"):
        write_video(PHOTO, str(tmp_path / "v.mp4"), str(tmp_path / "t.csv"), size=(64, 48), n_frames=3,
                    focal_px=80.0, seed=-1)
    assert not list(tmp_path.iterdir())


def test_write_video_refuses_a_cut_past_the_last_frame(tmp_path):
    with pytest.raises(InputError, match="40:50.*30 frames"):
        write_video(PHOTO, str(tmp_path / "v.mp4"), str(tmp_path / "t.csv"), size=(64, 48), n_frames=30,
                    focal_px=80.0, cuts=((40, 50),))
    assert not list(tmp_path.iterdir())


def test_mpeg4_fps_is_the_rate_opencvs_writer_stores(tmp_path):
    import cv2

    from ptzcal.synth.video import mpeg4_fps

    rng = np.random.default_rng(5)
    rates = [*10 ** rng.uniform(-3.5, 5, 24), 30.0, 29.97, 30000 / 1001, 0.0004, 65535.0, 65536.0, 6553.51]
    for fps in rates:
        writer = cv2.VideoWriter(str(tmp_path / "x.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), fps, (32, 32))
        if not writer.isOpened():
            with pytest.raises(InputError, match="MPEG-4 video cannot have"):
                mpeg4_fps(fps)
            continue
        writer.write(np.zeros((32, 32, 3), np.uint8))
        writer.release()
        cap = cv2.VideoCapture(str(tmp_path / "x.mp4"))
        assert mpeg4_fps(fps) == pytest.approx(cap.get(cv2.CAP_PROP_FPS), rel=1e-12), fps
        cap.release()
    with pytest.raises(InputError, match="fps must be a positive number"):
        mpeg4_fps(0.0)
