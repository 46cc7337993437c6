"""Pan, tilt, roll and focal length of a PTZ camera in every frame of a video (``ptzcal track``).

Method (design section 9.4), built on the Lucas-Kanade machinery of :mod:`ptzcal.matching`:

- **Keyframes.** A keyframe keeps its gray image, corners at whole pixels spread over the frame, its pose
  ``B`` (camera-to-base rotation) and focal length, and (when needed) ORB descriptors. Every frame is fitted
  against the current keyframe, not the previous frame, so errors do not accumulate from frame to frame.
- **Prediction.** The pose and focal of the next frame are predicted by the last motion (constant angular rate
  and zoom rate); the keyframe-to-frame homography ``K_t B_t^T B_k K_k^-1`` of that prediction starts
  :func:`ptzcal.matching.refine_correspondences` (pyramidal, forward-backward checked Lucas-Kanade; MAGSAC on
  the first pass removes what moves on its own: players, cars, people).
- **Fit.** Rotation (3 parameters about the prediction) and the frame's focal length (zoom) by
  Levenberg-Marquardt with a soft-L1 loss (:mod:`ptzcal.geometry.small_lsq`) on ``x_t - pi(K_t B_t^T B_k K_k^-1
  x_k)``; standard errors ``sigma^2 (J^T J)^-1`` propagated to pan, tilt, roll and focal, plus the keyframe's own.
- **New keyframe** when fewer than ``KEYFRAME_FRACTION`` of the keyframe's corners are still tracked or the zoom
  changed by more than ``KEYFRAME_ZOOM``; before creating one, an **earlier keyframe** that sees the same
  directions at a similar zoom is tried first (loop closure: the estimate goes back to that keyframe's pose
  instead of drifting on; status ``relocalized``).
- **Lost and relocalized.** A frame with fewer than ``MIN_INLIERS`` inliers (a cut, a fade to black, the lens
  covered) is reported ``lost`` with no pose, never as a jump. The following frames are matched by ORB
  descriptors against the keyframes (nearest pose first); when one matches, tracking resumes from it
  (``relocalized``).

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

import glob
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .geometry.rotations import base_from_camera, nearest_rotation, pan_tilt_from_direction, rotation_from_rotvec

#: fewest inlier correspondences for a frame to count as tracked
MIN_INLIERS = 30
#: a new keyframe when fewer than this fraction of the keyframe's corners are in view, or the zoom changed more
KEYFRAME_FRACTION = 0.55
KEYFRAME_ZOOM = 1.25
#: corners per keyframe, and the relocalization budget (keyframes tried per lost frame)
KEYFRAME_CORNERS = 500
RELOCALIZE_TRIES = 3
#: a relocalization is accepted with this many inliers at least and an inlier RMS of at most this (working px):
#: a wrong ORB homography (another scene during a cut) leaves about MIN_INLIERS inliers at 4-5 px, a right one
#: tenths of a pixel. The bar is lower than a tracked frame's keyframe bar (3 MIN_INLIERS): after a cut the camera
#: may have moved to the edge of every keyframe, and a new keyframe is made at once from the relocalized frame.
RELOCALIZE_MIN_INLIERS = 40
RELOCALIZE_MAX_RMS_PX = 1.0
#: frames between two looks for a better anchored keyframe (loop closure) while tracking
LOOP_CHECK_FRAMES = 10
#: soft-L1 scale of the per-frame fit (px) and the Lucas-Kanade passes per frame
LOSS_SCALE_PX = 0.5
PASSES = 2
#: pyramid levels of the first Lucas-Kanade pass when tracking (the prediction is within a few pixels) and when
#: relocalizing (an ORB homography, within a few pixels too, but of a frame further away)
TRACK_LEVELS, RELOCALIZE_LEVELS = 1, 2
#: frames are tracked at this longer side (px) at most: at 1280x720 the Lucas-Kanade and warping work is 4x less,
#: and the per-frame error (a few 1e-4 deg) stays far below what a video needs
WORK_MAX_SIDE = 640
STATUSES = ("tracked", "keyframe", "lost", "relocalized")


@dataclass
class FrameResult:
    """One frame's estimate: angles in degrees (``nan`` when lost), focal in pixels, standard errors, the number of
    inlier correspondences, their RMS residual (px), ``status`` (``tracked``, ``keyframe``, ``lost``,
    ``relocalized``) and the keyframe it was fitted against (-1 when lost)."""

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

    def row(self) -> dict:
        """The CSV row (``ptzcal.io.track_csv.TRACK_COLUMNS``)."""
        from .io.track_csv import TRACK_COLUMNS

        return {k: getattr(self, k) for k in TRACK_COLUMNS}


@dataclass
class Keyframe:
    index: int
    frame: int
    gray: np.ndarray
    corners: np.ndarray
    B: np.ndarray
    focal_px: float
    var: np.ndarray                       # variances of (pan, tilt, roll) rad^2 and of log focal
    orb: tuple | None = None


def angles_from_base(B: np.ndarray) -> tuple[float, float, float]:
    """Pan, tilt, roll (radians) of a camera-to-base rotation ``B = Ry(pan) Rx(tilt) Rz(roll)``."""
    from .geometry.rotations import Rx, Ry

    pan, tilt = pan_tilt_from_direction(B[:, 2])
    M = (Ry(pan) @ Rx(tilt)).T @ B
    return float(pan), float(tilt), float(np.arctan2(M[1, 0], M[0, 0]))


def _K(f: float, c: np.ndarray) -> np.ndarray:
    return np.array([[f, 0.0, c[0]], [0.0, f, c[1]], [0.0, 0.0, 1.0]])


class Tracker:
    """Frame-by-frame tracker (module docstring); :meth:`push` one frame at a time, get a :class:`FrameResult`.

    ``focal_px``: focal length of the first frame (square pixels); ``principal_point`` (default: the image centre);
    ``start_pan_deg``, ``start_tilt_deg``: the head's pose at the first frame (default 0, 0: angles relative to it).
    """

    def __init__(self, focal_px: float, principal_point=None, start_pan_deg: float = 0.0,
                 start_tilt_deg: float = 0.0, fps: float = 30.0):
        from .geometry.validate import as_finite, as_positive

        self.f0 = as_positive(focal_px, "focal_px", "pixels")
        self.c = None if principal_point is None else np.asarray(as_finite(principal_point, "principal point"), float)
        self.s = None                                           # full-resolution pixels per working pixel
        self.cw = None                                          # principal point in working pixels
        self.B0 = base_from_camera(np.radians(float(as_finite(start_pan_deg, "start pan"))),
                                   np.radians(float(as_finite(start_tilt_deg, "start tilt"))))
        self.fps = as_positive(fps, "fps")
        self.keyframes: list[Keyframe] = []
        self.current: Keyframe | None = None
        self.history: list[tuple[np.ndarray, float]] = []    # last good (B, f), most recent last
        self.n = 0
        self.lost_run = 0
        self.last_loop_check = 0

    # ------------------------------------------------------------------------------------------ public
    def push(self, image: np.ndarray, time_s: float | None = None) -> FrameResult:
        """Estimate the pose of the next frame (gray or BGR uint8 array)."""
        gray = self._working(_gray(image, self.n))
        k, self.n = self.n, self.n + 1
        t = k / self.fps if time_s is None else float(time_s)
        if self.current is None:
            kf = self._new_keyframe(gray, k, self.B0, self.f0 / self.s, np.zeros(4))
            return self._result(k, t, kf.B, kf.focal_px, np.zeros(4), len(kf.corners), 0.0, "keyframe", kf)
        out = self._track(gray, k, t) if self.lost_run == 0 else None
        if out is None:
            out = self._relocalize(gray, k, t)
        if out is None:
            self.lost_run += 1
            nan = float("nan")
            return FrameResult(k, t, nan, nan, nan, nan, nan, nan, nan, nan, 0, nan, "lost")
        self.lost_run = 0
        return out

    # ------------------------------------------------------------------------------------------ steps
    def _working(self, gray: np.ndarray) -> np.ndarray:
        """The frame at the working resolution (INTER_AREA); the first frame fixes the size and the scale."""
        import cv2

        from .matching import downscale

        if self.s is None:
            self.size = gray.shape
            if self.c is None:
                self.c = np.array([(gray.shape[1] - 1) / 2.0, (gray.shape[0] - 1) / 2.0])
            small, self.s = downscale(gray, WORK_MAX_SIDE)
            self.work_size = (small.shape[1], small.shape[0])
            self.cw = (self.c + 0.5) / self.s - 0.5
            return small
        if gray.shape != self.size:
            raise InputError(f"frame {self.n} is {gray.shape[1]}x{gray.shape[0]}, the first was "
                             f"{self.size[1]}x{self.size[0]}")
        return gray if self.s == 1.0 else cv2.resize(gray, self.work_size, interpolation=cv2.INTER_AREA)

    def _predict(self) -> tuple[np.ndarray, float]:
        if len(self.history) < 2:
            return self.history[-1] if self.history else (self.current.B, self.current.focal_px)
        (Ba, fa), (Bb, fb) = self.history[-2], self.history[-1]
        # same rotation and zoom rate as the last step; re-orthonormalized, or rounding errors grow threefold a frame
        return nearest_rotation(Bb @ (Ba.T @ Bb)), fb * fb / fa

    def _track(self, gray, k, t) -> FrameResult | None:
        B_pred, f_pred = self._predict()
        fit = self._fit(self.current, gray, B_pred, f_pred)
        if fit is None:
            return None
        status = "tracked"
        kf = self.current
        needs = self._needs_keyframe(kf, fit)
        if needs or k - self.last_loop_check >= LOOP_CHECK_FRAMES:
            self.last_loop_check = k
            old = self._loop_closure(gray, fit, kf)
            if old is not None:
                fit, kf, status = old[0], old[1], "relocalized"
                self.current = kf
                needs = False
        if needs:
            kf = self._new_keyframe(gray, k, fit["B"], fit["f"], fit["var"])
            status = "keyframe"
        return self._result(k, t, fit["B"], fit["f"], fit["var"], fit["inliers"], fit["rms"], status, kf,
                            fit["pts"])

    def _needs_keyframe(self, kf: Keyframe, fit: dict) -> bool:
        """True when the frame sees too little of the keyframe: fewer than ``KEYFRAME_FRACTION`` of its corners
        project into the frame (by the pose, so occluders do not count), the zoom changed by more than
        ``KEYFRAME_ZOOM``, or fewer than 3 ``MIN_INLIERS`` are left."""
        if fit["inliers"] < 3 * MIN_INLIERS or not 1 / KEYFRAME_ZOOM < fit["f"] / kf.focal_px < KEYFRAME_ZOOM:
            return True
        return self._visible_fraction(kf, fit["B"], fit["f"]) < KEYFRAME_FRACTION

    def _visible_fraction(self, kf: Keyframe, B, f) -> float:
        H = _K(f, self.cw) @ B.T @ kf.B @ np.linalg.inv(_K(kf.focal_px, self.cw))
        x = np.c_[kf.corners, np.ones(len(kf.corners))] @ H.T
        with np.errstate(divide="ignore", invalid="ignore"):
            u = x[:, :2] / x[:, 2:3]
        w, h = self.work_size
        inside = (x[:, 2] > 0) & np.all((u >= 0) & (u <= [w - 1, h - 1]), axis=1)
        return float(inside.mean()) if len(inside) else 0.0

    def _loop_closure(self, gray, fit, current: Keyframe):
        """Fit against the earliest keyframe that sees the same directions at a similar zoom and is better anchored
        than ``current`` (smaller pan/tilt variance: fewer keyframe links from the first frame). Returns
        ``(fit, keyframe)`` or None."""
        for kf in self.keyframes:
            if kf is current or kf.var[:2].sum() >= current.var[:2].sum() or not self._overlaps(kf, fit["B"], fit["f"]):
                continue
            if self._visible_fraction(kf, fit["B"], fit["f"]) < KEYFRAME_FRACTION:
                continue
            again = self._fit(kf, gray, fit["B"], fit["f"])
            if again is not None and not self._needs_keyframe(kf, again):
                return again, kf
        return None

    def _overlaps(self, kf: Keyframe, B, f) -> bool:
        axis = float(np.degrees(np.arccos(np.clip(kf.B[:, 2] @ B[:, 2], -1, 1))))
        half_fov = float(np.degrees(np.arctan(self.cw[0] / max(f, kf.focal_px))))
        return axis < 0.5 * half_fov and 1 / KEYFRAME_ZOOM < f / kf.focal_px < KEYFRAME_ZOOM

    def _relocalize(self, gray, k, t) -> FrameResult | None:
        """ORB matches of the frame against the keyframes, nearest pose first; tracking resumes from the first that
        matches."""
        from . import matching

        pts, desc = matching.orb_features(gray)
        if len(pts) < matching.MIN_COARSE_INLIERS // 2:
            return None
        B_ref = self.history[-1][0] if self.history else self.current.B
        order = sorted(self.keyframes, key=lambda kf: -float(kf.B[:, 2] @ B_ref[:, 2]))
        for kf in order[:RELOCALIZE_TRIES]:
            for H in self._orb_homographies(kf, pts, desc):
                B0, f0 = self._pose_from_homography(kf, H)
                fit = self._fit(kf, gray, B0, f0, H)
                if fit is None or fit["inliers"] < RELOCALIZE_MIN_INLIERS or fit["rms"] > RELOCALIZE_MAX_RMS_PX:
                    continue
                self.current = kf
                self.history = []
                if self._needs_keyframe(kf, fit):                  # at the edge of kf: track on from this frame
                    kf = self._new_keyframe(gray, k, fit["B"], fit["f"], fit["var"])
                return self._result(k, t, fit["B"], fit["f"], fit["var"], fit["inliers"], fit["rms"],
                                    "relocalized", kf, fit["pts"])
        return None

    def _orb_homographies(self, kf: Keyframe, pts, desc, tries: int = 3):
        """Homographies keyframe -> frame from ORB matches, strongest first: MAGSAC, then MAGSAC again on what the
        previous ones left (moving objects seen in both images give a homography of their own)."""
        import cv2

        from . import matching

        if kf.orb is None:
            kf.orb = matching.orb_features(kf.gray)
        i1, i2 = matching.match_binary(kf.orb[1], desc)
        x1, x2 = kf.orb[0][i1], pts[i2]
        for _ in range(tries):
            if len(x1) < MIN_INLIERS:
                return
            H, mask = cv2.findHomography(x1, x2, cv2.USAC_MAGSAC, matching.COARSE_THRESHOLD_PX, maxIters=5000,
                                         confidence=0.999)
            if H is None or mask is None or mask.sum() < MIN_INLIERS or not np.all(np.isfinite(H)):
                return
            yield H / H[2, 2]
            out = ~mask.ravel().astype(bool)
            x1, x2 = x1[out], x2[out]

    def _pose_from_homography(self, kf: Keyframe, H) -> tuple[np.ndarray, float]:
        """Initial pose and focal of a frame from a keyframe-to-frame homography ``H ~ K_t R K_k^-1``."""
        Kk = _K(kf.focal_px, self.cw)
        M = np.linalg.inv(_K(1.0, self.cw)) @ H @ Kk                  # = s diag(f_t, f_t, 1) R (rows of R: unit)
        n = np.linalg.norm(M, axis=1)
        f = float(np.clip((n[0] + n[1]) / (2 * n[2]), 0.2 * kf.focal_px, 5 * kf.focal_px))
        R = nearest_rotation(np.linalg.inv(_K(f, self.cw)) @ H @ Kk)
        if np.linalg.det(R) < 0:
            R = -R
        return kf.B @ R.T, f

    def _fit(self, kf: Keyframe, gray, B_pred, f_pred, H=None) -> dict | None:
        """Lucas-Kanade correspondences keyframe -> frame from the predicted pose, then the rotation + focal fit."""
        from . import matching

        Kk = _K(kf.focal_px, self.cw)
        predicted = H is None
        if H is None:
            H = _K(f_pred, self.cw) @ B_pred.T @ kf.B @ np.linalg.inv(Kk)
        levels = TRACK_LEVELS if predicted else RELOCALIZE_LEVELS
        x1, x2, _, _ = matching.refine_correspondences(kf.gray, gray, H / H[2, 2], kf.corners, passes=PASSES,
                                                       levels=levels)
        if len(x1) < MIN_INLIERS:
            return None
        return _fit_pose(kf, x1, x2, B_pred, f_pred, self.cw)

    def _new_keyframe(self, gray, k, B, f, var) -> Keyframe:
        from . import matching

        corners = matching.corners_for_tracking(gray, KEYFRAME_CORNERS)
        kf = Keyframe(len(self.keyframes), k, gray, corners, B, float(f), np.asarray(var, dtype=np.float64))
        self.keyframes.append(kf)
        self.current = kf
        return kf

    def _result(self, k, t, B, f, var, inliers, rms, status, kf, pts=None) -> FrameResult:
        self.history = (self.history + [(B, f)])[-2:]
        pan, tilt, roll = angles_from_base(B)
        se = np.sqrt(np.maximum(var, 0))
        f_full = float(f * self.s)                                     # working to full-resolution pixels
        pts = None if pts is None else (pts + 0.5) * self.s - 0.5
        return FrameResult(k, t, float(np.degrees(pan)), float(np.degrees(tilt)), float(np.degrees(roll)), f_full,
                           float(np.degrees(se[0])), float(np.degrees(se[1])), float(np.degrees(se[2])),
                           f_full * float(se[3]), int(inliers), float(rms * self.s), status, kf.index, pts)


def _fit_pose(kf: Keyframe, x1, x2, B_pred, f_pred, c) -> dict | None:
    """Rotation (about ``B_pred``) and focal (about ``f_pred``) of a frame from keyframe matches; variances of
    (pan, tilt, roll, log f) including the keyframe's."""
    from .geometry.small_lsq import least_squares

    Kk_inv = np.linalg.inv(_K(kf.focal_px, c))
    rays = np.c_[x1, np.ones(len(x1))] @ Kk_inv.T @ kf.B.T           # keyframe rays in the base frame (N, 3)

    def pose(p):
        return B_pred @ _rodrigues(p[:3]), f_pred * np.exp(p[3])

    def residuals(p, sel=slice(None)):
        B, f = pose(p)
        r = rays[sel] @ B                                               # camera-t rays (B^T d per row)
        return (f * r[:, :2] / r[:, 2:3] + c - x2[sel]).ravel()

    with np.errstate(all="ignore"):
        robust = least_squares(residuals, np.zeros(4), loss="soft_l1", f_scale=LOSS_SCALE_PX)
        res = robust.fun.reshape(-1, 2)
        norm = np.hypot(res[:, 0], res[:, 1])
        keep = norm <= max(3.0 * 1.4826 * np.median(norm), 3 * LOSS_SCALE_PX)
        if keep.sum() < MIN_INLIERS:
            return None
        sol = least_squares(residuals, robust.x, kwargs={"sel": keep})
    if not np.all(np.isfinite(sol.x)):
        return None
    J = sol.jac
    dof = max(J.shape[0] - 4, 1)
    sigma2 = float(sol.fun @ sol.fun / dof)
    try:
        cov = np.linalg.inv(J.T @ J) * sigma2
    except np.linalg.LinAlgError:
        return None
    B, f = pose(sol.x)
    var = _angle_variances(B_pred, sol.x, cov) + kf.var
    return {"B": B, "f": float(f), "var": var, "inliers": int(keep.sum()),
            "rms": float(np.sqrt(np.mean(sol.fun ** 2) * 2)), "pts": x2[keep]}


