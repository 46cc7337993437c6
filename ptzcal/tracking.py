"""Pan, tilt, roll and focal length of a PTZ camera in every frame of a video (``ptzcal track``).

Method (design section 9.4), built on the Lucas-Kanade machinery of :mod:`ptzcal.matching`:

- **Keyframes.** A keyframe keeps its gray image, corners at whole pixels spread over the frame, its pose
  ``B`` (camera-to-base rotation) and focal length, and (when needed) SIFT features. Every frame is fitted
  against the current keyframe, not the previous frame, so errors do not accumulate from frame to frame.
- **Prediction.** The pose and focal of the next frame are predicted by the last motion (constant angular rate
  and zoom rate); the keyframe-to-frame homography ``K_t B_t^T B_k K_k^-1`` of that prediction starts the
  Lucas-Kanade matching. What moves on its own (players, cars, people) is removed by the patch residual of
  Lucas-Kanade and by the robust fit (or by forward-backward checks and MAGSAC in the careful passes).
- **Fit.** Rotation (3 parameters about the prediction) and the frame's focal length (zoom) by Gauss-Newton
  with an analytic Jacobian on ``x_t - pi(K_t B_t^T B_k K_k^-1 x_k)``, reweighted by a soft-L1 loss, then on the
  inliers; covariance ``sigma^2 (J^T J)^-1`` plus the keyframe's own (4 x 4, base-frame rotation and log focal: a
  keyframe's roll error is a tilt error of a frame panned away from it), propagated to pan, tilt, roll and focal.
  An ordinary frame is matched by two forward Lucas-Kanade passes against the keyframe (the frame warped by the
  prediction, then by the first pass's pose: :meth:`Tracker._fit_fast`; the second, measuring pass on both images
  low-passed and warped with a dithered rounding, against the bilinear warp's phase error and the 8-bit rounding
  of tiny shifts, which are the same at every point and do not average out); a keyframe, a loop closure and a
  relocalization by the careful, forward-backward checked passes of :func:`ptzcal.matching.refine_correspondences`.
- **Windowed refinement.** A new keyframe is matched (careful passes, predicted by the poses) with up to
  ``MATCH_KEYFRAMES`` earlier keyframes that overlap it, both ways with the one it was posed from; then the last
  ``WINDOW_KEYFRAMES`` keyframes' rotations and focal lengths are refined jointly from every match that involves
  them, the older keyframes held and the first fixing the gauge
  (:func:`ptzcal.geometry.keyframe_window.refine_window`: a small bundle adjustment, soft-L1, analytic Jacobian),
  with their covariance (the held keyframes' included, and each keyframe pair's error field: a compressed video's
  frames carry a smooth displacement field of their own that no matching removes,
  :func:`ptzcal.geometry.keyframe_window.field_columns`; the careful fits count it too). A loop closure adds the
  matches between the keyframe left and the one come back to and refines again. The frames after are fitted
  against the refined keyframes.
- **Decoding** runs in a reader thread a few frames ahead (:func:`_read_ahead`), on the second core.
- **New keyframe** when fewer than ``KEYFRAME_FRACTION`` of the keyframe's corners are still tracked or the zoom
  changed by more than ``KEYFRAME_ZOOM``; before creating one, an **earlier keyframe** that sees the same
  directions at a similar zoom is tried first (loop closure: the estimate goes back to that keyframe's pose
  instead of drifting on; status ``relocalized``).
- **Lost and relocalized.** A frame with fewer than ``MIN_INLIERS`` inliers or an inlier RMS above
  ``MAX_RMS_PX`` (a cut, a fade to black, the lens covered) is reported ``lost`` with no pose, never as a jump.
  The following frames are matched by SIFT descriptors against the keyframes (nearest pose first; SIFT finds the
  same keypoints when the camera zoomed during a cut); when one matches as a rotation and zoom of it, with inliers
  spread over what the frame sees of it, tracking resumes from it (``relocalized``; a new keyframe there when
  the old one is barely in view). Relocalization backs off during a long loss: the first
  ``RELOCALIZE_EVERY_FRAME`` lost frames are tried, then every 2nd, 4th, ... ``RELOCALIZE_MAX_GAP``-th
  (:func:`relocalization_schedule`), and any frame whose scene changed from the previous one (a cut back).
- **A dark start.** The first keyframe is the first frame with ``MIN_INLIERS`` corners (a frame with fewer could
  never be tracked against); the frames before it (black, a fade-in) are ``lost``, the start angles are that
  frame's, and a PtzcalWarning names it. A video with no such frame is all lost, with a warning.

Angles are relative to the first frame, or absolute from ``start_pan_deg`` / ``start_tilt_deg`` (the head's
readings at the first frame): ``pan`` about the base's vertical axis (positive right), ``tilt`` up, ``roll`` about
the optical axis, as everywhere in ptzcal (docs/conventions.md). Tilt of the first frame matters: the head's
pan axis is vertical in the base frame, so a relative track assumes the first frame looks horizontally.

Example
-------
>>> import numpy as np, cv2
>>> from ptzcal.synth.video import generated_trajectory, render_video
>>> photo = cv2.GaussianBlur((np.random.default_rng(0).random((400, 600)) * 255).astype(np.uint8), (0, 0), 1.5)
>>> traj = generated_trajectory(12, pan_amplitude_deg=3.0, tilt_amplitude_deg=1.0, focal0_px=400.0, tilt0_deg=0.0)
>>> frames = [f for _, f in render_video(photo, traj, size=(320, 240), jpeg_quality=None)]
>>> out = list(track(frames, focal_px=400.0))
>>> err = max(abs(r.pan_deg - p) for r, p in zip(out, traj["pan_deg"]))
>>> bool(err < 0.05), out[0].status
(True, 'keyframe')
"""

from __future__ import annotations

import contextlib
import dataclasses
import glob
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .geometry.head import (
    as_head_errors,
    base_from_camera_of,
    head_readings,
    head_readings_jacobian,
    readings_covariance,
)
from .geometry.rotations import nearest_rotation

#: fewest inlier correspondences for a frame to count as tracked
MIN_INLIERS = 30
#: a new keyframe when fewer than this fraction of the keyframe's corners are in view, or the zoom changed more
KEYFRAME_FRACTION = 0.55
KEYFRAME_ZOOM = 1.25
#: corners per keyframe, and the relocalization budget (keyframes tried per lost frame)
KEYFRAME_CORNERS = 500
RELOCALIZE_TRIES = 3
#: relocalization matches SIFT features (at most this many per image, at the working resolution): SIFT finds its
#: keypoints at the scale of the image structure, ORB in a fixed pyramid from its finest level. After a cut
#: through which the camera zoomed 1.54x (the quick benchmark), ORB gave 1-11 correct matches of 180 against the
#: keyframe and the frames stayed lost for 18 frames; SIFT 60-160 correct of 350, in about 50 ms a frame
RELOCALIZE_FEATURES = 2000
#: a relocalization's homography must be a rotation and a zoom of at most this ratio from the keyframe
#: (:meth:`Tracker._pose_from_homography`), and the careful fit from it must stay within this angle (deg) and zoom
#: ratio of its pose (:meth:`Tracker._relocalization_holds`)
RELOCALIZE_MAX_ZOOM = 4.0
RELOCALIZE_AGREE_DEG = 1.0
RELOCALIZE_AGREE_ZOOM = 1.05
#: with a lens whose distortion changes with zoom, a lost frame's focal length is unknown: the MAGSAC threshold of
#: its SIFT matches is widened by what the distortion can move a point over the table, at most this (working px;
#: :meth:`Tracker._frame_points`)
RELOCALIZE_LENS_SLACK_PX = 12.0
#: ... and its inliers must spread over at least this fraction of the area of the keyframe the frame sees
#: (second-moment ellipses; :meth:`Tracker._relocalization_holds`)
RELOCALIZE_SPREAD = 0.25
#: ... and fill at least this fraction of the ``FILL_CELL_PX`` cells of the keyframe holding one of its points the
#: frame sees (:meth:`Tracker._fills`): right relocalizations filled 0.22 (1.54x zoom, 640x360), 0.24 (1.37x,
#: 480x270), 0.36-0.98; a 1280x720 render's occluders, moving across the cut and captured by the keyframe, 0.066
#: (61 inliers on two of them, spread enough for the ellipse test, 0.8 deg off)
RELOCALIZE_FILL = 0.12
FILL_CELL_PX = 32
#: a fit is accepted only when its inliers' RMS residual is at most this (working px): a right fit leaves tenths
#: of a pixel, a wrong one (another scene during a cut, a wrong ORB homography) several pixels, whatever its
#: inlier count (the inlier threshold follows the residuals' own spread)
MAX_RMS_PX = 1.0
#: a relocalization is accepted with this many inliers at least. The bar is lower than a tracked frame's keyframe
#: bar (3 MIN_INLIERS): after a cut the camera may have moved to the edge of every keyframe, and a new keyframe is
#: made at once from the relocalized frame. It was 40 while a wrong ORB homography could leave about MIN_INLIERS;
#: wrong relocalizations are refused by their geometry now (:meth:`Tracker._relocalization_holds`: the cut's
#: other scene gave 33-88 inliers), and after a 1.4x zoom through a cut at 480x270 the right one had 37 (0.05 px)
RELOCALIZE_MIN_INLIERS = MIN_INLIERS
#: back-off of relocalization while lost (:func:`relocalization_schedule`): a lost frame's attempt costs 50 ms
#: (190 ms at a load of 6; SIFT on the frame, then matching), so only the first ``RELOCALIZE_EVERY_FRAME`` lost
#: frames of a run are all tried, then every 2nd, 4th, ... up to every ``RELOCALIZE_MAX_GAP``-th: a return that no
#: scene change announces is found at most ``RELOCALIZE_MAX_GAP - 1`` frames late. A frame whose
#: 40 x 23 thumbnail correlates less than ``SCENE_CHANGE_NCC`` with the previous frame's (a cut back, a whip pan)
#: is tried as well: on the quick benchmark's path (seeds 1-10) consecutive frames correlate 0.80-1.0 (occluders,
#: zoom; within the cut 0.83-1.0), the return to the scene 0.27-0.70 (80 x 45: 0.71-1.0 against up to 0.67)
RELOCALIZE_EVERY_FRAME = 4
RELOCALIZE_MAX_GAP = 8
SCENE_CHANGE_NCC = 0.77
THUMBNAIL_SIZE = (40, 23)
#: frames between two looks for a better anchored keyframe (loop closure) while tracking
LOOP_CHECK_FRAMES = 10
#: soft-L1 scale of the per-frame fit (px) and the Lucas-Kanade passes of a careful fit (keyframes, loop closure,
#: relocalization: their pose anchors the frames after them)
LOSS_SCALE_PX = 0.5
PASSES = 2
#: an ordinary frame is matched by one forward Lucas-Kanade pass against its keyframe warped by the prediction
#: (bilinear warp, ``FAST_WINDOW`` px window, ``FAST_ITERATIONS`` iterations at most); its outliers are removed
#: by the robust fit, not by a backward pass
FAST_WINDOW = 11
FAST_ITERATIONS = 10
FAST_EPS_PX = 0.01
#: points whose Lucas-Kanade patch residual (mean absolute gray difference) exceeds this multiple of the median are
#: dropped: half-occluded corners, moving edges and JPEG-damaged patches (worst frame error 0.013 -> 0.003 deg)
LK_ERROR_CUT = 1.5
#: the per-point noise of the fit is taken as at least this (px): the Lucas-Kanade stopping step. Two identical
#: frames match with zero residuals, which would claim a zero standard error
SIGMA_FLOOR_PX = FAST_EPS_PX
#: the measuring (second) Lucas-Kanade pass works on both images low-passed by a Gaussian of this sigma (px): a
#: bilinear warp of a sharp image at a sub-pixel phase of 0.2 px shifts its content by 0.04 px (the
#: interpolation's phase error at high frequencies), the same way at every point of a frame and of a keyframe pair;
#: low-passed first, 0.004 px (seeded test)
SMOOTH_SIGMA_PX = 2.0
#: ... what is left of it, about this much (px per axis, RMS over sub-pixel phases on the sharp photo of the
#: seeded test), is the same for every point of a frame: a common shift that the per-point noise sigma^2 (J^T J)^-1
#: does not contain. It is added to each fit's covariance (and to each set of keyframe matches in the window)
COHERENT_PX = 0.005
#: Gauss-Newton iterations of the per-frame rotation + focal fit: robust (reweighted), then on the inliers
ROBUST_ITERATIONS, INLIER_ITERATIONS = 8, 3
#: pyramid levels of the first Lucas-Kanade pass when tracking (the prediction is within a few pixels) and when
#: relocalizing (a SIFT homography, within a few pixels too, but of a frame further away)
TRACK_LEVELS, RELOCALIZE_LEVELS = 1, 2
#: frames are tracked at this longer side (px) at most: at 1280x720 the Lucas-Kanade and warping work is 4x less,
#: and the per-frame error (a few 1e-4 deg) stays far below what a video needs
WORK_MAX_SIDE = 640
STATUSES = ("tracked", "keyframe", "lost", "relocalized")
#: windowed refinement: the last ``WINDOW_KEYFRAMES`` keyframes are refined jointly whenever one is added (and at a
#: loop closure), from their matches with each other and with the earlier keyframes they overlap: each new keyframe
#: is matched with up to ``MATCH_KEYFRAMES`` earlier ones that see ``MATCH_FRACTION`` of its corners at a zoom
#: ratio within ``MATCH_ZOOM`` (0 keyframes: no refinement, each keyframe posed by its one fit)
WINDOW_KEYFRAMES = 6
MATCH_KEYFRAMES = 4
MATCH_FRACTION = 0.2
MATCH_ZOOM = 1.6
#: a lens whose distortion changes with zoom (:class:`ZoomDistortion`): the undistortion maps are rebuilt for a
#: frame when the distortion at its focal length moves a point of the image border by more than this (working px)
#: from where the current maps take it (about 2 ms at 640x360; at a fixed zoom never). The zoom table is sampled
#: at ``ZOOM_SAMPLES`` zoom values to find the zoom of a focal length
REMAP_TOLERANCE_PX = 0.01
ZOOM_SAMPLES = 512
#: video frames decoded ahead of the tracker by the reader thread
READ_AHEAD = 8
#: self-calibration of the first focal length (no focal given): frames looked at at most, every how many frames
#: the pair (0, k) is fitted, the relative standard error that ends the search at once, and the largest accepted
#: when frame 0 leaves the view or the frames run out (a focal error e changes every angle by about e times the
#: angle turned: 0.05 % is 0.01 deg after 20 deg)
SELFCAL_MAX_FRAMES = 150
SELFCAL_EVERY = 5
SELFCAL_RELATIVE_SE = 0.0005
SELFCAL_MAX_RELATIVE_SE = 0.005
#: ... and a pair is only fitted when frame k has turned at least this far from frame 0 (a smaller rotation shows
#: no focal length, whatever a fit's standard error says: two identical frames fit any focal with zero residuals)
SELFCAL_MIN_ROTATION_DEG = 1.0


