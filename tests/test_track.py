"""ptzcal.tracking on rendered videos of a real photograph (ptzcal.synth.video): accuracy against the truth, occluders,
cuts, keyframes and loop closure, the frame sources and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.synth.video import generated_trajectory, render_video, truth_rows
from ptzcal.tracking import Tracker, track
from tests.conftest import data_path

SIZE = (480, 270)
F0 = 420.0


@pytest.fixture(scope="module")
def photo():
    import cv2

    return cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))


def _trajectory(n=90, seed=3):
    return generated_trajectory(n, pan_amplitude_deg=6.0, tilt_amplitude_deg=2.0, focal0_px=F0, zoom_ratio=1.3,
                                seed=seed)


def _errors(results, traj):
    pan = np.array([r.pan_deg for r in results]) - traj["pan_deg"]
    tilt = np.array([r.tilt_deg for r in results]) - traj["tilt_deg"]
    focal = np.array([r.focal_px for r in results]) / traj["focal_px"] - 1
    return pan, tilt, focal


@pytest.fixture(scope="module")
def clean(photo):
    traj = _trajectory()
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90)]
    results = list(track(frames, focal_px=F0, start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0]))
    return traj, frames, results


def test_every_frame_within_the_targets(clean):
    traj, _, results = clean
    pan, tilt, focal = _errors(results, traj)
    err = np.maximum(np.abs(pan), np.abs(tilt))
    # issue 17's targets: per-frame median <= 0.02 deg, worst <= 0.1 deg, focal median <= 0.3 %
    assert np.median(err) <= 0.02 and err.max() <= 0.1, (np.median(err), err.max())
    assert np.median(np.abs(focal)) <= 0.003
    assert results[0].status == "keyframe" and all(r.status in ("tracked", "keyframe", "relocalized") for r in results)
    assert all(abs(r.roll_deg) < 0.1 for r in results)


def test_the_trajectory_returns_to_the_start_without_drift(clean):
    traj, _, results = clean
    pan, tilt, _ = _errors(results, traj)
    assert abs(traj["pan_deg"][-1] - traj["pan_deg"][0]) < 1e-9          # the generated path comes back
    assert max(abs(pan[-1]), abs(tilt[-1])) <= 0.05


def test_standard_errors_are_of_the_size_of_the_errors(clean):
    traj, _, results = clean
    pan, tilt, _ = _errors(results, traj)
    z = np.concatenate([pan[1:] / [r.pan_se_deg for r in results[1:]], tilt[1:] / [r.tilt_se_deg for r in results[1:]]])
    rms = float(np.sqrt(np.mean(z ** 2)))
    assert 0.2 < rms < 3.0, rms


def test_moving_occluders_do_not_move_the_estimate_beyond_its_standard_errors(photo, clean):
    traj, _, results = clean
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90, occluded=0.2, seed=5)]
    occluded = list(track(frames, focal_px=F0, start_pan_deg=traj["pan_deg"][0],
                          start_tilt_deg=traj["tilt_deg"][0]))
    assert all(r.status != "lost" for r in occluded)
    d = np.array([[a.pan_deg - b.pan_deg, a.tilt_deg - b.tilt_deg] for a, b in zip(occluded, results, strict=True)])
    se = np.array([[np.hypot(a.pan_se_deg, b.pan_se_deg), np.hypot(a.tilt_se_deg, b.tilt_se_deg)]
                   for a, b in zip(occluded, results, strict=True)])
    z = np.abs(d[1:]) / se[1:]
    assert np.median(z) < 1.5 and np.mean(z < 3) > 0.95, (np.median(z), np.mean(z < 3))
    pan, tilt, _ = _errors(occluded, traj)
    assert np.max(np.maximum(np.abs(pan), np.abs(tilt))) <= 0.1


def test_a_cut_is_lost_and_tracking_resumes_by_relocalization(photo):
    traj = _trajectory(70, seed=4)
    cut = (30, 38)
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90, cuts=(cut,))]
    results = list(track(frames, focal_px=F0, start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0]))
    status = [r.status for r in results]
    assert all(status[k] == "lost" for k in range(cut[0], cut[1] + 1)), status[cut[0]:cut[1] + 1]
    assert "lost" not in status[:cut[0]] and "lost" not in status[cut[1] + 2:]
    assert status[cut[1] + 1] in ("relocalized", "lost") and "relocalized" in status[cut[1] + 1:cut[1] + 3]
    lost = results[cut[0]]
    assert np.isnan(lost.pan_deg) and lost.inliers == 0 and lost.keyframe == -1
    pan, tilt, _ = _errors(results, traj)
    ok = np.array([s != "lost" for s in status])
    assert np.max(np.maximum(np.abs(pan[ok]), np.abs(tilt[ok]))) <= 0.1
    truth = truth_rows(traj, (cut,))
    assert [t["status"] == "lost" for t in truth] == [k in range(cut[0], cut[1] + 1) for k in range(70)]


def test_after_a_cut_at_the_edge_of_every_keyframe_tracking_resumes_at_once(photo):
    # panning and zooming in through a 15-frame cut with occluders: the first frame after the cut shares only about
    # 60 trackable corners with the last keyframe (fewer than a keyframe needs). It is relocalized against it, a new
    # keyframe is made there when it is at the keyframe's edge, and tracking goes on (it stayed lost to the end when
    # relocalization asked for 90). Since the relocalization also refines the SIFT keypoints it matched, the frame
    # has 140 inliers and is not at the edge: no keyframe needed there (tests/test_track_reloc.py).
    n, cut = 60, (25, 39)
    u = np.linspace(0, 1, n)
    traj = {"time_s": u * n / 30, "pan_deg": 24 * u, "tilt_deg": np.full(n, -3.0), "focal_px": F0 * 1.6 ** u}
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90, cuts=(cut,), occluded=0.2, seed=2)]
    results = list(track(frames, focal_px=F0, start_tilt_deg=-3.0))
    status = [r.status for r in results]
    assert [k for k, s in enumerate(status) if s == "lost"] == list(range(cut[0], cut[1] + 1)), status
    back = results[cut[1] + 1]
    assert back.status == "relocalized" and back.keyframe >= max(r.keyframe for r in results[:cut[0]])
    pan, tilt, _ = _errors(results, traj)
    err = np.maximum(np.abs(pan), np.abs(tilt))
    assert err[cut[1] + 1] <= 0.02 and np.max(err[cut[1] + 1:]) <= 0.1, err[cut[1] + 1:]


def test_coming_back_reuses_the_first_keyframe(photo):
    # out 25 deg and back: the return is fitted against keyframe 0 again (loop closure), not a new keyframe chain
    n = 80
    u = np.linspace(0, 1, n)
    traj = {"time_s": u * n / 30, "pan_deg": 25 * np.sin(np.pi * u) ** 2, "tilt_deg": np.full(n, -3.0),
            "focal_px": np.full(n, F0)}
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90)]
    results = list(track(frames, focal_px=F0, start_tilt_deg=-3.0))
    assert results[-1].keyframe == 0 and any(r.keyframe > 0 for r in results)
    assert "relocalized" in [r.status for r in results]
    pan, tilt, _ = _errors(results, traj)
    assert max(abs(pan[-1]), abs(tilt[-1])) <= 0.01


def test_frame_files_glob_and_list(tmp_path, clean):
    import cv2

    traj, frames, results = clean
    for k, f in enumerate(frames[:6]):
        cv2.imwrite(str(tmp_path / f"f{k:03d}.png"), f)
    by_glob = list(track(str(tmp_path / "f*.png"), focal_px=F0, start_pan_deg=traj["pan_deg"][0],
                         start_tilt_deg=traj["tilt_deg"][0]))
    by_list = list(track(sorted(tmp_path.glob("f*.png")), focal_px=F0, start_pan_deg=traj["pan_deg"][0],
                         start_tilt_deg=traj["tilt_deg"][0]))
    assert len(by_glob) == len(by_list) == 6
    for a, b in zip(by_glob, results[:6], strict=False):  # PNG is lossless: the same frames, the same answer
        assert a.pan_deg == pytest.approx(b.pan_deg, abs=1e-9) and a.focal_px == pytest.approx(b.focal_px, rel=1e-9)
    assert [r.time_s for r in by_list][:2] == [0.0, 1 / 30]


def test_refusals(tmp_path, clean):
    _, frames, _ = clean
    with pytest.raises(InputError, match="not both"):
        list(track(frames[:2], focal_px=F0, intrinsics=object()))
    with pytest.raises(InputError, match="not found"):
        list(track(str(tmp_path / "missing.mp4"), focal_px=F0))
    bad = tmp_path / "bad.mp4"
    bad.write_text("not a video")
    with pytest.raises(InputError, match="cannot read as a video"):
        list(track(str(bad), focal_px=F0))
    with pytest.raises(InputError, match="no frames match"):
        list(track(str(tmp_path / "*.png"), focal_px=F0))
    tracker = Tracker(F0)
    tracker.push(frames[0])
    with pytest.raises(InputError, match="frame 1 is 240x135, the first was 480x270"):
        tracker.push(frames[1][::2, ::2].copy())
    with pytest.raises(InputError, match="must be a uint8 image"):
        tracker.push(frames[1].astype(np.float32))


class _FakeCapture:
    """A cv2.VideoCapture stand-in: ``n`` frames, then the end (or an error at frame ``fail``)."""

    def __init__(self, n, fail=None):
        self.n, self.fail, self.read_count, self.released = n, fail, 0, False

    def read(self):
        if self.read_count == self.fail:
            raise RuntimeError("decoder broke")
        if self.read_count >= self.n:
            return False, None
        self.read_count += 1
        return True, np.full((4, 4), self.read_count, np.uint8)

    def release(self):
        self.released = True


def test_video_frames_are_read_ahead_by_a_thread_in_order_and_released():
    import threading

    from ptzcal.tracking import READ_AHEAD, _read_ahead

    cap = _FakeCapture(50)
    assert [int(f[0, 0]) for f in _read_ahead(cap)] == list(range(1, 51)) and cap.released
    cap = _FakeCapture(10_000)
    frames = _read_ahead(cap)
    assert int(next(frames)[0, 0]) == 1
    frames.close()                                   # the consumer stops early: the thread stops and releases
    assert cap.released and cap.read_count <= READ_AHEAD + 2
    assert not any(t.name == "ptzcal-video-reader" for t in threading.enumerate())
    with pytest.raises(RuntimeError, match="decoder broke"):
        list(_read_ahead(_FakeCapture(10, fail=3)))


def test_identical_frames_do_not_claim_a_zero_standard_error(clean):
    _, frames, _ = clean
    out = list(track([frames[0], frames[0].copy()], focal_px=F0))
    assert abs(out[1].pan_deg) < 1e-6 and out[1].rms_px < 1e-6      # a perfect match ...
    assert out[1].pan_se_deg > 1e-5 and out[1].focal_se_px > 1e-4    # ... still measured to LK's precision only


def test_the_first_focal_is_self_calibrated_when_not_given(clean):
    from ptzcal.tracking import SELFCAL_RELATIVE_SE, self_calibrate_first_focal

    traj, frames, _ = clean
    cal, held = self_calibrate_first_focal(iter(frames))
    assert len(held) == cal.frame + 1 and cal.rotation_deg > 1
    assert cal.focal_se_px <= SELFCAL_RELATIVE_SE * cal.focal_px
    assert abs(cal.focal_px - F0) <= max(3 * cal.focal_se_px, 1e-4 * F0), (cal, F0)
    results = list(track(frames, start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0]))
    assert len(results) == len(frames) and results[0].focal_px == cal.focal_px
    assert results[0].focal_se_px == pytest.approx(cal.focal_se_px)
    pan, tilt, focal = _errors(results, traj)
    err = np.maximum(np.abs(pan), np.abs(tilt))
    # issue 17's targets hold with the self-calibrated focal length too
    assert np.median(err) <= 0.02 and err.max() <= 0.1, (np.median(err), err.max())
    assert np.median(np.abs(focal)) <= 0.003


def test_a_camera_that_does_not_turn_cannot_self_calibrate(clean):
    from ptzcal.errors import DegenerateDataError

    _, frames, _ = clean
    with pytest.raises(DegenerateDataError, match="did not turn enough.*give --focal or --intrinsics"):
        list(track([frames[0]] * 12))


def test_a_distorted_lens_is_undistorted_with_the_intrinsics(photo):
    from ptzcal.geometry.camera import Intrinsics

    # a barrel-distorted lens (k1 -0.25: 4 px at the corners of 480x270) at a fixed zoom
    dist = (-0.25, 0.08, 0.0, 0.0)
    traj = generated_trajectory(50, pan_amplitude_deg=8.0, tilt_amplitude_deg=2.0, focal0_px=F0, zoom_ratio=1.0,
                                seed=3)
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90, distortion=dist)]
    cam = Intrinsics(fx=F0, fy=F0, ox=(SIZE[0] - 1) / 2, oy=(SIZE[1] - 1) / 2, distortion_model="plumb_bob",
                     distortion=dist)
    start = dict(start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0])
    results = list(track(frames, intrinsics=cam, **start))
    pan, tilt, focal = _errors(results, traj)
    err = np.maximum(np.abs(pan), np.abs(tilt))
    assert all(r.status != "lost" for r in results)
    assert np.median(err) <= 0.02 and err.max() <= 0.1, (np.median(err), err.max())
    assert np.median(np.abs(focal)) <= 0.003
    # the same frames as a pinhole camera: the distortion is not a rotation (frames lost, errors ~0.1 deg)
    pinhole = list(track(frames, focal_px=F0, **start))
    pan, tilt, _ = _errors(pinhole, traj)
    assert np.nanmax(np.maximum(np.abs(pan), np.abs(tilt))) > 10 * err.max() or any(r.status == "lost" for r in pinhole)


@pytest.fixture(scope="module")
def sweep(photo):
    from ptzcal.synth.video import sweep_trajectory

    # 120 deg of pan at a 30 deg field of view, zooming 1.2x, no return: 13 keyframes, each posed from the last
    traj = sweep_trajectory(240, pan_sweep_deg=120.0, focal0_px=900.0, zoom_ratio=1.2, tilt_amplitude_deg=2.0,
                            tilt0_deg=-3.0)
    return traj, [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90)]


def _sweep_errors(sweep, window):
    traj, frames = sweep
    tracker = Tracker(900.0, None, 0.0, -3.0, window_keyframes=window)
    results = [tracker.push(f) for f in frames]
    pan, tilt, _ = _errors(results, traj)
    se = np.array([[r.pan_se_deg, r.tilt_se_deg] for r in results[1:]])
    return np.maximum(np.abs(pan), np.abs(tilt)), np.c_[pan, tilt][1:] / se, tracker


def test_the_windowed_refinement_keeps_a_long_sweep_from_drifting(sweep):
    # without a loop closure the keyframe-to-keyframe errors add up: over the last 20 frames of the sweep the
    # refined track is 0.0007 deg off on average (median 0.0011 over the sweep), the keyframe chain
    # (window_keyframes=0) 0.0023 (median 0.0015)
    err, z, tracker = _sweep_errors(sweep, 6)
    assert len(tracker.keyframes) >= 10 and len(tracker.matches) > 2 * (len(tracker.keyframes) - 1)
    assert np.mean(err[-20:]) <= 0.0012 and np.median(err) <= 0.0013, (np.mean(err[-20:]), np.median(err))
    # and the standard errors, the keyframes' refined covariance included, are of the size of the errors (0.70 and
    # 0.79 RMS error / SE)
    rms = np.sqrt(np.mean(z ** 2, axis=0))
    assert np.all((rms > 0.5) & (rms < 1.3)), rms


def _shifted_pair(shift_px):
    """A crop of the photo and the same crop moved by ``shift_px`` (x, y), band-limited (Fourier phase shift: an
    exact sub-pixel translation), both 8-bit."""
    import cv2

    gray = cv2.cvtColor(cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg"))), cv2.COLOR_BGR2GRAY)
    crop = gray[300:660, 500:1140].astype(np.float64)
    ky, kx = np.fft.fftfreq(crop.shape[0])[:, None], np.fft.fftfreq(crop.shape[1])[None, :]
    moved = np.real(np.fft.ifft2(np.fft.fft2(crop) * np.exp(-2j * np.pi * (kx * shift_px[0] + ky * shift_px[1]))))
    return crop.astype(np.uint8), np.clip(np.rint(moved), 0, 255).astype(np.uint8)


def _measured_shift(gray1, gray2, H, smooth=False, dither=True):
    from ptzcal import matching
    from ptzcal.tracking import _lk_one_pass, _smoothed

    corners = matching.corners_for_tracking(gray1, 500)
    corners = corners[np.all((corners > 20) & (corners < np.array(gray1.shape[::-1]) - 20), axis=1)]
    if smooth:
        gray1, gray2 = _smoothed(gray1).copy(), _smoothed(gray2)
    x1, x2 = _lk_one_pass(gray1, gray2, H, corners, 0, dither=dither)
    return np.median(x2 - x1, axis=0)


def test_the_measuring_pass_keeps_a_tiny_shift_that_an_8_bit_warp_rounds_away():
    # a warp 0.004 px off a whole-pixel shift: rounded to 8 bits, the warped image is the unshifted one and the
    # 0.004 px are lost; dithered, they are measured
    g1, g2 = _shifted_pair((3.0, 2.0))
    H = np.array([[1.0, 0, 3.004], [0, 1.0, 2.0], [0, 0, 1.0]])
    rounded = _measured_shift(g1, g2, H, dither=False)
    dithered = _measured_shift(g1, g2, H, dither=True)
    assert abs(rounded[0] - 3.004) < 1e-6                     # the prediction, unchanged: the shift was lost
    assert abs(dithered[0] - 3.0) < 0.002, dithered


def test_the_measuring_pass_low_passes_against_the_bilinear_phase_error():
    # a warp at a phase of 0.2 px: bilinear interpolation of the sharp photo shifts its content by about 0.04 px,
    # the same at every corner; both images low-passed first, under 0.01 px
    g1, g2 = _shifted_pair((3.2, 2.0))
    H = np.array([[1.0, 0, 3.204], [0, 1.0, 2.0], [0, 0, 1.0]])
    sharp = _measured_shift(g1, g2, H)
    smooth = _measured_shift(g1, g2, H, smooth=True)
    assert abs(sharp[0] - 3.2) > 0.02, sharp
    assert abs(smooth[0] - 3.2) < 0.01 and abs(smooth[1] - 2.0) < 0.005, smooth


def _compressed_sweep_z(photo, folder, size, n_frames, focal_px, tilts):
    """RMS error / SE of pan and tilt over sweeps of 100 deg rendered through MPEG-4 (ptzcal synth video's writer:
    each frame's scene moved by a smooth field of 0.01-0.03 px) and tracked from the files, one per start tilt."""
    from ptzcal.io.track_csv import read_track_csv
    from ptzcal.synth.video import write_video
    from ptzcal.tracking import open_frames

    z = []
    for tilt0 in tilts:
        video, truth_csv = folder / f"sweep{tilt0}.mp4", folder / f"sweep{tilt0}.csv"
        write_video(photo, str(video), str(truth_csv), size=size, n_frames=n_frames, pan_sweep_deg=100.0,
                    tilt_amplitude_deg=2.0, zoom_ratio=1.3, focal_px=focal_px, tilt0_deg=tilt0)
        truth = read_track_csv(str(truth_csv))
        tracker = Tracker(truth[0]["focal_px"], None, truth[0]["pan_deg"], truth[0]["tilt_deg"])
        results = [tracker.push(f) for f in open_frames(str(video), gray=True)[0]]
        assert len(tracker.keyframes) >= 8 and all(r.status != "lost" for r in results)
        err = np.array([[r.pan_deg - t["pan_deg"], r.tilt_deg - t["tilt_deg"]]
                        for r, t in zip(results, truth, strict=True)])
        se = np.array([[r.pan_se_deg, r.tilt_se_deg] for r in results])
        z.append(err[1:] / se[1:])
    return float(np.sqrt(np.mean(np.concatenate(z) ** 2)))


def test_standard_errors_cover_a_small_compressed_sweep(photo, tmp_path):
    # the keyframe links of a sweep without return add up the frames' codec fields: three 480x270 sweeps at
    # 800 px (9 keyframes each), pooled RMS error / SE 3.3 (4.3, 2.3, 3.1) with only the common 0.005 px shift
    # in the covariance, 1.3 (1.6, 1.3, 1.0) with each keyframe pair's error field (keyframe_window.field_columns)
    rms = _compressed_sweep_z(photo, tmp_path, (480, 270), 300, 800.0, (-5.0, -2.0, 0.0))
    assert 0.67 < rms < 1.6, rms


@pytest.mark.slow
def test_standard_errors_cover_a_compressed_sweep(photo, tmp_path):
    # two 640x360 sweeps at 1100 px: pooled 2.8 (3.6 and 1.5) before, 1.1 (1.4 and 0.8) with the error field
    rms = _compressed_sweep_z(photo, tmp_path, (640, 360), 400, 1100.0, (-5.0, -2.0))
    assert 0.67 < rms < 1.5, rms