def _rodrigues(r: np.ndarray) -> np.ndarray:
    """Rotation matrix of one rotation vector (the inner loop of the per-frame fit; rotation_from_rotvec validates
    and batches, which costs more than the maths here)."""
    t = float(np.sqrt(r @ r))
    a = np.sinc(t / np.pi)
    b = 0.5 * np.sinc(t / (2 * np.pi)) ** 2
    X = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return np.cos(t) * np.eye(3) + a * X + b * np.outer(r, r)


def _angle_variances(B_pred, p, cov) -> np.ndarray:
    """Variances of (pan, tilt, roll, log f) from the covariance of (rotation vector, log f) (numerical Jacobian)."""
    a0 = np.array(angles_from_base(B_pred @ rotation_from_rotvec(p[:3])))
    J = np.zeros((3, 3))
    for i in range(3):
        q = p[:3].copy()
        q[i] += 1e-7
        J[:, i] = (np.array(angles_from_base(B_pred @ rotation_from_rotvec(q))) - a0) / 1e-7
    c3 = J @ cov[:3, :3] @ J.T
    return np.array([c3[0, 0], c3[1, 1], c3[2, 2], cov[3, 3]])


def _gray(image, k: int) -> np.ndarray:
    import cv2

    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3) or image.size == 0:
        what = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise InputError(f"frame {k} must be a uint8 image (H, W) or (H, W, 3), got {what}")
    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    return image


