"""ptzcal.tracking with a lens whose distortion changes with zoom (a selfcal model's zoom table: k1, k2 per step, 0
where the images did not see it), on seeded videos rendered through that lens at every frame's focal length, against
the truth; the first frame's distortion applied to every frame (what track did before) misses the targets there."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.model import PTZModel, ZoomStep, model_from_intrinsics
from ptzcal.synth.video import frame_distortions, generated_trajectory, render_video
from ptzcal.tracking import Tracker, ZoomDistortion, track
from tests.conftest import data_path

SIZE = (480, 270)
C = ((SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2)


def _model(steps=((0.0, 420.0, (-0.25, 0.08)), (1.0, 560.0, (-0.12, 0.03)), (2.0, 750.0, (0.0, 0.0)))):
    """Like a selfcal model: strong barrel distortion at the wide end, less in the middle, 0 (unseen) at tele."""
    return PTZModel(image_width=SIZE[0], image_height=SIZE[1], zoom_table=tuple(
        ZoomStep(z, f, f, *C, distortion_model="plumb_bob", distortion=(*k, 0.0, 0.0, 0.0)) for z, f, k in steps))


def _distortion_at(model, focal_px):
    """The model's distortion at the zoom whose fx is ``focal_px`` (root of the model's own fx(z): independent of
    the tracker's sampled inversion)."""
    from scipy.optimize import brentq

    lo, hi = model.zoom_range
    z = brentq(lambda z: float(model.evaluate(z)["fx"]) - focal_px, lo, hi, xtol=1e-12)
    return model.intrinsics_at(z).distortion


@pytest.fixture(scope="module")
def zooming():
    import cv2

    photo = cv2.imread(str(data_path("sf-pair", "San_Francisco_2315.jpg")))
    model = _model()
    # zooms 420 -> 672 px and back twice: k1 goes -0.25 -> about -0.08 and back
    traj = generated_trajectory(90, pan_amplitude_deg=6.0, tilt_amplitude_deg=2.0, focal0_px=420.0, zoom_ratio=1.6,
                                seed=3)
    lens = [_distortion_at(model, f) for f in traj["focal_px"]]
    frames = [f for _, f in render_video(photo, traj, SIZE, jpeg_quality=90, distortion=lens)]
    return model, traj, frames, photo


def _errors(results, traj):
    pan = np.array([r.pan_deg for r in results]) - traj["pan_deg"]
    tilt = np.array([r.tilt_deg for r in results]) - traj["tilt_deg"]
    return np.maximum(np.abs(pan), np.abs(tilt)), np.abs(np.array([r.focal_px for r in results]) / traj["focal_px"] - 1)


def test_each_frame_is_undistorted_at_its_own_focal_length(zooming):
    model, traj, frames, _ = zooming
    start = dict(start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0])
    intr = model.intrinsics_at(0.0)
    results = list(track(frames, intrinsics=intr, model=model, **start))
    err, focal = _errors(results, traj)
    assert all(r.status != "lost" for r in results)
    assert np.median(err) <= 0.005 and err.max() <= 0.02, (np.median(err), err.max())
    assert np.median(focal) <= 0.001, np.median(focal)
    # the first frame's distortion on every frame (the same intrinsics without the model): 10x the angle error,
    # and the focal length off by 2 % (the targets: median 0.02 deg, focal 0.3 %)
    fixed = list(track(frames, intrinsics=intr, **start))
    err_fixed, focal_fixed = _errors(fixed, traj)
    assert np.median(focal_fixed) > 0.003 and np.median(err_fixed) > 4 * np.median(err), (
        np.median(focal_fixed), np.median(err_fixed))


def test_the_maps_are_rebuilt_only_when_the_distortion_moves_a_pixel(zooming):
    model, traj, frames, photo = zooming
    tracker = Tracker(420.0, C, traj["pan_deg"][0], traj["tilt_deg"][0], lens=ZoomDistortion(model))
    for f in frames[:10]:
        tracker.push(f)
    assert 1 < tracker.remaps <= 10
    # at a fixed zoom: once
    still = {k: v[:10] if k != "focal_px" else np.full(10, 500.0) for k, v in traj.items()}
    lens = _distortion_at(model, 500.0)
    frames = [f for _, f in render_video(photo, still, SIZE, jpeg_quality=90, distortion=lens)]
    tracker = Tracker(500.0, C, still["pan_deg"][0], still["tilt_deg"][0], lens=ZoomDistortion(model))
    results = [tracker.push(f) for f in frames]
    assert tracker.remaps == 1 and all(r.status != "lost" for r in results)