@dataclass
class FrameResult:
    """One frame's estimate: angles in degrees (``nan`` when lost), focal in pixels, standard errors, the number of
    inlier correspondences, their RMS residual (px), ``status`` (``tracked``, ``keyframe``, ``lost``,
    ``relocalized``), the keyframe it was fitted against (-1 when lost) and the estimated camera-to-base rotation
    ``base_from_camera`` (3, 3) the angles are read from (None when lost; with head errors not ``Ry Rx Rz`` of
    them)."""

    frame: int
    time_s: float
    pan_deg: float
    tilt_deg: float
    roll_deg: float
    focal_px: float
    pan_se_deg: float
    tilt_se_deg: float
    roll_se_deg: float
    focal_se_px: float
    inliers: int
    rms_px: float
    status: str
    keyframe: int = -1
    points: np.ndarray | None = field(default=None, repr=False)   # inlier pixels in this frame (for drawing)
    base_from_camera: np.ndarray | None = field(default=None, repr=False)
    head_errors: tuple[float, float] = field(default=(0.0, 0.0), repr=False)  # (δ, ρ) rad the readings are of

    def row(self) -> dict:
        """The CSV row (``ptzcal.io.track_csv.TRACK_COLUMNS``)."""
        from .io.track_csv import TRACK_COLUMNS

        return {k: getattr(self, k) for k in TRACK_COLUMNS}


class _JointCovariance:
    """The joint covariance (4 rows per keyframe, in order) of every keyframe's (base-frame rotation vector rad,
    log focal): ``m`` (4K, 4K), a view of a buffer that doubles when full (not reallocated per keyframe). The one
    copy of it: a keyframe's own covariance is its diagonal block (:attr:`Keyframe.cov`)."""

    def __init__(self):
        self._buffer = np.zeros((0, 0))
        self.m = self._buffer

    def grow(self, ref: int | None, own: np.ndarray) -> None:
        """Append a keyframe posed from keyframe ``ref`` (an error of ref moves it rigidly: ref's rows and
        columns, plus ``own`` on its block), or uncorrelated with the others with covariance ``own`` (ref None)."""
        n = len(self.m)
        if n + 4 > len(self._buffer):
            buffer = np.zeros((2 * n + 8, 2 * n + 8))
            buffer[:n, :n] = self.m
            self._buffer = buffer
        self.m = self._buffer[:n + 4, :n + 4]
        self.m[n:, :] = 0.0
        self.m[:, n:] = 0.0
        if ref is not None:
            r = slice(4 * ref, 4 * ref + 4)
            self.m[n:, :n], self.m[:n, n:] = self.m[r, :n], self.m[:n, r]
            own = own + self.m[r, r]
        self.m[n:, n:] = own

    def block(self, k: int) -> np.ndarray:
        return self.m[4 * k:4 * k + 4, 4 * k:4 * k + 4].copy()


@dataclass
class Keyframe:
    index: int
    frame: int
    gray: np.ndarray
    corners: np.ndarray
    B: np.ndarray
    focal_px: float
    joint: _JointCovariance = field(repr=False)

    @property
    def cov(self) -> np.ndarray:
        """(4, 4) covariance of (base-frame rotation vector rad, log focal): its block of the joint covariance."""
        return self.joint.block(self.index)


def angles_from_base(B: np.ndarray, head_errors=(0.0, 0.0)) -> tuple[float, float, float]:
    """Pan, tilt, roll (radians) of a camera-to-base rotation ``B = Ry(pan) Rx(tilt) Rz(roll)`` of the ideal head,
    or with ``head_errors`` (δ, ρ) the head's readings and the roll left over, ``B = Ry(pan) Rz(δ) Rx(tilt) Rz(ρ)
    Rz(roll)``: :func:`ptzcal.geometry.head.head_readings`."""
    pan, tilt, roll = head_readings(B, head_errors)
    return float(pan), float(tilt), float(roll)


def _zoom_within_limit(f: float, kf: Keyframe) -> bool:
    """A relocalization's focal ``f`` is finite and within ``RELOCALIZE_MAX_ZOOM`` of keyframe ``kf``'s (either way)."""
    return bool(np.isfinite(f) and 1 / RELOCALIZE_MAX_ZOOM <= f / kf.focal_px <= RELOCALIZE_MAX_ZOOM)


def _rotation_deg(R: np.ndarray) -> float:
    """The angle (degrees) of rotation ``R`` (3, 3): ``arccos((trace R - 1) / 2)``."""
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def _K(f: float, c: np.ndarray) -> np.ndarray:
    return np.array([[f, 0.0, c[0]], [0.0, f, c[1]], [0.0, 0.0, 1.0]])