# ------------------------------------------------------------------------------------------------ frame sources
def open_frames(source) -> tuple[Iterator[np.ndarray], float, int | None, str]:
    """Frames of a video file (anything ``cv2.VideoCapture`` reads), a glob pattern or a list of image files, or an
    iterable of arrays. Returns ``(frames, fps, frame count or None, name)``; InputError naming the source when it
    cannot be read."""
    if isinstance(source, (str, os.PathLike)) and not any(ch in os.fspath(source) for ch in "*?["):
        path = os.fspath(source)
        if not os.path.exists(path):
            raise InputError("video not found", source=path)
        if os.path.isdir(path):
            files = sorted(glob.glob(os.path.join(path, "*")))
            return _image_files(files, path)
        return _video(path)
    if isinstance(source, (str, os.PathLike)):
        files = sorted(glob.glob(os.fspath(source)))
        if not files:
            raise InputError("no frames match the pattern", source=os.fspath(source))
        return _image_files(files, os.fspath(source))
    if isinstance(source, (list, tuple)) and source and all(isinstance(s, (str, os.PathLike)) for s in source):
        return _image_files([os.fspath(s) for s in source], os.fspath(source[0]))
    return iter(source), 30.0, len(source) if hasattr(source, "__len__") else None, "frames"


def _video(path: str):
    import cv2

    from .io.images import native_stderr

    with native_stderr() as said:  # FFmpeg prints its own line ("moov atom not found") on fd 2
        cap = cv2.VideoCapture(path)
        opened = cap.isOpened()
    if not opened:
        detail = f": {said[0]}" if said else ""
        raise InputError(f"cannot read as a video (OpenCV's VideoCapture opened nothing{detail})", source=path)
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None

    def frames():
        try:
            while True:
                ok, frame = cap.read()
                if not ok:
                    return
                yield frame
        finally:
            cap.release()

    first = frames()
    return first, float(fps if np.isfinite(fps) and fps > 0 else 30.0), count, path


