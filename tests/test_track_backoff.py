"""The back-off of relocalization while ``ptzcal track`` is lost (docs/track.md, "Lost and relocalized"): which lost
frames are tried, and a long loss found again within the stated number of frames with the truth's pose."""

from __future__ import annotations

import numpy as np
import pytest

import ptzcal.tracking as tracking
from ptzcal.io.track_csv import read_track_csv
from ptzcal.synth.video import render_video, write_video
from ptzcal.tracking import RELOCALIZE_EVERY_FRAME, RELOCALIZE_MAX_GAP, Tracker, relocalization_schedule, track
from tests.conftest import data_path


@pytest.fixture(scope="module")
def photo():
    import cv2

    return cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))


@pytest.fixture(scope="module")
def other():
    import cv2

    return cv2.imread(str(data_path("alcatraz-pair", "alcatraz1.jpg")))


def test_the_schedule_tries_the_first_lost_frames_then_every_2nd_4th_up_to_every_8th():
    assert (RELOCALIZE_EVERY_FRAME, RELOCALIZE_MAX_GAP) == (4, 8)            # what docs/track.md states
    tried = relocalization_schedule(60)
    assert tried == [0, 1, 2, 3, 5, 9, 17, 25, 33, 41, 49, 57]
    # a return at any lost frame of the run is tried at most RELOCALIZE_MAX_GAP - 1 frames late
    late = [min(i for i in relocalization_schedule(200) if i >= k) - k for k in range(150)]
    assert max(late) == RELOCALIZE_MAX_GAP - 1


def _spied(tracker, monkeypatch):
    """The frame indices at which ``tracker`` tries a relocalization."""
    tried = []
    relocalize = tracker._relocalize

    def spy(gray, k, t):
        tried.append(k)
        return relocalize(gray, k, t)

    monkeypatch.setattr(tracker, "_relocalize", spy)
    return tried


def _still_frames(photo, other, n_before, n_lost, size=(480, 270)):
    """``n_before`` frames of a slow pan over ``photo``, then ``n_lost`` identical frames of ``other`` (a camera
    pointed elsewhere: no scene change between them)."""
    traj = {"time_s": np.arange(n_before) / 30, "pan_deg": np.linspace(0, 1, n_before), "tilt_deg": np.zeros(n_before),
            "focal_px": np.full(n_before, 420.0)}
    frames = [f for _, f in render_video(photo, traj, size, jpeg_quality=90)]
    elsewhere = next(render_video(other, {k: v[:1] for k, v in traj.items()}, size, jpeg_quality=90))[1]
    return frames + [elsewhere] * n_lost


def test_a_tracker_pointed_elsewhere_tries_only_the_scheduled_frames_and_reports_all_lost(photo, other,
                                                                                           monkeypatch):
    n_before, n_lost = 10, 40
    tracker = Tracker(420.0)
    tried = _spied(tracker, monkeypatch)
    status = [tracker.push(f).status for f in _still_frames(photo, other, n_before, n_lost)]
    assert status[n_before:] == ["lost"] * n_lost and "lost" not in status[:n_before]
    # the first lost frame is tried by the failed track itself plus relocalization; the rest as scheduled
    assert tried == [n_before + i for i in relocalization_schedule(n_lost)], tried


def test_a_scene_change_while_lost_is_tried_off_the_schedule(photo, other, monkeypatch):
    n_before, n_lost = 10, 30
    frames = _still_frames(photo, other, n_before, n_lost)
    flipped = n_before + 12                                    # not a scheduled one (9, 17)
    frames[flipped] = np.ascontiguousarray(frames[flipped][::-1])   # another view of the other scene
    tracker = Tracker(420.0)
    tried = _spied(tracker, monkeypatch)
    status = [tracker.push(f).status for f in frames]
    assert status[n_before:] == ["lost"] * n_lost
    # the flipped frame differs from the one before it, and the frame after it from the flipped one
    scheduled = [n_before + i for i in relocalization_schedule(n_lost)]
    assert tried == sorted(scheduled + [flipped, flipped + 1]), tried


@pytest.fixture(scope="module")
def long_loss(photo, tmp_path_factory):
    """A 480x270 render of 260 frames whose frames 40..219 show another scene (180 frames lost), its truth CSV."""
    folder = tmp_path_factory.mktemp("long_loss")
    video, truth = folder / "v.mp4", folder / "truth.csv"
    write_video(photo, str(video), str(truth), size=(480, 270), n_frames=260, seed=2, focal_px=420.0,
                pan_amplitude_deg=15.0, cuts=((40, 219),))
    return str(video), read_track_csv(str(truth)), (40, 219)


def _first_back(results, truth, cut):
    """The first frame after the cut that is not lost, and its pan/tilt error (deg) and focal error (relative)
    against the truth; every frame before it from the cut's start is lost, none before the cut."""
    status = [r.status for r in results]
    back = next(k for k in range(cut[1] + 1, len(status)) if status[k] != "lost")
    assert [k for k, s in enumerate(status[:back]) if s == "lost"] == list(range(cut[0], back)), status
    assert status[back] == "relocalized" and "lost" not in status[back:], status[back:]
    r, t = results[back], truth[back]
    err = max(abs(r.pan_deg - t["pan_deg"]), abs(r.tilt_deg - t["tilt_deg"]))
    return back, err, abs(r.focal_px / t["focal_px"] - 1)


def _tracked(video, truth):
    return list(track(video, focal_px=420.0, start_pan_deg=truth[0]["pan_deg"], start_tilt_deg=truth[0]["tilt_deg"]))


def test_after_a_long_loss_the_cut_back_is_relocalized_on_its_first_frame(long_loss):
    video, truth, cut = long_loss
    back, err, focal = _first_back(_tracked(video, truth), truth, cut)
    assert back == cut[1] + 1 and err <= 0.02 and focal <= 0.003, (back, err, focal)


def test_after_a_long_loss_without_a_scene_change_the_return_is_found_on_the_schedule(long_loss, monkeypatch):
    # no scene change is ever seen (a slow pan back would not show one): the return is found at the next scheduled
    # attempt, here the cut's 180 lost frames end between attempts 177 and 185: 5 frames late (at most 7)
    monkeypatch.setattr(tracking, "SCENE_CHANGE_NCC", -2.0)
    video, truth, cut = long_loss
    n_cut = cut[1] - cut[0] + 1
    expected = cut[0] + min(i for i in relocalization_schedule(2 * n_cut) if i >= n_cut)
    assert expected - (cut[1] + 1) == 5
    back, err, focal = _first_back(_tracked(video, truth), truth, cut)
    assert back == expected and err <= 0.02 and focal <= 0.003, (back, err, focal)