def test_without_a_zoom_table_the_first_frames_distortion_is_used_as_before(zooming):
    model, traj, frames, _ = zooming
    intr = model.intrinsics_at(0.0)
    start = dict(start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0])
    plain = [r.row() for r in track(frames[:20], intrinsics=intr, **start)]
    for m in (model_from_intrinsics(intr), _model(steps=((0.0, 420.0, (-0.25, 0.08)),))):
        assert [r.row() for r in track(frames[:20], intrinsics=intr, model=m, **start)] == plain


def test_the_distortion_at_a_focal_length_is_the_tables_at_that_zoom():
    model = _model()
    lens = ZoomDistortion(model)
    for f in (420.0, 455.0, 560.0, 640.0, 749.0):
        assert np.allclose(lens.at(f), _distortion_at(model, f), atol=2e-5), f
    assert np.allclose(lens.at(300.0), model.zoom_table[0].distortion) and np.allclose(lens.at(900.0), 0)


def test_refusals():
    from ptzcal.errors import PtzcalWarning

    with pytest.warns(PtzcalWarning, match="rises and falls"):
        bumpy = _model(steps=((0.0, 420.0, (-0.2, 0.0)), (1.0, 600.0, (0, 0)), (2.0, 500.0, (0, 0))))
    with pytest.raises(InputError, match="not monotone"):
        ZoomDistortion(bumpy)
    with pytest.raises(InputError, match="2 steps"):
        ZoomDistortion(_model(steps=((0.0, 420.0, (-0.2, 0.0)),)))
    with pytest.raises(InputError, match="once"):
        Tracker(420.0, distortion=(-0.2, 0, 0, 0), lens=ZoomDistortion(_model()))
    # intrinsics whose distortion is not the table's at their fx
    from ptzcal.geometry.camera import Intrinsics

    other = Intrinsics(fx=420.0, fy=420.0, ox=C[0], oy=C[1], image_width=SIZE[0], image_height=SIZE[1],
                       distortion_model="plumb_bob", distortion=(-0.1, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="not the zoom table's"):
        next(track([np.zeros(SIZE[::-1], np.uint8)], intrinsics=other, model=_model()))
    with pytest.raises(InputError, match="first frame's focal length"):
        next(track([np.zeros(SIZE[::-1], np.uint8)], model=_model()))


def test_synth_video_checks_its_distortion_as_camera_files_do():
    from ptzcal.geometry.camera import MAX_DISTORTION

    assert frame_distortions(None, 3) is None
    assert frame_distortions([(-0.1, 0, 0, 0), (-0.2, 0, 0, 0)], 2)[1] == (-0.2, 0.0, 0.0, 0.0)
    # the one bound: check_distortion's (MAX_DISTORTION itself is accepted, as in a camera file)
    assert frame_distortions((MAX_DISTORTION, 0, 0, 0), 1)
    with pytest.raises(InputError, match="at most"):
        frame_distortions((2 * MAX_DISTORTION, 0, 0, 0), 1)
    with pytest.raises(InputError, match="4 or 5 coefficients"):
        frame_distortions((-0.2, 0.1), 1)
    with pytest.raises(InputError, match="frame 1: .*finite"):
        frame_distortions([(-0.1, 0, 0, 0), (np.nan, 0, 0, 0)], 2)
    with pytest.raises(InputError, match="one per frame"):
        frame_distortions([(-0.1, 0, 0, 0)] * 3, 2)


def test_track_with_a_zoom_table_model_through_the_cli(runner, cli, tmp_path, zooming):
    import json

    from ptzcal.io.camera_files import write_model
    from ptzcal.io.track_csv import read_track_csv
    from ptzcal.synth.video import write_video

    model, _, _, photo = zooming
    # a 40-frame zoom 420 -> 670 px through the lens of the model (the truth's distortion per frame)
    traj = generated_trajectory(40, pan_amplitude_deg=4.0, tilt_amplitude_deg=1.0, focal0_px=420.0, zoom_ratio=1.6,
                                seed=5)
    lens = [_distortion_at(model, f) for f in traj["focal_px"]]
    video, truth = tmp_path / "v.mp4", tmp_path / "truth.csv"
    summary = write_video(photo, str(video), str(truth), size=SIZE, n_frames=40, focal_px=420.0, zoom_ratio=1.6,
                          pan_amplitude_deg=4.0, tilt_amplitude_deg=1.0, seed=5, distortion=lens)
    assert summary["distortion"] == "per frame"
    path = tmp_path / "model.yaml"
    write_model(str(path), model)
    first = read_track_csv(str(truth))[0]
    args = ["track", str(video), "--intrinsics", str(path), "--zoom", "0", "--start-pan", repr(first["pan_deg"]),
            "--start-tilt", repr(first["tilt_deg"]), "--format", "json"]
    res = runner.invoke(cli, [*args, "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    used = json.loads(res.stdout)["distortion"]
    assert used["per_zoom"] == str(path) and used["table_focal_px"] == [420.0, 750.0]
    rows, truth_rows = read_track_csv(tmp_path / "t.csv"), read_track_csv(str(truth))
    err = [max(abs(r["pan_deg"] - t["pan_deg"]), abs(r["tilt_deg"] - t["tilt_deg"])) for r, t in
           zip(rows, truth_rows, strict=True)]
    focal = [abs(r["focal_px"] / t["focal_px"] - 1) for r, t in zip(rows, truth_rows, strict=True)]
    assert np.median(err) <= 0.005 and max(err) <= 0.02 and np.median(focal) <= 0.001, (np.median(err), max(err))


def test_after_a_cut_through_which_the_camera_zoomed_the_lens_of_the_new_zoom_is_used(zooming):
    # the quick benchmark's path (640x360, cut 90..104, the camera zooms 1.32x meanwhile) through a lens whose k1
    # goes -0.25 (550 px) -> -0.12 (730 px) -> 0 (950 px): the first frame back was undistorted at the last tracked
    # focal (k1 -0.16 there, -0.06 at the frame's): its SIFT keypoints are undistorted again at the homography's
    # focal and the frame at the fitted one; it is relocalized at once, with the truth's pose
    *_, photo = zooming
    size, c = (640, 360), (319.5, 179.5)
    model = PTZModel(image_width=size[0], image_height=size[1], zoom_table=tuple(
        ZoomStep(z, f, f, *c, distortion_model="plumb_bob", distortion=(*k, 0.0, 0.0, 0.0)) for z, f, k in (
            (0.0, 550.0, (-0.25, 0.08)), (1.0, 730.0, (-0.12, 0.03)), (2.0, 950.0, (0.0, 0.0)))))
    traj = generated_trajectory(150, focal0_px=550.0, seed=1)
    cut = (90, 104)
    lens = [_distortion_at(model, f) for f in traj["focal_px"]]
    frames = [f for _, f in render_video(photo, traj, size, jpeg_quality=90, distortion=lens, cuts=(cut,),
                                         occluded=0.2, seed=1)]
    results = list(track(frames, intrinsics=model.intrinsics_at(0.0), model=model,
                         start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0]))
    status = [r.status for r in results]
    assert [k for k, s in enumerate(status) if s == "lost"] == list(range(cut[0], cut[1] + 1)), status
    assert status[cut[1] + 1] == "relocalized"
    err, focal = _errors(results, traj)
    after = slice(cut[1] + 1, None)
    assert err[cut[1] + 1] <= 0.005 and np.max(err[after]) <= 0.02 and np.median(focal[after]) <= 0.001, (
        err[cut[1] + 1], np.max(err[after]))


def test_the_first_focal_length_carries_the_models_standard_error(zooming):
    model, traj, frames, _ = zooming
    intr = model.intrinsics_at(0.0)
    start = dict(start_pan_deg=traj["pan_deg"][0], start_tilt_deg=traj["tilt_deg"][0])
    # the reference intrinsics' error (no zoom table)
    plain = model_from_intrinsics(intr, standard_errors={"fx": 2.0})
    assert next(track(frames[:1], intrinsics=intr, model=plain, **start)).focal_se_px == pytest.approx(2.0)
    # the zoom table's, carried through its interpolation to the first frame's zoom
    from dataclasses import replace

    steps = tuple(replace(s, extra={"standard_errors": {"fx": 1.5 + s.zoom}}) for s in model.zoom_table)
    table = replace(model, zoom_table=steps)
    for z in (0.0, 0.4):
        at = table.intrinsics_at(z)
        want = table.standard_errors_at(z)["fx"]
        got = next(track(frames[:1], intrinsics=at, model=table, **start)).focal_se_px
        assert got == pytest.approx(want, rel=1e-3) and want > 1.0, (z, got, want)
    # nothing given: 0, as before
    assert next(track(frames[:1], intrinsics=intr, **start)).focal_se_px == 0.0