def _image_files(files, name):
    from .io.images import read_image

    if not files:
        raise InputError("no frames found", source=name)

    def frames():
        for f in files:
            yield read_image(f, gray=False)  # converted to gray like video frames (cvtColor)

    return frames(), 30.0, len(files), name


def track(frames_or_path, focal_px: float | None = None, intrinsics=None, start_pan_deg: float = 0.0,
          start_tilt_deg: float = 0.0, fps: float | None = None) -> Iterator[FrameResult]:
    """Yield a :class:`FrameResult` per frame of a video path, a glob / list of image files, or an iterable of
    arrays (a live stream can be fed frame by frame).

    Focal length of the first frame: ``focal_px`` (square pixels, principal point at the image centre) or
    ``intrinsics`` (an :class:`ptzcal.geometry.camera.Intrinsics`: fx and the principal point are used; a
    distorted lens is refused, undistort first). One of the two is required: a rotating camera's focal length is
    not observable until it has turned, and a stream cannot wait.
    """
    focal_px, c = _first_focal(focal_px, intrinsics)
    frames, source_fps, _, _ = open_frames(frames_or_path)
    tracker = Tracker(focal_px, c, start_pan_deg, start_tilt_deg, fps or source_fps)
    for frame in frames:
        yield tracker.push(frame)