class Tracker:
    """Frame-by-frame tracker (module docstring); :meth:`push` one frame at a time, get a :class:`FrameResult`.

    ``focal_px``: focal length of the first frame (square pixels); ``principal_point`` (default: the image centre);
    ``start_pan_deg``, ``start_tilt_deg``: the head's pose at the first frame (default 0, 0: angles relative to it).
    ``head_errors`` (tilt-axis error δ, base roll ρ, radians; :mod:`ptzcal.geometry.head`): the first frame is the
    real head's ``B(start; δ, ρ)`` and every frame's pan and tilt are the readings whose real-head rotation is the
    estimate, its roll what is left (0 for a perfect head model); the start angles must then be the head's
    readings. ``head_error_se`` (radians) adds the errors' uncertainty to the angles' standard errors.
    ``distortion``: OpenCV's coefficients of the lens (with ``focal_px`` and the principal point as K): every frame
    is undistorted (``cv2.remap`` at the working resolution) and tracked as an ideal pinhole camera; the first
    frame's distortion is applied to every frame (exact at a fixed zoom). ``lens``: a :class:`ZoomDistortion` (a
    PTZ model's zoom table) instead: each frame is undistorted with the distortion at its own focal length (the
    predicted one; the maps rebuilt when that moves a pixel by ``REMAP_TOLERANCE_PX``).
    """

    def __init__(self, focal_px: float, principal_point=None, start_pan_deg: float = 0.0,
                 start_tilt_deg: float = 0.0, fps: float = 30.0, focal_se_px: float = 0.0, distortion=None,
                 window_keyframes: int = WINDOW_KEYFRAMES, *, head_errors=(0.0, 0.0), head_error_se=(0.0, 0.0),
                 lens: ZoomDistortion | None = None):
        from .geometry.validate import as_finite, as_positive

        self.f0 = as_positive(focal_px, "focal_px", "pixels")
        if lens is not None and distortion is not None:
            raise InputError("give the lens distortion once: distortion (fixed) or lens (per zoom), not both")
        self.lens = lens if lens is not None and np.any(lens.coefficients != 0) else None   # none: a pinhole
        d = self.lens.at(self.f0) if self.lens is not None else (
            None if distortion is None else np.asarray(as_finite(distortion, "distortion"), float).ravel())
        self.distortion = d if self.lens is not None or (d is not None and np.any(d != 0)) else None
        self.maps = None                                        # working-resolution undistortion maps
        self.maps_for: tuple | None = None                      # (focal working px, coefficients) they undistort
        self.full_maps = None                                   # full-resolution ones (drawing), and theirs
        self.full_maps_for: tuple | None = None
        self.remaps = 0                                         # undistortion maps built
        self.cov0 = np.diag([0.0, 0.0, 0.0, (float(focal_se_px) / self.f0) ** 2])   # of the first keyframe
        self._joint = _JointCovariance()    # of every keyframe's (base rotation vector, log f)
        self._keyframe_smooth: tuple = (None, None)            # the current keyframe and its low-passed copy
        self.window = int(window_keyframes)
        self._smoothed_frame: tuple = (None, None)              # this push's frame and its low-passed copy
        self.matches: list = []                                 # KeyframeMatches between keyframes
        self.reloc_features: dict = {}                          # keyframe index -> its relocalization features
        self.c = None if principal_point is None else np.asarray(as_finite(principal_point, "principal point"), float)
        self.s = None                                           # full-resolution pixels per working pixel
        self.cw = None                                          # principal point in working pixels
        self.start = (np.radians(float(as_finite(start_pan_deg, "start pan"))),
                      np.radians(float(as_finite(start_tilt_deg, "start tilt"))))
        self.head_errors = as_head_errors(head_errors, "head errors")
        self.head_error_se = as_head_errors(head_error_se, "head errors' standard errors")
        self.B0 = base_from_camera_of(*self.start, self.head_errors)    # the real head's rotation at the readings
        self.fps = as_positive(fps, "fps")
        self.keyframes: list[Keyframe] = []
        self.current: Keyframe | None = None
        self.history: list[tuple[np.ndarray, float]] = []    # last good (B, f), most recent last
        self.n = 0
        self.lost_run = 0
        self.next_try = 0                                       # lost frame of the run to try next, and its gap
        self.try_gap = 1
        self.thumbnail = None                                   # the previous lost frame's (scene changes)
        self.last_loop_check = 0

    # ------------------------------------------------------------------------------------------ public
    def push(self, image: np.ndarray, time_s: float | None = None) -> FrameResult:
        """Estimate the pose of the next frame (gray or BGR uint8 array)."""
        gray = self._working(_gray(image, self.n))
        self._smoothed_frame = (None, None)
        k, self.n = self.n, self.n + 1
        t = k / self.fps if time_s is None else float(time_s)
        if self.current is None:
            return self._first_keyframe(gray, k, t)
        out = self._track(gray, k, t) if self.lost_run == 0 else None
        if out is None and self._relocalization_due(gray):
            out = self._relocalize(gray, k, t)
        if out is None:
            self.lost_run += 1
            nan = float("nan")
            return FrameResult(k, t, nan, nan, nan, nan, nan, nan, nan, nan, 0, nan, "lost")
        self.lost_run, self.next_try, self.try_gap, self.thumbnail = 0, 0, 1, None
        return out

    # ------------------------------------------------------------------------------------------ steps
    def _first_keyframe(self, gray, k: int, t: float) -> FrameResult:
        """The first keyframe, at the first frame with ``MIN_INLIERS`` corners at least (a frame with fewer can never
        be tracked against: every frame after it would be lost). Frames before it (dark, blank, a fade-in) are lost,
        and the start pose (``start_pan_deg``, ``start_tilt_deg``: relative angles are 0 there) is that frame's; a
        PtzcalWarning says so when it is not frame 0."""
        import warnings

        from .errors import PtzcalWarning

        kf = self._new_keyframe(gray, k, self.B0, self.f0 / self.s, self.cov0)
        if len(kf.corners) < MIN_INLIERS:                  # undone: no keyframe yet
            self.keyframes, self.current, self._joint = [], None, _JointCovariance()
            nan = float("nan")
            return FrameResult(k, t, nan, nan, nan, nan, nan, nan, nan, nan, 0, nan, "lost")
        if k > 0:
            before = "frame 0 has" if k == 1 else f"frames 0 to {k - 1} have"
            warnings.warn(f"{before} fewer than {MIN_INLIERS} corners to track (dark or blank): "
                          f"lost, and frame {k}, the first with texture, is the first keyframe: the start "
                          "pan and tilt (0 without --start-pan/--start-tilt) are taken as its", PtzcalWarning,
                          stacklevel=3)
        return self._result(k, t, kf.B, kf.focal_px, kf.cov, len(kf.corners), 0.0, "keyframe", kf)

    def _working(self, gray: np.ndarray) -> np.ndarray:
        """The frame at the working resolution (:class:`_WorkingSize`: the first frame fixes the size and the scale),
        undistorted (:meth:`_undistorted`)."""
        if self.s is None:
            self.work = _WorkingSize(gray, self.c)
            self.size, self.c, self.s, self.work_size, self.cw = (self.work.size, self.work.c, self.work.s,
                                                                  self.work.work_size, self.work.cw)
        return self._undistorted(self.work.resize(gray, self.n))

    def _undistorted(self, small):
        """``small`` without the lens distortion: the maps of the first frame's distortion (a fixed lens), or with a
        :class:`ZoomDistortion` those of the distortion at the frame's predicted focal length, rebuilt when that
        moves an image point by more than ``REMAP_TOLERANCE_PX`` from where the current maps take it."""
        import cv2

        if self.distortion is None:
            return small
        if self.maps is None:
            self._remap(self.f0 / self.s, self.distortion)
        elif self.lens is not None:
            self.raw = small                                    # for a relocalized frame's focal (_relocalize)
            f = self._predict()[1]
            if self._remap_needed(f):
                self._remap(f, self.lens.at(f * self.s))
        return cv2.remap(small, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def _remap(self, f: float, d) -> None:
        self.maps, self.maps_for = _undistortion_maps(f, self.cw, d, self.work_size), (f, d)
        self.remaps += 1

    def _remap_needed(self, f: float) -> bool:
        """True when the distortion at focal ``f`` (working px) moves a border point of the image by more than
        ``REMAP_TOLERANCE_PX`` from where the current maps take it."""
        f_maps, d_maps = self.maps_for
        if f == f_maps:
            return False
        shift = _distortion_shift_px((f_maps, d_maps), (f, self.lens.at(f * self.s)), self.cw, self.work_size)
        return shift > REMAP_TOLERANCE_PX

    def undistort_frame(self, frame: np.ndarray) -> np.ndarray:
        """``frame`` (full resolution) as the ideal pinhole camera the poses refer to (the frame itself without
        distortion, at the focal length and distortion of the last frame pushed): what an overlay of the poses is
        drawn on."""
        import cv2

        if self.distortion is None:
            return frame
        f, d = self.maps_for
        if self.full_maps_for is None or self.full_maps_for[0] != f or self.full_maps_for[1] is not d:
            h, w = frame.shape[:2]
            self.full_maps, self.full_maps_for = _undistortion_maps(f * self.s, self.c, d, (w, h)), (f, d)
        return cv2.remap(frame, self.full_maps[0], self.full_maps[1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT)

    def _predict(self) -> tuple[np.ndarray, float]:
        if len(self.history) < 2:
            return self.history[-1] if self.history else (self.current.B, self.current.focal_px)
        (Ba, fa), (Bb, fb) = self.history[-2], self.history[-1]
        # same rotation and zoom rate as the last step; re-orthonormalized, or rounding errors grow threefold a frame
        return nearest_rotation(Bb @ (Ba.T @ Bb)), fb * fb / fa

    def _track(self, gray, k, t) -> FrameResult | None:
        B_pred, f_pred = self._predict()
        fit = self._fit(self.current, gray, B_pred, f_pred, fast=True)
        if fit is None:
            fit = self._fit(self.current, gray, B_pred, f_pred)      # a jerk the fast pass could not follow
        if fit is None:
            return None
        status = "tracked"
        kf = self.current
        needs = self._needs_keyframe(kf, fit)
        if needs or k - self.last_loop_check >= LOOP_CHECK_FRAMES:
            self.last_loop_check = k
            old = self._loop_closure(gray, fit, kf)
            if old is not None:
                self._close_loop(self.current, old[1])
                fit, kf, status = old[0], old[1], "relocalized"
                self.current = kf
                needs = False
        if needs:
            fit = self._fit(kf, gray, fit["B"], fit["f"]) or fit            # the new keyframe's pose: careful
            kf, fit = self._add_keyframe(gray, k, fit, kf)
            status = "keyframe"
        return self._result(k, t, fit["B"], fit["f"], fit["cov"], fit["inliers"], fit["rms"], status, kf,
                            fit["pts"])

    def _needs_keyframe(self, kf: Keyframe, fit: dict) -> bool:
        """True when the frame sees too little of the keyframe: fewer than ``KEYFRAME_FRACTION`` of its corners
        project into the frame (by the pose, so occluders do not count), the zoom changed by more than
        ``KEYFRAME_ZOOM``, or fewer than 3 ``MIN_INLIERS`` are left."""
        if fit["inliers"] < 3 * MIN_INLIERS or not 1 / KEYFRAME_ZOOM < fit["f"] / kf.focal_px < KEYFRAME_ZOOM:
            return True
        return self._visible_fraction(kf, fit["B"], fit["f"]) < KEYFRAME_FRACTION

    def _visible_fraction(self, kf: Keyframe, B, f) -> float:
        inside = self._seen(kf, B, f, kf.corners)
        return float(inside.mean()) if len(inside) else 0.0

    def _homography(self, kf: Keyframe, B, f) -> np.ndarray:
        """The homography ``K(f) B^T B_k K(f_k)^-1`` (3, 3, not normalized) from keyframe ``kf``'s working pixels
        to those of a frame of pose ``(B, f)``."""
        return _K(f, self.cw) @ B.T @ kf.B @ np.linalg.inv(_K(kf.focal_px, self.cw))

    def _seen(self, kf: Keyframe, B, f, points) -> np.ndarray:
        """Which of the keyframe's ``points`` (N, 2, working px) the pose ``(B, f)`` puts ahead of the camera and
        inside the frame: (N,) bool, through the rotation's homography ``K(f) B^T B_k K(f_k)^-1``."""
        H = self._homography(kf, B, f)
        x = _homogeneous(points) @ H.T
        with np.errstate(divide="ignore", invalid="ignore"):
            u = x[:, :2] / x[:, 2:3]
        return (x[:, 2] > 0) & np.all((u >= 0) & (u <= np.array(self.work_size) - 1), axis=1)

    def _loop_closure(self, gray, fit, current: Keyframe):
        """Fit against the earliest keyframe that sees the same directions at a similar zoom and is better anchored
        than ``current`` (smaller pan/tilt variance: fewer keyframe links from the first frame). Returns
        ``(fit, keyframe)`` or None."""
        for kf in self.keyframes:
            if kf is current or self._pan_tilt_variance(kf) >= self._pan_tilt_variance(current):
                continue
            if not self._overlaps(kf, fit["B"], fit["f"]):
                continue
            if self._visible_fraction(kf, fit["B"], fit["f"]) < KEYFRAME_FRACTION:
                continue
            again = self._fit(kf, gray, fit["B"], fit["f"])
            if again is not None and not self._needs_keyframe(kf, again):
                return again, kf
        return None

    def _pan_tilt_variance(self, kf: Keyframe) -> float:
        """The sum of the variances of the keyframe's pan and tilt readings (rad^2; with the head errors)."""
        return float(_angle_variances(kf.B, kf.cov, self.head_errors)[:2].sum())

    def _overlaps(self, kf: Keyframe, B, f) -> bool:
        axis = float(np.degrees(np.arccos(np.clip(kf.B[:, 2] @ B[:, 2], -1, 1))))
        half_fov = float(np.degrees(np.arctan(self.cw[0] / max(f, kf.focal_px))))
        return axis < 0.5 * half_fov and 1 / KEYFRAME_ZOOM < f / kf.focal_px < KEYFRAME_ZOOM

    def _relocalization_due(self, gray) -> bool:
        """Whether this lost frame (the ``lost_run``-th of its run, from 0) is tried: on the back-off schedule
        (:func:`relocalization_schedule`), or when its scene changed from the previous frame's (a cut back)."""
        thumbnail = _thumbnail(gray)
        changed = thumbnail is not None and (self.thumbnail is None or
                                             float(thumbnail @ self.thumbnail) < SCENE_CHANGE_NCC)
        self.thumbnail = thumbnail
        if self.lost_run < self.next_try:
            return changed
        self.next_try, self.try_gap = _next_try(self.lost_run, self.try_gap)
        return True

    def _relocalize(self, gray, k, t) -> FrameResult | None:
        """SIFT matches of the frame against the keyframes nearest the last pose; tracking resumes from the first
        whose homography is a rotation and zoom of it (:meth:`_pose_from_homography`) and whose careful fit from
        there holds (:meth:`_relocalization_holds`)."""
        feats = _relocalization_features(gray if self.lens is None else self.raw)
        if feats is None:
            return None
        B_ref = self.history[-1][0] if self.history else self.current.B
        order = sorted(self.keyframes, key=lambda kf: -float(kf.B[:, 2] @ B_ref[:, 2]))
        for kf in order[:RELOCALIZE_TRIES]:
            for H, x1, x2, f in self._feature_homographies(kf, feats):
                pose = self._pose_from_homography(kf, H, x1, x2)
                if pose is None:
                    continue
                frame = gray if f is None else self._raw_undistorted_at(f)
                fit = self._relocalization_fit(kf, frame, H, pose, x1)
                if not self._relocalization_holds(kf, fit, pose, x1):
                    continue
                fit, frame = self._at_own_focal(kf, frame, fit, x1)
                self.current = kf
                self.history = []
                if self._needs_keyframe(kf, fit):                  # at the edge of kf: track on from this frame
                    kf, fit = self._add_keyframe(frame, k, fit, kf)
                return self._result(k, t, fit["B"], fit["f"], fit["cov"], fit["inliers"], fit["rms"],
                                    "relocalized", kf, fit["pts"])
        return None

    def _frame_points(self, x) -> tuple[np.ndarray, float]:
        """The frame's ends ``x`` of SIFT matches as pinhole pixels, and the MAGSAC threshold (px) for them: the frame
        was undistorted before (``x`` itself, ``COARSE_THRESHOLD_PX``), or with a :class:`ZoomDistortion` ``x`` are
        pixels of the distorted frame, whose focal length after a loss is unknown: undistorted at the last tracked
        focal, with the threshold widened by what the table's distortion at another focal can move a border point
        (at most ``RELOCALIZE_LENS_SLACK_PX``); each homography's own focal then undistorts its inliers
        (:meth:`_feature_homographies`). Undistorted at the last focal with the plain threshold, a frame the camera
        had zoomed 1.37x from during a cut (k1 -0.19 -> -0.07) gave no homography over the frame at all."""
        from .matching import COARSE_THRESHOLD_PX

        if self.lens is None:
            return x, COARSE_THRESHOLD_PX
        f, d = self.maps_for
        ends = [(g / self.s, self.lens.at(g)) for g in (self.lens.focal_px[0], self.lens.focal_px[-1])]
        slack = max(_distortion_shift_px((f, d), end, self.cw, self.work_size) for end in ends)
        return (_undistorted_points(x, f, d, self.cw),
                COARSE_THRESHOLD_PX + min(slack, RELOCALIZE_LENS_SLACK_PX))

    def _raw_undistorted_at(self, f: float) -> np.ndarray:
        """This push's working frame undistorted with the lens at focal ``f`` (working px; the maps rebuilt)."""
        import cv2

        self._remap(f, self.lens.at(f * self.s))
        return cv2.remap(self.raw, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def _at_own_focal(self, kf: Keyframe, gray, fit: dict, x1) -> tuple[dict, np.ndarray]:
        """A relocalized frame of a lens whose distortion changes with zoom (:class:`ZoomDistortion`) was undistorted
        at the focal length predicted from the last tracked frame, and the camera may have zoomed since (a cut):
        when the distortion at the fitted focal moves an image point by more than ``REMAP_TOLERANCE_PX``, the frame
        is undistorted again at that focal and refitted from the fit's pose. Returns the fit and the frame."""

        if self.lens is None or not self._remap_needed(fit["f"]):
            return fit, gray
        again = self._raw_undistorted_at(fit["f"])
        H = self._homography(kf, fit["B"], fit["f"])
        pose = (fit["B"], fit["f"])
        refit = self._relocalization_fit(kf, again, H / H[2, 2], pose, x1)
        return (refit, again) if self._relocalization_holds(kf, refit, pose, x1) else (fit, gray)

    def _feature_homographies(self, kf: Keyframe, feats, tries: int = 3):
        """Homographies keyframe -> frame from SIFT matches (:func:`_relocalization_features`, the keyframe's
        computed once), strongest first, with their inliers and the frame's focal they undistort it at
        ``(H, x1, x2, f)`` (:meth:`_frame_points`; ``f`` None: the frame as it is): MAGSAC, then MAGSAC again on
        what the previous ones left (moving objects seen in both images give a homography of their own). With a
        :class:`ZoomDistortion` each homography's own focal decides: its inliers undistorted there, refitted."""
        import cv2

        from . import features, matching

        if kf.index not in self.reloc_features:
            self.reloc_features[kf.index] = _relocalization_features(kf.gray)
        mine = self.reloc_features[kf.index]
        if mine is None:
            return
        x1, raw = features.match(mine, feats)
        x2, threshold = self._frame_points(raw)
        for inl, H in _homographies(x1, x2, tries, threshold):
            if self.lens is None:
                yield H, x1[inl], x2[inl], None
                continue
            f = None
            for _ in range(2):                                     # its focal, its distortion, its focal again
                f = _focal_of_homography(H, kf.focal_px, self.cw)
                if not _zoom_within_limit(f, kf):
                    break
                moved = _undistorted_points(raw[inl], f, self.lens.at(f * self.s), self.cw)
                H, mask = cv2.findHomography(x1[inl], moved, cv2.USAC_MAGSAC, matching.COARSE_THRESHOLD_PX,
                                             maxIters=1000, confidence=0.999)
                if H is None or mask is None or mask.sum() < MIN_INLIERS or not np.all(np.isfinite(H)):
                    break
                inl, H = inl[mask.ravel().astype(bool)], H / H[2, 2]
            else:
                yield H, x1[inl], _undistorted_points(raw[inl], f, self.lens.at(f * self.s), self.cw), f

    def _pose_from_homography(self, kf: Keyframe, H, x1, x2) -> tuple[np.ndarray, float] | None:
        """Pose and focal of a frame from a keyframe-to-frame homography ``H ~ K_t R K_k^-1`` and its inliers
        ``x1 -> x2``, or None when they are not a rotation and zoom of the keyframe: a general homography has 8
        degrees of freedom, a camera turning about its centre 4, so matches on another scene, on a flat object
        moving on its own or on a mirror image fit one but not the other (the cut of the rendered videos, the
        photograph mirrored and inverted, gives SIFT homographies of 100 inliers). The rotation and focal read from
        ``H`` are refined on the inliers (robust Gauss-Newton, :func:`_gauss_newton`: the homography's 8 parameters
        fitted to noisy keypoints put a rotation read from them 3-4 px off); refused: a zoom beyond
        ``RELOCALIZE_MAX_ZOOM``, points behind the camera, fewer than half the inliers within
        ``COARSE_THRESHOLD_PX`` of where the rotation and focal put them, or those on one spot of the part of the
        keyframe the frame sees (:meth:`_covers`; checked here already, before the careful passes, which cost
        more: the cut's other scene gave up to 8 such homographies a frame)."""
        from .matching import COARSE_THRESHOLD_PX

        Kk = _K(kf.focal_px, self.cw)
        f = _focal_of_homography(H, kf.focal_px, self.cw)
        if not _zoom_within_limit(f, kf):
            return None
        R = nearest_rotation(np.linalg.inv(_K(f, self.cw)) @ H @ Kk)
        rays = _homogeneous(x1) @ (kf.B @ np.linalg.inv(Kk)).T          # keyframe rays in the base frame
        with np.errstate(all="ignore"):
            B, f, res, _ = _gauss_newton(rays, x2, kf.B @ R.T, f, self.cw, ROBUST_ITERATIONS, robust=True)
            ahead = (rays @ B)[:, 2] > 0
        close = ahead & (np.hypot(res[:, 0], res[:, 1]) <= COARSE_THRESHOLD_PX)
        if not _zoom_within_limit(f, kf):
            return None
        if close.sum() < 0.5 * len(x1) or not self._covers(kf, B, f, x1[close], x1):
            return None
        return B, float(f)

    def _relocalization_fit(self, kf: Keyframe, gray, H, pose, x1) -> dict | None:
        """The careful passes (:func:`ptzcal.matching.refine_correspondences`) from the homography, on the
        keyframe's corners and the keyframe's ends ``x1`` of the homography's SIFT inliers, then the rotation +
        focal fit. The corners alone are not enough after a zoom: where a zoomed-in frame overlaps a keyframe, few
        of the keyframe's corners keep their forward-backward check (20 of 155 on the quick benchmark, 1.54x),
        and the SIFT keypoints, found at the scale both images share, double what is left (21 -> 53 inliers)."""
        from . import matching

        corners = np.vstack([kf.corners, x1])
        x1, x2, _, _ = matching.refine_correspondences(kf.gray, gray, H, corners, passes=PASSES,
                                                       levels=RELOCALIZE_LEVELS)
        if len(x1) < MIN_INLIERS:
            return None
        return _fit_pose(kf, x1, x2, *pose, self.cw)

    def _relocalization_holds(self, kf: Keyframe, fit: dict | None, pose, x1) -> bool:
        """A relocalizing fit is accepted with ``RELOCALIZE_MIN_INLIERS`` inliers at least (its RMS residual was
        checked by the fit), within ``RELOCALIZE_AGREE_DEG`` and ``RELOCALIZE_AGREE_ZOOM`` of the homography's
        pose (the careful passes start from it: a fit that wandered off found something else), and with inliers
        spread over the part of the keyframe the frame sees: the area of their second-moment ellipse at least
        ``RELOCALIZE_SPREAD`` of that of the keyframe's points (its corners and SIFT keypoints ``x1``) the pose puts
        in the frame. A wrong match is local: the cut's other scene (the photograph mirrored) matched a keyframe
        with 40 inliers at 0.6 px RMS, all on one barred window (0.02 of the area); the right pose after the cut,
        on a strip at the frame's edge, covers more than the whole strip's."""
        if fit is None or fit["inliers"] < RELOCALIZE_MIN_INLIERS:
            return False
        R = fit["B"].T @ pose[0]
        angle = _rotation_deg(R)
        if angle > RELOCALIZE_AGREE_DEG or abs(np.log(fit["f"] / pose[1])) > np.log(RELOCALIZE_AGREE_ZOOM):
            return False
        return self._covers(kf, fit["B"], fit["f"], fit["pts1"], x1) and self._fills(kf, fit, x1)

    def _fills(self, kf: Keyframe, fit: dict, x1) -> bool:
        """True when the fit's inliers fall in at least ``RELOCALIZE_FILL`` of the ``FILL_CELL_PX`` cells of the
        keyframe that hold one of its points (corners and SIFT keypoints ``x1``) the fit's pose puts in the frame:
        a few textured objects the keyframe captured, moving across the cut's other scene, are spread (the
        second-moment test passes) but fill few cells."""
        points = np.vstack([kf.corners, x1])
        seen = points[self._seen(kf, fit["B"], fit["f"], points)]
        cells = np.unique((seen // FILL_CELL_PX).astype(int), axis=0)
        filled = np.unique((np.asarray(fit["pts1"]) // FILL_CELL_PX).astype(int), axis=0)
        common = (cells[:, None, :] == filled[None, :, :]).all(axis=2).any(axis=1).sum()
        return len(cells) > 0 and common >= RELOCALIZE_FILL * len(cells)

    def _covers(self, kf: Keyframe, B, f, pts1, x1) -> bool:
        """True when the keyframe points ``pts1`` (N, 2) spread over at least ``RELOCALIZE_SPREAD`` of the area
        (second-moment ellipse) of the keyframe's points (its corners and ``x1``) that the pose ``(B, f)`` puts in
        the frame."""
        points = np.vstack([kf.corners, x1])
        seen = points[self._seen(kf, B, f, points)]
        if len(seen) < 3 or len(pts1) < 3:
            return False
        area = np.sqrt(max(np.linalg.det(np.cov(np.asarray(pts1).T)), 0.0))
        return area >= RELOCALIZE_SPREAD * np.sqrt(max(np.linalg.det(np.cov(seen.T)), 0.0))

    def _fit(self, kf: Keyframe, gray, B_pred, f_pred, H=None, fast: bool = False) -> dict | None:
        """Lucas-Kanade correspondences keyframe -> frame from the predicted pose (or the homography ``H``), then
        the rotation + focal fit. ``fast``: one forward pass (:func:`_lk_one_pass`); otherwise
        :func:`ptzcal.matching.refine_correspondences` (``PASSES`` passes, forward-backward checked, MAGSAC)."""
        from . import matching

        Kk = _K(kf.focal_px, self.cw)
        predicted = H is None
        if H is None:
            H = _K(f_pred, self.cw) @ B_pred.T @ kf.B @ np.linalg.inv(Kk)
        H = H / H[2, 2]
        if fast:
            return self._fit_fast(kf, gray, H, B_pred, f_pred)
        else:
            levels = TRACK_LEVELS if predicted else RELOCALIZE_LEVELS
            x1, x2, _, _ = matching.refine_correspondences(kf.gray, gray, H, kf.corners, passes=PASSES,
                                                           levels=levels)
        if len(x1) < MIN_INLIERS:
            return None
        return _fit_pose(kf, x1, x2, B_pred, f_pred, self.cw, field=True)

    def _fit_fast(self, kf: Keyframe, gray, H, B_pred, f_pred) -> dict | None:
        """Two forward Lucas-Kanade passes (:func:`_lk_one_pass`): the first from the prediction, the second from
        the pose the first gave, on its inliers. The second pass starts within a few hundredths of a pixel, where
        Lucas-Kanade's bias towards whole-pixel displacements ("pixel locking", see
        :func:`ptzcal.matching.refine_correspondences`) vanishes: one pass leaves errors 2-3x larger and the
        standard errors too small for them."""
        x1, x2 = _lk_one_pass(kf.gray, gray, H, kf.corners, TRACK_LEVELS)
        if len(x1) < MIN_INLIERS:
            return None
        fit = _fit_pose(kf, x1, x2, B_pred, f_pred, self.cw)
        if fit is None:
            return None
        H = self._homography(kf, fit["B"], fit["f"])
        x1, x2 = _lk_one_pass(self._smooth_keyframe(kf), self._smooth(gray), H / H[2, 2], fit["pts1"], 0,
                              dither=True)
        if len(x1) < MIN_INLIERS:
            return None
        return _fit_pose(kf, x1, x2, fit["B"], fit["f"], self.cw)

    @property
    def joint(self) -> np.ndarray:
        """The joint covariance (4K, 4K) of the keyframes (a view: written in place)."""
        return self._joint.m

    def _smooth_keyframe(self, kf: Keyframe) -> np.ndarray:
        """:func:`_smoothed` of keyframe ``kf``'s image, kept for the current keyframe only (the measuring pass runs
        against it at every frame; an earlier keyframe is only matched by the careful passes, on its gray image)."""
        if self._keyframe_smooth[0] is not kf:
            self._keyframe_smooth = (kf, _smoothed(kf.gray))
        return self._keyframe_smooth[1]

    def _smooth(self, gray) -> np.ndarray:
        """:func:`_smoothed` of this push's frame, computed once however many fits it takes part in."""
        if self._smoothed_frame[0] is not gray:
            self._smoothed_frame = (gray, _smoothed(gray))
        return self._smoothed_frame[1]

    def _new_keyframe(self, gray, k, B, f, cov, ref: Keyframe | None = None, cov_fit=None) -> Keyframe:
        """A keyframe at this frame; its joint covariance with the others is that of ``ref``, the keyframe it was
        posed from (an error of ``ref`` moves it rigidly), plus ``cov_fit`` on its own block."""
        from . import matching

        corners = matching.corners_for_tracking(gray, KEYFRAME_CORNERS)
        if self.maps is not None:                  # not where the undistorted image has no source pixels
            corners = corners[self.maps[2][corners[:, 1].astype(int), corners[:, 0].astype(int)]]
        kf = Keyframe(len(self.keyframes), k, np.array(gray), corners, B, float(f), self._joint)
        self._joint.grow(None if ref is None else ref.index,
                         np.asarray(cov if ref is None else cov_fit, dtype=np.float64))
        self.keyframes.append(kf)
        self.current = kf
        return kf

    # ------------------------------------------------------------------------------------------ window
    def _add_keyframe(self, gray, k, fit: dict, ref: Keyframe) -> tuple[Keyframe, dict]:
        """A new keyframe at this frame, posed by ``fit`` (against keyframe ``ref``); with a window, its matches
        with ``ref`` (both ways) and with the overlapping earlier keyframes, then the window refined
        (:meth:`_refine_window`). Returns the keyframe and ``fit`` with its refined pose."""
        from .geometry.keyframe_window import KeyframeMatches

        kf = self._new_keyframe(gray, k, fit["B"], fit["f"], fit["cov"], ref, fit["cov_fit"])
        if self.window <= 0:
            return kf, fit
        self.matches.append(KeyframeMatches(ref.index, kf.index, fit["pts1"], fit["pts"]))
        for other in self._overlapping(kf):
            self._link(kf, other)
        self._refine_window()
        return kf, {**fit, "B": kf.B, "f": kf.focal_px, "cov": kf.cov}

    def _close_loop(self, current: Keyframe, old: Keyframe) -> None:
        """Loop closure: the current keyframe matched with the earlier one the camera came back to (both ways),
        and the window refined with these matches."""
        if self.window <= 0 or any({m.i, m.j} == {current.index, old.index} for m in self.matches):
            return
        if self._link(current, old) + self._link(old, current):
            self._refine_window()

    def _overlapping(self, kf: Keyframe) -> list[Keyframe]:
        """Earlier keyframes that see at least ``MATCH_FRACTION`` of ``kf``'s corners within a zoom ratio of
        ``MATCH_ZOOM``, nearest optical axis first (``MATCH_KEYFRAMES`` at most)."""
        near = []
        for other in self.keyframes:
            if other is kf or not 1 / MATCH_ZOOM < other.focal_px / kf.focal_px < MATCH_ZOOM:
                continue
            if self._visible_fraction(kf, other.B, other.focal_px) >= MATCH_FRACTION:
                near.append((-float(other.B[:, 2] @ kf.B[:, 2]), other.index, other))
        return [o for *_, o in sorted(near)[:MATCH_KEYFRAMES]]

    def _link(self, a: Keyframe, b: Keyframe) -> int:
        """Keyframe ``a``'s corners matched in keyframe ``b`` (the careful, forward-backward checked passes predicted
        by their poses; the robust fit's inliers); appended to the matches when at least ``MIN_INLIERS``. Returns
        how many. (The fast passes' keyframe pairs are 2-4x worse on long sweeps: their errors add up through the
        window.)"""
        from .geometry.keyframe_window import KeyframeMatches

        fit = self._fit(a, b.gray, b.B, b.focal_px)
        if fit is None or fit["inliers"] < MIN_INLIERS:
            return 0
        self.matches.append(KeyframeMatches(a.index, b.index, fit["pts1"], fit["pts"]))
        return fit["inliers"]

    def _refine_window(self) -> None:
        """Joint refinement of the last ``window`` keyframes (the first keyframe is never free: it fixes the gauge)
        from every match that involves one of them, the keyframes they link to held
        (:func:`ptzcal.geometry.keyframe_window.refine_window`). The motion history used for the prediction follows
        the current keyframe's correction."""
        from .errors import DegenerateDataError
        from .geometry.keyframe_window import KeyframeMatches, refine_window

        free_ids = {kf.index for kf in self.keyframes[max(1, len(self.keyframes) - self.window):]}
        used = [m for m in self.matches if m.i in free_ids or m.j in free_ids]
        ids = sorted({m.i for m in used} | {m.j for m in used} | free_ids)
        if not free_ids or not used:
            return
        pos = {k: n for n, k in enumerate(ids)}
        kfs = [self.keyframes[k] for k in ids]
        cols = np.concatenate([np.arange(4 * k, 4 * k + 4) for k in ids])
        try:
            out = refine_window(np.stack([kf.B for kf in kfs]), np.array([kf.focal_px for kf in kfs]), self.cw,
                                [KeyframeMatches(pos[m.i], pos[m.j], m.x_i, m.x_j) for m in used],
                                [k in free_ids for k in ids], self.joint[np.ix_(cols, cols)],
                                sigma_floor_px=SIGMA_FLOOR_PX, coherent_px=COHERENT_PX, field=True)
        except DegenerateDataError:
            return
        B_was, f_was = self.current.B, self.current.focal_px
        self._update_joint(ids, free_ids, out)
        for n, kf in enumerate(kfs):
            if kf.index in free_ids:
                kf.B, kf.focal_px = out.B[n], float(out.f[n])
        R, zoom = self.current.B @ B_was.T, self.current.focal_px / f_was
        self.history = [(nearest_rotation(R @ B), f * zoom) for B, f in self.history]

    def _update_joint(self, ids, free_ids, out) -> None:
        """The refined window's joint covariance into the tracker's, and the free keyframes' covariance with the
        keyframes outside the problem, ``-gain cov(held, other)``."""
        cols = np.concatenate([np.arange(4 * k, 4 * k + 4) for k in ids])
        fc = np.concatenate([np.arange(4 * k, 4 * k + 4) for k in ids if k in free_ids])
        hc = np.concatenate([np.arange(4 * k, 4 * k + 4) for k in ids if k not in free_ids] or [np.zeros(0, int)])
        other = np.setdiff1d(np.arange(len(self.joint)), cols)
        self.joint[np.ix_(cols, cols)] = out.joint
        cross = -out.gain @ self.joint[np.ix_(hc, other)] if len(hc) else np.zeros((len(fc), len(other)))
        self.joint[np.ix_(fc, other)] = cross
        self.joint[np.ix_(other, fc)] = cross.T

    def _result(self, k, t, B, f, cov, inliers, rms, status, kf, pts=None) -> FrameResult:
        """The frame's FrameResult from its pose ``B``, working focal ``f`` and the covariance ``cov`` (4, 4) of
        (base-frame rotation vector, log f): angles and standard errors through the head's readings
        (:func:`ptzcal.geometry.head.head_readings_jacobian`, :func:`~ptzcal.geometry.head.readings_covariance`)."""
        self.history = (self.history + [(B, f)])[-2:]
        angles, J = head_readings_jacobian(B, self.head_errors)
        pan, tilt, roll = angles[0]
        c3 = readings_covariance(J, cov[None, :3, :3], *self.start, self.head_errors, self.head_error_se)[0]
        se = np.sqrt(np.maximum([c3[0, 0], c3[1, 1], c3[2, 2], cov[3, 3]], 0))
        f_full = float(f * self.s)                                     # working to full-resolution pixels
        pts = None if pts is None else (pts + 0.5) * self.s - 0.5
        return FrameResult(k, t, float(np.degrees(pan)), float(np.degrees(tilt)), float(np.degrees(roll)), f_full,
                           float(np.degrees(se[0])), float(np.degrees(se[1])), float(np.degrees(se[2])),
                           f_full * float(se[3]), int(inliers), float(rms * self.s), status, kf.index, pts,
                           np.array(B, dtype=np.float64), tuple(self.head_errors))


def _focal_of_homography(H, focal_k: float, c) -> float:
    """The focal length f_t of a homography ``H ~ K_t R K_k^-1`` from a camera of focal ``focal_k`` (both with the
    principal point ``c``): ``K(1)^-1 H K_k = s diag(f_t, f_t, 1) R``, whose rows have the norms ``s f_t, s f_t, s``."""
    n = np.linalg.norm(np.linalg.inv(_K(1.0, c)) @ H @ _K(focal_k, c), axis=1)
    return float((n[0] + n[1]) / (2 * n[2]))


def _undistorted_points(x, f: float, distortion, c) -> np.ndarray:
    """Pixels ``x`` (N, 2) of a distorted image (a lens of focal ``f`` px, OpenCV's ``distortion``, principal point
    ``c``) as the ideal pinhole camera of the same K sees them (:func:`ptzcal.geometry.aim.rays_from_pixels`)."""
    from .geometry.aim import rays_from_pixels
    from .geometry.camera import Intrinsics, distortion_model_for

    cam = Intrinsics(fx=f, fy=f, ox=float(c[0]), oy=float(c[1]), distortion_model=distortion_model_for(len(distortion)),
                     distortion=tuple(float(v) for v in distortion))
    rays = rays_from_pixels(cam, np.asarray(x, float))
    return f * rays[:, :2] / rays[:, 2:3] + c


def _homographies(x1, x2, tries: int, threshold_px: float):
    """``(inlier indices, H)`` of up to ``tries`` homographies x1 -> x2, strongest first: MAGSAC (``threshold_px``),
    then MAGSAC again on what the previous ones left; each with ``MIN_INLIERS`` at least."""
    import cv2

    left = np.arange(len(x1))
    for _ in range(tries):
        if len(left) < MIN_INLIERS:
            return
        H, mask = cv2.findHomography(x1[left], x2[left], cv2.USAC_MAGSAC, threshold_px, maxIters=5000,
                                     confidence=0.999)
        if H is None or mask is None or mask.sum() < MIN_INLIERS or not np.all(np.isfinite(H)):
            return
        inl = mask.ravel().astype(bool)
        yield left[inl], H / H[2, 2]
        left = left[~inl]


def _next_try(i: int, gap: int) -> tuple[int, int]:
    """After the scheduled relocalization attempt at the ``i``-th lost frame of a run (from 0), reached by a gap of
    ``gap`` frames: the next scheduled one and its gap (every frame for the first ``RELOCALIZE_EVERY_FRAME``, then
    the gap doubles up to ``RELOCALIZE_MAX_GAP``)."""
    if i + 1 < RELOCALIZE_EVERY_FRAME:
        return i + 1, 1
    gap = min(2 * gap, RELOCALIZE_MAX_GAP)
    return i + gap, gap


def relocalization_schedule(n_lost: int) -> list[int]:
    """The lost frames (indices in a run of ``n_lost``, from 0) at which relocalization is tried when no scene change
    triggers it: ``[0, 1, 2, 3, 5, 9, 17, 25, 33, ...]``.

    >>> relocalization_schedule(30)
    [0, 1, 2, 3, 5, 9, 17, 25]
    """
    out, i, gap = [], 0, 1
    while i < n_lost:
        out.append(i)
        i, gap = _next_try(i, gap)
    return out


def _thumbnail(gray) -> np.ndarray:
    """The frame at ``THUMBNAIL_SIZE`` (INTER_AREA), zero mean and unit norm (flattened): the dot product of two is
    their normalized cross-correlation. None for a flat frame (black, the lens covered: no scene to change)."""
    import cv2

    t = cv2.resize(gray, THUMBNAIL_SIZE, interpolation=cv2.INTER_AREA).astype(np.float64).ravel()
    t -= t.mean()
    norm = np.linalg.norm(t)
    return t / norm if norm > np.sqrt(t.size) else None      # a standard deviation of 1 gray level


def _relocalization_features(gray):
    """SIFT features of a working-resolution frame for relocalization (``RELOCALIZE_FEATURES`` at most), or None
    when it has too few to match (a fade to black, the lens covered)."""
    from .errors import DegenerateDataError
    from .features import detect

    try:
        feats = detect(gray, "sift", max_features=RELOCALIZE_FEATURES)
    except DegenerateDataError:
        return None
    return feats if len(feats.points) >= MIN_INLIERS else None


def _lk_one_pass(gray1, gray2, H, corners1, levels: int, dither: bool = False):
    """Image 1's corners (N, 2) matched in image 2 by one forward Lucas-Kanade pass against image 2 warped into
    image 1 by the homography ``H`` (1 to 2; bilinear): ``(x1, x2)`` of the points tracked, corners predicted within
    a window of the border dropped. The displacement left to find is the prediction's error (a few tenths of a
    pixel in a video), so ``levels`` 1 (or 0) pyramid levels and a few iterations do."""
    import cv2

    h, w = gray1.shape[:2]
    xh = _homogeneous(corners1) @ H.T
    with np.errstate(divide="ignore", invalid="ignore"):
        pred = xh[:, :2] / xh[:, 2:3]
    m = FAST_WINDOW
    inside = (xh[:, 2] > 0) & np.all((pred >= m) & (pred <= [gray2.shape[1] - 1 - m, gray2.shape[0] - 1 - m]), axis=1)
    x1 = corners1[inside]
    if len(x1) < MIN_INLIERS:
        return x1, x1
    warped = _warp_into(gray2, H, (w, h), dither)
    p1 = np.ascontiguousarray(x1, np.float32).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, FAST_ITERATIONS, FAST_EPS_PX)
    pw, st, err = cv2.calcOpticalFlowPyrLK(gray1, warped, p1, p1.copy(), winSize=(FAST_WINDOW, FAST_WINDOW),
                                         maxLevel=levels, criteria=crit, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    ok = st.ravel() == 1
    if ok.sum() > MIN_INLIERS:
        e = err.ravel()
        ok &= e <= LK_ERROR_CUT * np.median(e[ok])
    xw = pw.reshape(-1, 2)[ok].astype(np.float64)
    yh = _homogeneous(xw) @ H.T
    return x1[ok], yh[:, :2] / yh[:, 2:3]



def _warp_into(gray2, H, size, dither: bool):
    """Image 2 warped into image 1 by ``H`` (``W(x) = I2(H x)``, bilinear). An 8-bit warp rounds each pixel to a
    whole grey level, and for a warp near a whole-pixel shift that rounding undoes the shift's fractional part
    wherever ``|fraction x gradient|`` is below half a grey level: the same way at every point, so it does not
    average out (a seeded test: a 0.004 px shift is lost entirely). ``dither``: warp in floating point and round
    with a fixed uniform dither of one grey level (:func:`_dither`), which turns that rounding into noise."""
    import cv2

    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    if not dither:
        return cv2.warpPerspective(gray2, H, size, flags=flags, borderMode=cv2.BORDER_REPLICATE)
    warped = cv2.warpPerspective(gray2.astype(np.float32), H, size, flags=flags, borderMode=cv2.BORDER_REPLICATE)
    return cv2.convertScaleAbs(cv2.add(warped, _dither(size)))


_DITHER: dict = {}


def _smoothed(gray: np.ndarray) -> np.ndarray:
    """``gray`` low-passed (Gaussian, ``SMOOTH_SIGMA_PX``) for the measuring Lucas-Kanade pass."""
    import cv2

    return cv2.GaussianBlur(gray, (0, 0), SMOOTH_SIGMA_PX)


def _dither(size) -> np.ndarray:
    """A fixed uniform dither in [-0.5, 0.5) grey levels of ``size`` (w, h), float32 (seeded: the tracker is
    deterministic)."""
    if size not in _DITHER:
        _DITHER[size] = (np.random.default_rng(0).random((size[1], size[0]), dtype=np.float32) - 0.5)
    return _DITHER[size]


def _fit_pose(kf: Keyframe, x1, x2, B_pred, f_pred, c, field: bool = False) -> dict | None:
    """Rotation (about ``B_pred``) and focal (about ``f_pred``) of a frame from keyframe matches; variances of
    (pan, tilt, roll, log f) including the keyframe's.

    Gauss-Newton on ``x2 - (f q_xy / q_z + c)``, ``q = B^T d`` the keyframe rays ``d = B_k K_k^-1 x1`` in the
    frame's camera: first reweighted by the soft-L1 loss of each point's residual norm (scale ``LOSS_SCALE_PX``,
    ``ROBUST_ITERATIONS``), then plain on the points within 3 robust sigmas (``INLIER_ITERATIONS``); the
    covariance ``sigma^2 (J^T J)^-1`` of (rotation vector about B, log f) at the solution, plus a shift common to
    all the points (``COHERENT_PX``) or, with ``field`` (the careful fits: their pose may anchor a keyframe), the
    two frames' error field (:func:`ptzcal.geometry.keyframe_window.field_columns`).
    """
    from .geometry.keyframe_window import field_columns

    Kk_inv = np.linalg.inv(_K(kf.focal_px, c))
    rays = _homogeneous(x1) @ (kf.B @ Kk_inv).T          # keyframe rays in the base frame (N, 3)
    with np.errstate(all="ignore"):
        B, f, res, _ = _gauss_newton(rays, x2, B_pred, f_pred, c, ROBUST_ITERATIONS, robust=True)
        norm = np.hypot(res[:, 0], res[:, 1])
        keep = norm <= max(3.0 * 1.4826 * np.median(norm), 3 * LOSS_SCALE_PX)
        if keep.sum() < MIN_INLIERS:
            return None
        B, f, res, J = _gauss_newton(rays[keep], x2[keep], B, f, c, INLIER_ITERATIONS)
    r = res.ravel()
    rms = float(np.sqrt(np.mean(r ** 2) * 2))
    if not (np.isfinite(rms) and rms <= MAX_RMS_PX and np.isfinite(f) and np.all(np.isfinite(B))):
        return None
    dof = max(r.size - 4, 1)
    try:
        JtJ_inv = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return None
    if field:                                              # the two frames' error fields (keyframe_window)
        shift = JtJ_inv @ field_columns(J.reshape(-1, 2, 4), res, x2[keep], c, COHERENT_PX, SIGMA_FLOOR_PX)
    else:
        shift = JtJ_inv @ np.stack([J[0::2].sum(axis=0), J[1::2].sum(axis=0)], axis=1) * COHERENT_PX   # (4, 2)
    cov = JtJ_inv * max(float(r @ r / dof), SIGMA_FLOOR_PX ** 2) + shift @ shift.T
    T = np.eye(4)
    T[:3, :3] = B                                          # rotation vector about B -> in the base frame
    cov_fit = T @ cov @ T.T
    cov = cov_fit + kf.cov                                 # the keyframe's own error moves the frame with it
    return {"B": B, "f": float(f), "cov": cov, "cov_fit": cov_fit,
            "inliers": int(keep.sum()),
            "rms": rms, "pts": x2[keep], "pts1": x1[keep]}


def _gauss_newton(rays, x2, B, f, c, iterations: int, robust: bool = False):
    """``iterations`` Gauss-Newton steps of the rotation ``B <- B R(w)`` and ``log f`` (see :func:`_fit_pose`);
    returns ``(B, f, residuals (N, 2), Jacobian (2N, 4))`` at the last pose. The Jacobian of the pixel
    ``f (u, v) + c`` (``u = q_x / q_z``, ``v = q_y / q_z``) in (w, log f) is
    ``f [[u v, -(1 + u^2), v, u], [1 + v^2, -u v, -u, v]]``."""
    for it in range(iterations + 1):
        q = rays @ B
        u, v = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
        res = np.empty((len(u), 2))
        res[:, 0], res[:, 1] = f * u + c[0] - x2[:, 0], f * v + c[1] - x2[:, 1]
        J = np.empty((len(u), 2, 4))
        J[:, 0, 0], J[:, 0, 1], J[:, 0, 2], J[:, 0, 3] = u * v, -(1 + u * u), v, u
        J[:, 1, 0], J[:, 1, 1], J[:, 1, 2], J[:, 1, 3] = 1 + v * v, -u * v, -u, v
        J = (J * f).reshape(-1, 4)
        if it == iterations:
            break
        r = res.ravel()
        if robust:
            w = np.repeat(1.0 / np.sqrt(1.0 + (res[:, 0] ** 2 + res[:, 1] ** 2) / LOSS_SCALE_PX ** 2), 2)
            A, g = J.T @ (J * w[:, None]), J.T @ (w * r)
        else:
            A, g = J.T @ J, J.T @ r
        try:
            step = -np.linalg.solve(A, g)
        except np.linalg.LinAlgError:
            break
        B, f = B @ _rodrigues(step[:3]), f * float(np.exp(step[3]))
        if float(step @ step) < 1e-18:
            iterations = it + 1                                   # converged: residuals and Jacobian once more
    return B, f, res, J


def _rodrigues(r: np.ndarray) -> np.ndarray:
    """Rotation matrix of one rotation vector, ``cos t I + sin(t)/t [r]x + (1 - cos t)/t^2 r r^T`` (the inner loop
    of the per-frame fit; rotation_from_rotvec validates and batches, which costs more than the maths here)."""
    x, y, z = float(r[0]), float(r[1]), float(r[2])
    t2 = x * x + y * y + z * z
    if t2 < 1e-12:                                                   # series: exact to rounding for the small steps
        a, b, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 - t2 / 2.0
    else:
        t = np.sqrt(t2)
        a, b, c = np.sin(t) / t, (1.0 - np.cos(t)) / t2, np.cos(t)
    return np.array([[c + b * x * x, b * x * y - a * z, b * x * z + a * y],
                     [b * x * y + a * z, c + b * y * y, b * y * z - a * x],
                     [b * x * z - a * y, b * y * z + a * x, c + b * z * z]])


def _homogeneous(x: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) as homogeneous rows (N, 3)."""
    out = np.ones((len(x), 3))
    out[:, :2] = x
    return out


def _angle_variances(B, cov, head_errors=(0.0, 0.0)) -> np.ndarray:
    """Variances of the head's readings (pan, tilt, roll) rad^2 and of log f from the covariance (4, 4) of
    (base-frame rotation vector, log f), through :func:`ptzcal.geometry.head.head_readings_jacobian` (the head
    errors' own uncertainty not included); inf where the readings are undefined (tilt ±90 deg)."""
    _, J = head_readings_jacobian(B, head_errors)
    c3 = J[0, :, :3] @ cov[:3, :3] @ J[0, :, :3].T
    var = np.array([c3[0, 0], c3[1, 1], c3[2, 2], cov[3, 3]])
    return np.where(np.isnan(var), np.inf, var)


def _gray(image, k: int) -> np.ndarray:
    import cv2

    if (not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3) or image.size == 0
            or (image.ndim == 3 and image.shape[2] not in (1, 3, 4))):
        what = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise InputError(f"frame {k} must be a uint8 image (H, W) or (H, W, 1) gray, (H, W, 3) BGR or (H, W, 4) "
                         f"BGRA, got {what}")
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    return image


# ------------------------------------------------------------------------------------------------ frame sources
#: the files of a frames folder that are frames: the image formats OpenCV reads
FRAME_SUFFIXES = (".png", ".jpg", ".jpeg", ".jpe", ".tif", ".tiff", ".bmp", ".dib", ".pgm", ".ppm", ".pbm", ".pnm",
                  ".pxm", ".webp", ".jp2", ".exr", ".hdr", ".pic", ".pfm", ".sr", ".ras")


def open_frames(source, gray: bool = False) -> tuple[Iterator[np.ndarray], float, int | None, str]:
    """Frames of a video file (anything ``cv2.VideoCapture`` reads), a glob pattern or a list of image files, or an
    iterable of arrays. Returns ``(frames, fps, frame count or None, name)``; InputError naming the source when it
    cannot be read. ``gray``: a video's frames are converted to gray by the reader thread (as the tracker would)."""
    if isinstance(source, (str, os.PathLike)) and not any(ch in os.fspath(source) for ch in "*?["):
        path = os.fspath(source)
        if not os.path.exists(path):
            raise InputError("video not found", source=path)
        if os.path.isdir(path):  # its image files: a README, a subfolder or a hidden file is no frame
            files = sorted(f for f in glob.glob(os.path.join(path, "*"))
                           if os.path.splitext(f)[1].lower() in FRAME_SUFFIXES and not os.path.isdir(f))
            return _image_files(files, path)
        return _video(path, gray)
    if isinstance(source, (str, os.PathLike)):
        files = sorted(glob.glob(os.fspath(source)))
        if not files:
            raise InputError("no frames match the pattern", source=os.fspath(source))
        return _image_files(files, os.fspath(source))
    if isinstance(source, (list, tuple)) and source and all(isinstance(s, (str, os.PathLike)) for s in source):
        return _image_files([os.fspath(s) for s in source], os.fspath(source[0]))
    return iter(source), 30.0, len(source) if hasattr(source, "__len__") else None, "frames"


def _video(path: str, gray: bool = False):
    import cv2

    from .io.atomic import register_input
    from .io.images import native_stderr

    register_input(path)  # no output of the command may replace the video (-o, --plot, --draw, --summary)
    with native_stderr() as said:  # FFmpeg prints its own line ("moov atom not found") on fd 2
        cap = cv2.VideoCapture(path)
        opened = cap.isOpened()
    if not opened:
        detail = f": {said[0]}" if said else ""
        raise InputError(f"cannot read as a video (OpenCV's VideoCapture opened nothing{detail})", source=path)
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None
    return _read_ahead(cap, gray=gray), float(fps if np.isfinite(fps) and fps > 0 else 30.0), count, path


def _read_ahead(cap, depth: int = READ_AHEAD, gray: bool = False):
    """The frames of an opened ``cv2.VideoCapture``, decoded by a thread ``depth`` frames ahead of the consumer:
    OpenCV releases the GIL while it decodes, so decoding (and with ``gray`` the conversion to gray) runs on the
    second core while the tracker works. Closing the generator (or an error in the consumer) stops the thread and
    releases the capture."""
    import queue
    import threading

    import cv2

    frames: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                frames.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def reader():
        try:
            while not stop.is_set():
                ok, frame = cap.read()
                if ok and gray and frame.ndim == 3:
                    frame = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
                if not ok or not put(frame):
                    break
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer, raised there
            put(exc)
        finally:
            put(end)

    thread = threading.Thread(target=reader, name="ptzcal-video-reader", daemon=True)
    thread.start()
    try:
        while (item := frames.get()) is not end:
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()
        thread.join()
        cap.release()


def _image_files(files, name):
    from .io.images import read_image

    if not files:
        raise InputError("no frames found", source=name)

    def frames():
        for f in files:
            yield read_image(f, gray=False)  # converted to gray like video frames (cvtColor)

    return frames(), 30.0, len(files), name


def track(frames_or_path, focal_px: float | None = None, intrinsics=None, start_pan_deg: float = 0.0,
          start_tilt_deg: float = 0.0, fps: float | None = None, *, head_errors=(0.0, 0.0),
          head_error_se=(0.0, 0.0), model=None) -> Iterator[FrameResult]:
    """Yield a :class:`FrameResult` per frame of a video path, a glob / list of image files, or an iterable of
    arrays (a live stream can be fed frame by frame).

    Focal length of the first frame: ``focal_px`` (square pixels, principal point at the image centre) or
    ``intrinsics`` (an :class:`ptzcal.geometry.camera.Intrinsics`: fx, the principal point and the distortion are
    used; the frames are undistorted, see :class:`Tracker`). With neither, it is self-calibrated from the first frames
    (:func:`self_calibrate_first_focal`: the frames are held, or a file reread, until the camera has turned
    enough; DegenerateDataError when it does not within ``SELFCAL_MAX_FRAMES``). ``head_errors`` (tilt-axis error,
    base roll, radians) and ``head_error_se``: the head's own errors, the start angles then its readings at the
    first frame (:class:`Tracker`). ``model``: the :class:`ptzcal.model.PTZModel` the intrinsics come from; with a
    zoom table of 2 steps or more each frame is undistorted with the distortion at its own focal length
    (:class:`ZoomDistortion`), not the first frame's.
    """
    _check_inputs(start_tilt_deg, fps, head_errors, head_error_se)
    start = _start(frames_or_path, focal_px, intrinsics, gray=True, model=model)
    tracker = Tracker(start.focal_px, start.center, start_pan_deg, start_tilt_deg, fps or start.fps,
                      start.focal_se_px, start.distortion, head_errors=head_errors, head_error_se=head_error_se,
                      lens=start.lens)
    with _naming(start.name):
        for frame in start.frames:
            yield tracker.push(frame)
    _warn_untracked(tracker.n, start.count, start.name, tracker)


@contextlib.contextmanager
def _naming(name: str):
    """ptzcal's errors raised in the block name the source ``name`` (the video, the frames' folder or glob) when
    they name no file of their own (a frame of another size, a first focal length that cannot be self-calibrated)."""
    from .errors import PtzcalError

    try:
        yield
    except PtzcalError as exc:
        raise exc.with_source(name) from exc.__cause__


def _check_inputs(start_tilt_deg, fps, head_errors, head_error_se) -> None:
    """The start tilt (:func:`check_start_tilt`), ``fps`` (None or a positive number: 0 is not the video's) and the
    head errors (radians, each within +-``MAX_HEAD_ERROR_DEG``, a model file's limit; the standard errors in [0,
    that)), checked once at the library's boundary with the CLI's limits; InputError naming the argument."""
    from .geometry.head import as_head_errors
    from .geometry.limits import MAX_HEAD_ERROR_DEG
    from .geometry.validate import as_positive

    check_start_tilt(start_tilt_deg)
    if fps is not None:
        as_positive(fps, "fps")
    limit = np.radians(MAX_HEAD_ERROR_DEG)
    for name, value, low in (("head_errors", head_errors, -limit), ("head_error_se", head_error_se, 0.0)):
        errors = as_head_errors(value, name)
        if not all(low <= e < limit and -limit < e for e in errors):
            hint = (f": radians are expected (was it degrees? np.radians: "
                    f"{tuple(round(float(np.radians(e)), 6) for e in errors)})" if max(map(abs, errors)) >= limit
                    else "")
            raise InputError(f"{name} must be (tilt-axis error, base roll) in radians, each within "
                             f"{'+-' if low else '[0, '}{limit:.6g}{'' if low else ')'} ({MAX_HEAD_ERROR_DEG:g} deg), "
                             f"got {errors}{hint}")


def check_start_tilt(start_tilt_deg: float, name: str = "start tilt") -> float:
    """``start_tilt_deg`` as a float when it is a tilt the tracker can start from: finite and strictly within
    +-``MAX_TILT_DEG`` (90). At +-90 the pan is undefined (gimbal lock: the next frame's pan is arbitrary), and past
    it the pose is that of pan + 180 deg at a tilt within +-90, which is what would come back. InputError naming
    ``name`` otherwise.

    >>> check_start_tilt(-5)
    -5.0
    """
    from .geometry.rotations import MAX_TILT_DEG

    try:
        tilt = float(start_tilt_deg)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number of degrees, got {start_tilt_deg!r}") from None
    if not abs(tilt) < MAX_TILT_DEG:
        raise InputError(f"{name} {tilt:g} deg is not within -{MAX_TILT_DEG:g}..{MAX_TILT_DEG:g} deg (exclusive): at "
                         "straight up or down the pan is undefined, and past it the same pose is pan + 180 deg at "
                         "a tilt within the range")
    return tilt


def _warn_untracked(read: int, count: int | None, name: str, tracker: Tracker | None = None) -> None:
    """PtzcalWarning when fewer frames were read than the source declares (a video that stops decoding part-way:
    OpenCV's reader just ends; the frames after it are not tracked), when no frame had the texture for a first
    keyframe (``tracker``: all lost), and when every frame after the first keyframe is lost (nothing of it was found
    again: the rows hold one pose)."""
    import warnings

    from .errors import PtzcalWarning

    if tracker is not None and read and not tracker.keyframes:
        warnings.warn(f"{name}: none of the {read} frames has {MIN_INLIERS} corners to track (dark, blank or too "
                      f"small: {tracker.size[1]}x{tracker.size[0]}): every frame is lost", PtzcalWarning, stacklevel=3)
    if tracker is not None and len(tracker.keyframes) == 1:
        first, after = tracker.keyframes[0].frame, read - tracker.keyframes[0].frame - 1
        if after > 0 and tracker.lost_run == after:
            warnings.warn(f"{name}: every frame after frame {first} is lost ({after} frames): none was matched to "
                          f"it; is the focal length right (--focal, --intrinsics), or does the video cut or move too "
                          f"fast right after it?", PtzcalWarning, stacklevel=3)
    if count and read < count:
        warnings.warn(f"{name}: read {read} of the {count} frames it declares (the video stops decoding at frame "
                      f"{read}: damaged or cut short?); the frames after it are not tracked", PtzcalWarning,
                      stacklevel=3)


@dataclass
class FocalSelfCalibration:
    """The first frame's focal length self-calibrated from its rotation to a later frame ``frame`` (``rotation_deg``
    away): ``focal_px`` and its standard error ``focal_se_px`` (full-resolution pixels)."""

    focal_px: float
    focal_se_px: float
    frame: int
    rotation_deg: float


def self_calibrate_first_focal(frames, principal_point=None, max_frames: int = SELFCAL_MAX_FRAMES,
                               keep: bool = True) -> tuple[FocalSelfCalibration, list]:
    """Focal length of the first of ``frames`` (an iterable of images) from the camera's rotation in the next ones.

    Frame 0's corners are followed by Lucas-Kanade into every later frame (each predicted by the previous
    frame's homography: :func:`ptzcal.matching.refine_correspondences`); every ``SELFCAL_EVERY`` frames the pair
    (0, k) is fitted by :func:`ptzcal.geometry.zoom_pair.fit_zoom_rotations` (rotation and a focal length per
    image, so a zoom in the first frames does no harm); the search ends once frame 0's focal length has a
    relative standard error below ``SELFCAL_RELATIVE_SE``, else when frame 0 leaves the view or after
    ``max_frames``, with the best fit if its relative standard error is below ``SELFCAL_MAX_RELATIVE_SE``.
    Returns the result and the frames consumed (empty unless ``keep``). DegenerateDataError otherwise: the camera
    did not turn enough to show its focal length.
    """
    from .errors import DegenerateDataError

    follow, best, seen, tried = _FrameZeroFollower(principal_point), None, [], 0
    for k, frame in enumerate(frames):
        if keep:
            seen.append(frame)
        if k >= max_frames or not follow.push(_gray(frame, k)):
            break
        if k % SELFCAL_EVERY or k == 0:
            continue
        best, tried = _better(best, follow.fit(k)), k
        if best is not None and best.focal_se_px <= SELFCAL_RELATIVE_SE * best.focal_px:
            return best, seen
    if follow.matched > tried:                                   # the stream ended between two looks
        best = _better(best, follow.fit(follow.matched))
    if best is not None and best.focal_se_px <= SELFCAL_MAX_RELATIVE_SE * best.focal_px:
        return best, seen
    got = (f"; the best, from frame {best.frame} ({best.rotation_deg:.2f} deg away), was {best.focal_px:.1f} +- "
           f"{best.focal_se_px:.1f} px") if best else ""
    raise DegenerateDataError(f"the first frame's focal length could not be self-calibrated: the camera did not turn "
                              f"enough while the first frame was in view ({follow.matched + 1} frames looked at; a "
                              f"relative standard error of {SELFCAL_MAX_RELATIVE_SE:.1%} at most is needed{got}); "
                              "give --focal or --intrinsics")


def _better(a, b):
    """The self-calibration with the smaller standard error (either may be None)."""
    return a if b is None or (a is not None and a.focal_se_px <= b.focal_se_px) else b


class _FrameZeroFollower:
    """Frame 0's corners followed into each later frame (working resolution), for the self-calibration."""

    def __init__(self, principal_point):
        self.c = principal_point
        self.g0 = None
        self.H = np.eye(3)
        self.matched = 0                                               # the last frame matched to frame 0

    def push(self, gray) -> bool:
        """Match the frame; False when frame 0 is out of view."""
        from . import matching

        if self.g0 is None:
            self.work = _WorkingSize(gray, self.c)
            self.g0, self.s, self.cw = self.work.resize(gray, 0), self.work.s, self.work.cw
            self.corners = matching.corners_for_tracking(self.g0, KEYFRAME_CORNERS)
            return True
        small = self.work.resize(gray, self.matched + 1)
        x1, x2, _, H = matching.refine_correspondences(self.g0, small, self.H, self.corners, passes=PASSES,
                                                       levels=RELOCALIZE_LEVELS)
        if len(x1) < 3 * MIN_INLIERS:
            return False
        self.x1, self.x2, self.H = x1, x2, H
        self.matched += 1
        return True

    def fit(self, k: int) -> FocalSelfCalibration | None:
        import warnings

        from .errors import DegenerateDataError, EstimationError, PtzcalWarning
        from .geometry.zoom_pair import fit_zoom_rotations

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PtzcalWarning)
                fit = fit_zoom_rotations([(0, 1, self.x1, self.x2)], 2, [self.cw, self.cw], model="full",
                                         noise=[(0.0, 1.0)])
        except (DegenerateDataError, EstimationError):
            return None
        im = fit.images[0]
        if im.focal_se is None or not np.isfinite(im.focal_se):
            return None
        R = fit.images[1].R_1k
        angle = _rotation_deg(R)
        if angle < SELFCAL_MIN_ROTATION_DEG:
            return None
        return FocalSelfCalibration(float(im.focal_px * self.s), float(im.focal_se * self.s), k, angle)


@dataclass
class _Start:
    frames: Iterator
    fps: float
    count: int | None
    name: str
    focal_px: float
    focal_se_px: float
    center: tuple | None
    distortion: tuple | None = None
    selfcal: FocalSelfCalibration | None = None
    lens: ZoomDistortion | None = None


def _start(source, focal_px, intrinsics, gray: bool, model=None) -> _Start:
    """The frames of ``source`` and the first frame's focal length: given, or self-calibrated (a file source is
    opened twice, anything else is held in memory up to the calibrating frame)."""
    import itertools

    lens = _lens(model, focal_px, intrinsics)
    opened, fps, count, name = open_frames(source, gray=gray)
    first = next(opened, None)
    if first is None:
        raise InputError("no frames could be read", source=name)
    frames = itertools.chain([first], opened)
    if focal_px is not None or intrinsics is not None:
        f, c, dist = _first_focal(focal_px, intrinsics)
        _check_image_size(intrinsics, first, name, model)
        se = _first_focal_se(model, f, lens) if intrinsics is not None else 0.0
        return _Start(frames, fps, count, name, f, se, c, None if lens else dist, lens=lens)
    rereadable = isinstance(source, (str, os.PathLike)) or (
        isinstance(source, (list, tuple)) and source and all(isinstance(x, (str, os.PathLike)) for x in source))
    with _naming(name):
        cal, seen = self_calibrate_first_focal(frames, keep=not rereadable)
    if rereadable:
        opened.close() if hasattr(opened, "close") else None
        frames = open_frames(source, gray=gray)[0]
    else:
        frames = itertools.chain(seen, frames)
    return _Start(frames, fps, count, name, cal.focal_px, cal.focal_se_px, None, None, cal)


@dataclass
class TrackOutputs:
    """Files :func:`run_track` writes: the CSV (required), the plot PNG and the overlay video (optional)."""

    csv: str
    plot: str | None = None
    draw: str | None = None


def run_track(source, outputs: TrackOutputs, focal_px: float | None = None, intrinsics=None,
              start_pan_deg: float = 0.0, start_tilt_deg: float = 0.0, fps: float | None = None,
              progress: Callable[[int, int | None], None] | bool | None = None, *, head_errors=(0.0, 0.0),
              head_error_se=(0.0, 0.0), model=None) -> dict:
    """Track every frame of ``source`` (see :func:`track`), write ``outputs``, return the summary mapping.

    ``progress``: a callable ``(frames done, frame count or None)`` called after each frame, or True for a
    one-line progress bar on stderr. ``head_errors``, ``head_error_se``: the head's own errors (:class:`Tracker`;
    the start angles are then its readings). The summary: frame count, statuses, keyframes, the last pose, the median
    rms, the processing rate (frames per second, whole loop including decoding) and the files written; with a
    ``model`` whose zoom table gives the distortion per zoom (see :func:`track`), ``distortion``: how.
    """
    import time

    from .io.atomic import atomic_path
    from .io.track_csv import write_track_csv

    if progress is True:
        progress = _stderr_bar
    _check_inputs(start_tilt_deg, fps, head_errors, head_error_se)
    t0 = time.perf_counter()
    start = _start(source, focal_px, intrinsics, gray=not outputs.draw, model=model)
    fps, count, name = fps or start.fps, start.count, start.name
    tracker = Tracker(start.focal_px, start.center, start_pan_deg, start_tilt_deg, fps, start.focal_se_px,
                      start.distortion, head_errors=head_errors, head_error_se=head_error_se,
                      lens=start.lens)
    with contextlib.ExitStack() as staged:
        # the overlay is written straight into the output's temporary file (deleted on an error or a signal, renamed
        # onto --draw when the command succeeds: io.atomic)
        draw_tmp = staged.enter_context(atomic_path(_overlay_target(outputs.draw))) if outputs.draw else None
        with _naming(name):
            rows = _track_rows(start.frames, tracker, draw_tmp, outputs.draw, fps, progress, count)
    elapsed = time.perf_counter() - t0
    _warn_untracked(len(rows), count, name, tracker)
    write_track_csv(outputs.csv, rows)
    if outputs.plot:
        from .io.atomic import write_png
        from .track_draw import plot_track

        write_png(outputs.plot, plot_track(rows))
    summary = _summary(rows, tracker, elapsed, name, outputs)
    if start.selfcal is not None:
        summary["first_focal_self_calibrated"] = dataclasses.asdict(start.selfcal)
    if tracker.lens is not None:
        summary["distortion"] = {"per_zoom": start.lens.source or "model", "undistortion_maps_built": tracker.remaps,
                                 "table_focal_px": [float(start.lens.focal_px[0]), float(start.lens.focal_px[-1])]}
    return summary


def _check_image_size(intrinsics, first, name: str, model=None) -> None:
    """InputError naming the model file, its image size and the frames' when ``intrinsics`` are for another image
    size than the first frame (a model without an image size is used as it is): the comparison of
    :func:`ptzcal.geometry.rotation_fit.resolve_intrinsics`."""
    from .geometry.rotation_fit import IntrinsicsSizeError, resolve_intrinsics

    if intrinsics is None or getattr(intrinsics, "image_size", None) is None or not hasattr(first, "shape"):
        return
    try:
        resolve_intrinsics(intrinsics, image_size=(first.shape[1], first.shape[0]))
    except IntrinsicsSizeError as exc:
        raise InputError(exc.reason.replace("but the images are", f"but the frames of {name} are"),
                         source=getattr(model, "source", None) or getattr(intrinsics, "source", None)) from None


def _first_focal(focal_px, intrinsics):
    """``(focal_px, principal point or None, distortion or None)`` of the first frame."""
    if focal_px is not None and intrinsics is not None:
        raise InputError("give the first frame's focal length once: focal_px or intrinsics, not both")
    if intrinsics is None:
        return focal_px, None, None
    if abs(intrinsics.fx - intrinsics.fy) > 1e-6 * intrinsics.fx or abs(intrinsics.skew) > 0:
        raise InputError(f"track assumes square pixels without skew; the intrinsics have fx {intrinsics.fx:g}, "
                         f"fy {intrinsics.fy:g}, skew {intrinsics.skew:g}")
    dist = tuple(float(d) for d in getattr(intrinsics, "distortion", ()) or ())
    return intrinsics.fx, (intrinsics.ox, intrinsics.oy), (dist if any(d != 0 for d in dist) else None)


def _first_focal_se(model, focal_px: float, lens: ZoomDistortion | None) -> float:
    """The standard error (px) of the first frame's focal length ``focal_px`` read from ``model`` (0 without a
    model or without fx errors in it): the reference intrinsics' (no zoom table), else the table's at the zoom
    whose fx is ``focal_px`` (:meth:`ptzcal.model.PTZModel.standard_errors_at`, the steps' errors through the
    interpolation)."""
    if model is None:
        return 0.0
    reference = model.intrinsics is not None and abs(model.intrinsics.fx - focal_px) <= 1e-9 * focal_px
    zoom = None if reference or len(model.zoom_table) < 2 else lens.zoom_at(focal_px)
    errors = model.standard_errors_at(zoom) or {}
    return float(errors.get("fx") or 0.0)


def _lens(model, focal_px, intrinsics) -> ZoomDistortion | None:
    """The distortion per zoom of ``model`` (a :class:`ptzcal.model.PTZModel` with a zoom table of 2 steps or more,
    else None: the first frame's distortion, as without a model). It needs the first frame's focal length given,
    and distortion in ``intrinsics`` that is the table's at their fx (within 0.1 px over the image border)."""
    if model is None or len(getattr(model, "zoom_table", ())) < 2:
        return None
    if focal_px is None and intrinsics is None:
        raise InputError("the distortion per zoom of a model needs the first frame's focal length (its intrinsics "
                         "at the first frame's zoom)", source=model.source)
    lens = ZoomDistortion(model)
    if intrinsics is not None and (dist := tuple(getattr(intrinsics, "distortion", ()) or ())):
        f, c = intrinsics.fx, np.array([intrinsics.ox, intrinsics.oy])
        size = (intrinsics.image_width or round(2 * c[0] + 1), intrinsics.image_height or round(2 * c[1] + 1))
        table = lens.at(f)
        n = max(len(dist), len(table))
        own, other = np.pad(np.asarray(dist, float), (0, n - len(dist))), np.pad(table, (0, n - len(table)))
        shift_px = _distortion_shift_px((f, own), (f, other), c, size)
        if shift_px > 0.1 and not lens.focal_px[0] <= f <= lens.focal_px[-1]:
            raise InputError(f"the intrinsics' fx {f:g} px is beyond the zoom table's ({lens.focal_px[0]:g} to "
                             f"{lens.focal_px[-1]:g} px; extrapolated?): a distortion per zoom is not extrapolated "
                             "(beyond the table a frame gets its end step's), so extrapolation cannot be used with a "
                             "zoom table's distortion; give a zoom within the table", source=model.source)
        if shift_px > 0.1:
            raise InputError(f"the intrinsics' distortion {[round(x, 6) for x in dist]} is not the zoom table's at "
                             f"their fx {f:g} px ({[round(float(x), 6) for x in table]}): give the zoom of the first "
                             "frame (--zoom), whose intrinsics the table gives", source=model.source)
    return lens


class _WorkingSize:
    """Frames at the working resolution: the first frame (gray, full resolution) fixes the size, the scale ``s``
    (full-resolution pixels per working pixel, longer side at most ``WORK_MAX_SIDE``; ``x_full = (x + 0.5) s -
    0.5``) and the principal point ``c`` (default the image centre) and ``cw`` in working pixels."""

    def __init__(self, gray: np.ndarray, c=None):
        from .matching import downscale

        self.size = gray.shape
        self.c = np.array([(gray.shape[1] - 1) / 2.0, (gray.shape[0] - 1) / 2.0]) if c is None else np.asarray(c)
        self.first, self.s = downscale(gray, WORK_MAX_SIDE)
        self.work_size = (self.first.shape[1], self.first.shape[0])
        self.cw = (self.c + 0.5) / self.s - 0.5

    def resize(self, gray: np.ndarray, k: int) -> np.ndarray:
        """Frame ``k`` at the working resolution (INTER_AREA); InputError when its size is not the first's."""
        import cv2

        if gray.shape != self.size:
            raise InputError(f"frame {k} is {gray.shape[1]}x{gray.shape[0]}, the first was "
                             f"{self.size[1]}x{self.size[0]}")
        if self.s == 1.0:
            return gray
        return cv2.resize(gray, self.work_size, interpolation=cv2.INTER_AREA)


class ZoomDistortion:
    """The lens distortion at a focal length, from a PTZ model's zoom table (``ptzcal selfcal`` writes one whose
    steps have their own k1, k2: 0 where the images did not see it).

    The distortion of a frame of focal ``f`` is the model's at the zoom ``z`` with ``fx(z) = f``: the model's own
    interpolation over zoom (:meth:`ptzcal.model.PTZModel.evaluate`, PCHIP) sampled at ``ZOOM_SAMPLES`` zoom values,
    ``fx`` inverted on those samples (linearly between them). A focal length beyond the table's takes its end
    step's distortion. The table's fx must be monotone in zoom (else a focal length does not tell the zoom).

    >>> from ptzcal.model import PTZModel, ZoomStep
    >>> m = PTZModel(image_width=640, image_height=360, zoom_table=(
    ...     ZoomStep(0, 500, 500, 319.5, 179.5, distortion_model="plumb_bob", distortion=(-0.2, 0.04, 0, 0, 0)),
    ...     ZoomStep(1, 1000, 1000, 319.5, 179.5, distortion_model="plumb_bob", distortion=(0, 0, 0, 0, 0))))
    >>> lens = ZoomDistortion(m)
    >>> float(lens.at(500.0)[0]), float(lens.at(1000.0)[0]), float(lens.at(2000.0)[0])
    (-0.2, 0.0, 0.0)
    """

    def __init__(self, model, samples: int | None = None):
        if len(getattr(model, "zoom_table", ())) < 2:
            raise InputError("a distortion per zoom needs a model with a zoom table of 2 steps at least",
                             source=getattr(model, "source", None))
        lo, hi = model.zoom_range
        v = model.evaluate(np.linspace(lo, hi, samples or ZOOM_SAMPLES))
        fx, dist = np.asarray(v["fx"], float), np.asarray(v["distortion"], float)
        step = np.diff(fx)
        if not (np.all(step > 0) or np.all(step < 0)):
            fxs = ", ".join(f"{q.fx:g}" for q in model.zoom_table)
            raise InputError(f"the zoom table's fx is not monotone in zoom ({fxs} px): a frame's focal length does "
                             "not tell its zoom, nor its distortion", source=model.source, key="ptz.zoom")
        order = np.argsort(fx)
        self.focal_px, self.coefficients = fx[order], dist[order]
        self.zoom = np.linspace(lo, hi, len(fx))[order]
        self.source = model.source

    def at(self, focal_px: float) -> np.ndarray:
        """The coefficients (n,) at ``focal_px`` (full-resolution pixels)."""
        i, w = self._between(focal_px)
        return (1 - w) * self.coefficients[i - 1] + w * self.coefficients[i]

    def zoom_at(self, focal_px: float) -> float:
        """The zoom value whose fx is ``focal_px`` (the table's end beyond its focal range)."""
        i, w = self._between(focal_px)
        return float((1 - w) * self.zoom[i - 1] + w * self.zoom[i])

    def _between(self, focal_px: float) -> tuple[int, float]:
        f = float(np.clip(focal_px, self.focal_px[0], self.focal_px[-1]))
        i = int(np.clip(np.searchsorted(self.focal_px, f), 1, len(self.focal_px) - 1))
        return i, (f - self.focal_px[i - 1]) / (self.focal_px[i] - self.focal_px[i - 1])


def _distortion_shift_px(a, b, c, size) -> float:
    """Largest distance (px) between where two lenses ``a`` and ``b``, each ``(focal px, coefficients)`` with the
    principal point ``c``, put the distorted image of the same ideal pixel, over the border of an image of ``size``
    (w, h) (corners and edge midpoints: radial and tangential distortion grow outwards)."""
    import cv2

    w, h = size
    border = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1], [(w - 1) / 2, 0], [(w - 1) / 2, h - 1],
                       [0, (h - 1) / 2], [w - 1, (h - 1) / 2]], float)
    out = []
    for f, d in (a, b):
        rays = np.c_[(border - c) / f, np.ones(len(border))]
        px, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), _K(f, c), np.asarray(d, float))
        out.append(px.reshape(-1, 2))
    return float(np.max(np.linalg.norm(out[0] - out[1], axis=1)))


def _undistortion_maps(f: float, c, distortion, size):
    """``cv2.remap`` maps (fixed point) of an image of ``size`` (w, h) from a lens with ``distortion`` to the ideal
    pinhole camera with the same K (focal ``f``, principal point ``c``), and the mask (h, w) of pixels at least a
    Lucas-Kanade window inside the part that has source pixels."""
    import cv2

    K = _K(f, c)
    mx, my = cv2.initUndistortRectifyMap(K, np.asarray(distortion, float), None, K, size, cv2.CV_32FC1)
    w, h = size
    m = FAST_WINDOW
    valid = (mx >= m) & (mx <= w - 1 - m) & (my >= m) & (my <= h - 1 - m)
    m1, m2 = cv2.convertMaps(mx, my, cv2.CV_16SC2)
    return m1, m2, valid


def _track_rows(frames, tracker: Tracker, draw_tmp: str | None, draw_name: str | None, fps: float, progress,
                count: int | None) -> list[dict]:
    """The CSV rows of every frame, the overlay of each appended to the video ``draw_tmp`` (the temporary file of
    the output ``draw_name``) when given."""
    rows, writer = [], None
    try:
        for k, frame in enumerate(frames):
            r = tracker.push(frame)
            rows.append(r.row())
            if draw_tmp is not None:
                writer = _draw_frame(writer, draw_tmp, draw_name, tracker.undistort_frame(frame), r, tracker.c, fps)
            if progress:
                progress(k + 1, count)
    finally:
        if writer is not None:
            writer.release()
    if progress:
        progress(-1, count)
    return rows


#: the suffixes of an overlay video (MPEG-4 in an MP4 or QuickTime container)
OVERLAY_SUFFIXES = (".mp4", ".m4v", ".mov")


def _overlay_target(path: str) -> str:
    """``path`` when its suffix names an MPEG-4 container (``OVERLAY_SUFFIXES``), else InputError: the overlay is
    MPEG-4 whatever the name says."""
    if os.path.splitext(os.fspath(path))[1].lower() not in OVERLAY_SUFFIXES:
        raise InputError(f"cannot write {path}: the overlay is an MPEG-4 video; name it "
                         f"{' or '.join(OVERLAY_SUFFIXES)}")
    return path


def _draw_frame(writer, tmp: str, name: str, frame, result, c, fps):
    """Append the overlay of one frame to the video file ``tmp`` (the output ``name``'s temporary file); the
    ``cv2.VideoWriter``, opened on the first frame."""
    import cv2

    from .track_draw import draw_overlay

    img = draw_overlay(frame, result, c)
    if writer is None:
        writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (img.shape[1], img.shape[0]))
        if not writer.isOpened():
            raise InputError("OpenCV cannot write an MPEG-4 video there", source=name)
    writer.write(img)
    return writer


