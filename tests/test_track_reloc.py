"""Relocalization of ptzcal.tracking after a cut (the camera zoomed and turned meanwhile) on seeded rendered videos,
against the truth CSV; and the guards that refuse a wrong relocalization (another scene, a homography that is not a
rotation and zoom of the keyframe)."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.io.track_csv import read_track_csv
from ptzcal.synth.video import generated_trajectory, render_video, write_video
from ptzcal.tracking import _K, Tracker, _homogeneous, track
from tests.conftest import data_path


@pytest.fixture(scope="module")
def photo():
    import cv2

    return cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))


def _errors(results, truth):
    """max(|pan error|, |tilt error|) (deg) and |focal error| (relative) per frame, nan where lost."""
    err = np.array([max(abs(r.pan_deg - t["pan_deg"]), abs(r.tilt_deg - t["tilt_deg"])) for r, t in
                    zip(results, truth, strict=True)])
    focal = np.array([abs(r.focal_px / t["focal_px"] - 1) for r, t in zip(results, truth, strict=True)])
    return err, focal


@pytest.mark.parametrize("seed", [1, 9])
def test_after_a_cut_through_which_the_camera_zoomed_the_first_frame_back_is_relocalized(photo, tmp_path, seed):
    # the quick benchmark's video (seed 1): during the cut (frames 90..104) the camera zooms 1.32x and pans 18 deg
    # (seed 9: 3 deg); the nearest keyframe is 1.54x wider. ORB found 1-11 correct matches against it and the
    # tracker stayed lost for 18 frames after the cut (seed 9: 30); it must come back on the first frame after the
    # cut, with the truth's pose
    cut = (90, 104)
    video, truth_csv = tmp_path / "v.mp4", tmp_path / "truth.csv"
    write_video(photo, str(video), str(truth_csv), size=(640, 360), n_frames=150, seed=seed, focal_px=550.0,
                occluded=0.2, cuts=(cut,))
    truth = read_track_csv(str(truth_csv))
    before, back = truth[cut[0] - 1], truth[cut[1] + 1]
    assert back["focal_px"] / before["focal_px"] > 1.3
    results = list(track(str(video), focal_px=550.0, start_pan_deg=truth[0]["pan_deg"],
                         start_tilt_deg=truth[0]["tilt_deg"]))
    status = [r.status for r in results]
    # the other scene is lost, every frame of it, and nothing else is
    assert [k for k, s in enumerate(status) if s == "lost"] == list(range(cut[0], cut[1] + 1)), status
    assert status[cut[1] + 1] == "relocalized"
    err, focal = _errors(results, truth)
    assert err[cut[1] + 1] <= 0.02 and focal[cut[1] + 1] <= 0.003, (err[cut[1] + 1], focal[cut[1] + 1])
    after = slice(cut[1] + 1, None)
    assert np.median(err[after]) <= 0.02 and np.max(err[after]) <= 0.1, err[after]
    assert np.median(focal[after]) <= 0.003


def test_a_cut_to_another_photograph_is_lost_and_the_camera_is_found_when_it_comes_back(photo):
    import cv2

    other = cv2.imread(str(data_path("alcatraz-pair", "alcatraz1.jpg")))
    n, cut = 70, (25, 44)
    u = np.linspace(0, 1, n)
    # pans 12 deg and zooms 1.5x through the cut: the scene cut to has windows and walls as well
    traj = {"time_s": u * n / 30, "pan_deg": 12 * np.clip((u - 0.3) / 0.35, 0, 1), "tilt_deg": np.full(n, -3.0),
            "focal_px": 420.0 * 1.5 ** np.clip((u - 0.3) / 0.35, 0, 1)}
    size = (480, 270)
    frames = [f for _, f in render_video(photo, traj, size, jpeg_quality=90)]
    elsewhere = [f for _, f in render_video(other, traj, size, jpeg_quality=90)]
    frames[cut[0]:cut[1] + 1] = elsewhere[cut[0]:cut[1] + 1]
    results = list(track(frames, focal_px=420.0, start_tilt_deg=-3.0))
    _relocalized_at_once(results, traj, cut)


def _relocalized_at_once(results, traj, cut):
    """The cut, and only the cut, is lost; the first frame after it is relocalized within 0.02 deg, the rest
    within 0.1 deg of the trajectory ``traj``."""
    status = [r.status for r in results]
    assert [k for k, s in enumerate(status) if s == "lost"] == list(range(cut[0], cut[1] + 1)), status
    assert status[cut[1] + 1] == "relocalized"
    pan = np.array([r.pan_deg for r in results]) - traj["pan_deg"]
    tilt = np.array([r.tilt_deg for r in results]) - traj["tilt_deg"]
    err = np.maximum(np.abs(pan), np.abs(tilt))[cut[1] + 1:]
    assert err[0] <= 0.02 and err.max() <= 0.1, err


def _tracker_with_a_keyframe(photo):
    traj = {"time_s": np.zeros(1), "pan_deg": np.zeros(1), "tilt_deg": np.zeros(1), "focal_px": np.full(1, 420.0)}
    frame = next(render_video(photo, traj, (480, 270), jpeg_quality=None))[1]
    tracker = Tracker(420.0)
    tracker.push(frame)
    return tracker, tracker.keyframes[0]


def _matches(H, n=200, seed=0):
    rng = np.random.default_rng(seed)
    x1 = rng.uniform([40, 40], [440, 230], (n, 2))
    x2 = _homogeneous(x1) @ H.T
    return x1, x2[:, :2] / x2[:, 2:3]


def test_a_homography_that_is_not_a_rotation_and_zoom_of_the_keyframe_is_refused(photo):
    from ptzcal.geometry.rotations import base_from_camera

    tracker, kf = _tracker_with_a_keyframe(photo)
    c = tracker.cw
    R = base_from_camera(np.radians(4.0), np.radians(-2.0)).T           # keyframe camera -> frame camera
    f = 1.5 * kf.focal_px
    H = _K(f, c) @ R @ np.linalg.inv(_K(kf.focal_px, c))
    pose = tracker._pose_from_homography(kf, H / H[2, 2], *_matches(H))
    assert pose is not None
    assert np.allclose(pose[0], kf.B @ R.T, atol=1e-9) and abs(pose[1] / f - 1) < 1e-9
    # the same scene seen in a mirror (a horizontal flip about the centre): a homography, not a rotation
    flip = np.array([[-1.0, 0, 2 * c[0]], [0, 1, 0], [0, 0, 1]])
    assert tracker._pose_from_homography(kf, flip @ H, *_matches(flip @ H)) is None
    # a plane seen from another place (a general homography: shear and perspective)
    plane = H @ np.array([[1.0, 0.15, 0], [0.02, 1.0, 0], [4e-4, 1e-4, 1.0]])
    assert tracker._pose_from_homography(kf, plane, *_matches(plane)) is None
    # a zoom beyond what a relocalization accepts
    far = _K(5 * kf.focal_px, c) @ R @ np.linalg.inv(_K(kf.focal_px, c))
    assert tracker._pose_from_homography(kf, far, *_matches(far)) is None


def test_a_relocalizing_fit_that_left_the_homography_pose_or_sits_on_one_spot_is_refused(photo):
    from ptzcal.geometry.rotations import base_from_camera

    tracker, kf = _tracker_with_a_keyframe(photo)
    B = base_from_camera(np.radians(3.0), np.radians(1.0))
    pose = (B, 450.0)
    rng = np.random.default_rng(1)
    # the frame turned 3 deg right of the keyframe: it sees the keyframe's right 0.9 or so; inliers all over it
    spread = rng.uniform([100, 20], [460, 250], (200, 2))
    fit = {"B": B, "f": 450.0, "inliers": 200, "pts1": spread}
    none = np.zeros((0, 2))
    assert tracker._relocalization_holds(kf, fit, pose, none)
    assert not tracker._relocalization_holds(kf, {**fit, "inliers": 20}, pose, none)
    assert not tracker._relocalization_holds(kf, fit, (base_from_camera(np.radians(5.0), np.radians(1.0)), 450.0),
                                             none)
    assert not tracker._relocalization_holds(kf, fit, (B, 500.0), none)
    assert not tracker._relocalization_holds(kf, None, pose, none)
    # as many inliers, as good a fit, on one window 60 x 90 px (what the cut's mirrored scene matched)
    spot = rng.uniform([300, 100], [360, 190], (200, 2))
    assert not tracker._relocalization_holds(kf, {**fit, "pts1": spot}, pose, none)
    # ... which is enough when the frame sees only that part of the keyframe (at its edge, zoomed in 3.5x: within
    # what the homography guard accepts, so a case that reaches this guard)
    edge = base_from_camera(np.radians(33.0), np.radians(0.0))
    edge_pose = (edge, 1470.0)
    seen = tracker._visible_fraction(kf, *edge_pose)
    assert 0 < seen < 0.1, seen
    H = _K(1470.0, tracker.cw) @ edge.T @ kf.B @ np.linalg.inv(_K(kf.focal_px, tracker.cw))
    x = _homogeneous(kf.corners) @ H.T
    u = x[:, :2] / x[:, 2:3]
    inside = kf.corners[(x[:, 2] > 0) & np.all((u >= 0) & (u <= np.array(tracker.work_size) - 1), axis=1)]
    # its homography passes the rotation-and-zoom guard (exact matches at random points of the part seen)
    x1 = rng.uniform([0, 0], np.array(tracker.work_size) - 1, (4000, 2))
    x2 = _homogeneous(x1) @ H.T
    x2 = x2[:, :2] / x2[:, 2:3]
    in_frame = np.all((x2 >= 0) & (x2 <= np.array(tracker.work_size) - 1), axis=1)
    assert in_frame.sum() >= 30, in_frame.sum()
    reached = tracker._pose_from_homography(kf, H / H[2, 2], x1[in_frame], x2[in_frame])
    assert reached is not None and abs(reached[1] / 1470.0 - 1) < 1e-6
    assert tracker._relocalization_holds(kf, {**fit, "B": edge, "f": 1470.0, "pts1": inside}, edge_pose, none)


def test_after_a_zoomed_cut_a_small_video_is_relocalized_at_once(photo):
    # 480x270: after the cut (frames 60..74, zoom 1.37x, pan 20 deg) the right relocalization has 37 inliers at
    # 0.05 px; with 40 asked for (what a wrong ORB homography could reach) it stayed lost 4 frames more
    n, cut = 100, (60, 74)
    traj = generated_trajectory(n, focal0_px=420.0, seed=1, pan_amplitude_deg=20.0)
    frames = [f for _, f in render_video(photo, traj, (480, 270), jpeg_quality=90, cuts=(cut,), occluded=0.2, seed=1)]
    results = list(track(frames, focal_px=420.0, start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0]))
    _relocalized_at_once(results, traj, cut)


def test_occluders_the_keyframe_captured_do_not_relocalize_a_cut(photo, monkeypatch):
    # 1280x720, moving occluders on 20 % of the frame, another scene from frame 100: the occluders keyframe 2 holds
    # are still in view, spread over the frame (the second-moment test passes), and matched as a rotation of it
    # 1.1 deg off the truth, then tracked on. They fill few of the keyframe's cells (0.07; right ones 0.22-0.98)
    import itertools

    import ptzcal.tracking as tracking

    traj = generated_trajectory(500, 30.0, 20.0, 5.0, -5.0, 1100.0, 1.6, 1)
    frames = [f for _, f in itertools.islice(render_video(photo, traj, (1280, 720), occluded=0.2, jpeg_quality=90,
                                                          seed=1, cuts=((100, 399),)), 106)]

    def tracked(fill):
        monkeypatch.setattr(tracking, "RELOCALIZE_FILL", fill)
        tracker = Tracker(1100.0, start_tilt_deg=-5.0)
        return [tracker.push(f) for f in frames]

    results = tracked(tracking.RELOCALIZE_FILL)
    assert [k for k, r in enumerate(results) if r.status == "lost"] == list(range(100, 106))
    # without the fill test the cut is taken for the scene (what the guard is for)
    wrong = [r for r in tracked(0.0)[100:] if r.status != "lost"]
    assert wrong and abs(wrong[0].pan_deg - traj["pan_deg"][wrong[0].frame]) > 0.5