@dataclass
class TrackOutputs:
    """Files :func:`run_track` writes: the CSV (required), the plot PNG and the overlay video (optional)."""

    csv: str
    plot: str | None = None
    draw: str | None = None


def run_track(source, outputs: TrackOutputs, focal_px: float | None = None, intrinsics=None,
              start_pan_deg: float = 0.0, start_tilt_deg: float = 0.0, fps: float | None = None,
              progress: Callable[[int, int | None], None] | bool | None = None) -> dict:
    """Track every frame of ``source`` (see :func:`track`), write ``outputs``, return the summary mapping.

    ``progress``: a callable ``(frames done, frame count or None)`` called after each frame, or True for a
    one-line progress bar on stderr. The summary: frame count, statuses, keyframes, the last pose, the median
    rms, the processing rate (frames per second, whole loop including decoding) and the files written.
    """
    import time

    from .io.track_csv import write_track_csv

    if progress is True:
        progress = _stderr_bar
    frames, source_fps, count, name = open_frames(source)
    fps = fps or source_fps
    focal_px, c = _first_focal(focal_px, intrinsics)
    tracker = Tracker(focal_px, c, start_pan_deg, start_tilt_deg, fps)
    rows, results, writer = [], [], None
    t0 = time.perf_counter()
    try:
        for k, frame in enumerate(frames):
            r = tracker.push(frame)
            rows.append(r.row())
            if outputs.plot or outputs.draw:
                results.append(r)
            if outputs.draw:
                writer = _draw_frame(writer, outputs.draw, frame, r, tracker.c, fps)
            if progress:
                progress(k + 1, count)
    finally:
        if writer is not None:
            writer[0].release()
    elapsed = time.perf_counter() - t0
    if progress:
        progress(-1, count)
    if not rows:
        raise InputError("no frames could be read", source=name)
    write_track_csv(outputs.csv, rows)
    if outputs.plot:
        from .io.atomic import write_png
        from .track_draw import plot_track

        write_png(outputs.plot, plot_track(rows))
    if writer is not None:
        _commit_video(writer[1], outputs.draw)
    return _summary(rows, tracker, elapsed, name, outputs)