def _summary(rows, tracker: Tracker, elapsed: float, name: str, outputs: TrackOutputs) -> dict:
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    good = [r for r in rows if r["status"] != "lost"]
    last = good[-1] if good else None
    out = {"source": name, "frames": len(rows), "statuses": counts, "keyframes": len(tracker.keyframes),
           "frames_per_second": len(rows) / elapsed if elapsed > 0 else None,
           "median_rms_px": float(np.median([r["rms_px"] for r in good[1:]])) if len(good) > 1 else None,
           "median_inliers": float(np.median([r["inliers"] for r in good])) if good else None}
    if last is not None:
        out["last"] = {k: last[k] for k in ("frame", "pan_deg", "tilt_deg", "roll_deg", "focal_px")}
    out["outputs"] = {k: v for k, v in (("csv", outputs.csv), ("plot", outputs.plot), ("draw", outputs.draw)) if v}
    return out


def _stderr_bar(done: int, count: int | None) -> None:
    import sys

    if done < 0:
        sys.stderr.write("\n")
    elif done == 1 or done % 10 == 0 or done == count:
        width = 30
        if count:
            fill = int(width * done / count)
            sys.stderr.write(f"\rtracking [{'#' * fill}{'.' * (width - fill)}] {done}/{count} frames")
        else:
            sys.stderr.write(f"\rtracking {done} frames")
    sys.stderr.flush()


__all__ = ["FocalSelfCalibration", "FrameResult", "MIN_INLIERS", "STATUSES", "TrackOutputs", "Tracker",
           "ZoomDistortion", "angles_from_base", "check_start_tilt", "open_frames", "run_track",
           "self_calibrate_first_focal", "track"]