def _first_focal(focal_px, intrinsics):
    if (focal_px is None) == (intrinsics is None):
        raise InputError("track needs the first frame's focal length: give focal_px or intrinsics (one of them)")
    if intrinsics is None:
        return focal_px, None
    if getattr(intrinsics, "distortion", None) and any(float(d) != 0 for d in intrinsics.distortion):
        raise InputError("track models an undistorted pinhole camera; the intrinsics have lens distortion "
                         "(undistort the frames first)")
    if abs(intrinsics.fx - intrinsics.fy) > 1e-6 * intrinsics.fx or abs(intrinsics.skew) > 0:
        raise InputError(f"track assumes square pixels without skew; the intrinsics have fx {intrinsics.fx:g}, "
                         f"fy {intrinsics.fy:g}, skew {intrinsics.skew:g}")
    return intrinsics.fx, (intrinsics.ox, intrinsics.oy)


def _draw_frame(writer, path, frame, result, c, fps):
    """Append the overlay of one frame to the video at ``path`` (a temporary file next to it until the end)."""
    import cv2

    from .track_draw import draw_overlay

    img = draw_overlay(frame, result, c)
    if writer is None:
        import tempfile

        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".mp4", dir=folder)
        os.close(fd)
        w = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (img.shape[1], img.shape[0]))
        if not w.isOpened():
            os.unlink(tmp)
            raise InputError("OpenCV cannot write an MPEG-4 video there", source=path)
        writer = (w, tmp)
    writer[0].write(img)
    return writer


def _commit_video(tmp: str, path: str) -> None:
    from .io.atomic import write_bytes

    with open(tmp, "rb") as fh:
        data = fh.read()
    os.unlink(tmp)
    write_bytes(path, data)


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


__all__ = ["FrameResult", "MIN_INLIERS", "STATUSES", "TrackOutputs", "Tracker", "angles_from_base", "open_frames",
           "run_track", "track"]
