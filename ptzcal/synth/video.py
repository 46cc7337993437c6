"""Rendered PTZ videos with known truth: a camera turning and zooming over a photograph on the sphere of directions.

The photograph is a texture on the sphere of viewing directions of the head's base frame (OpenCV axes: x right,
y down, z forward), mapped equirectangularly about ``(azimuth0, elevation0)``: photo pixel ``(u, v)`` is the
direction of azimuth ``az0 + (u - cu) s`` and elevation ``el0 - (v - cv) s`` (``s`` degrees per photo pixel),
``d = (cos el sin az, -sin el, cos el cos az)``. Frame k of a camera with head pose ``B_k = Ry(pan) Rx(tilt)``
(camera to base) and focal ``f_k`` sees at pixel x the direction ``B_k K_k^-1 x``; the frame is that texture
sampled there (``cv2.remap``, bilinear: the texture is the bilinear interpolation of the photo).
Every frame is therefore an exact pure rotation (and zoom) of one
scene, whatever the pan range: the truth is the trajectory itself.

Trajectories: :func:`generated_trajectory` (smooth pans, tilts and zooms that come back to the start) or a
recorded one (:func:`ptzcal.io.trajectory.read_trajectory`, e.g. the UBC basketball PTZ data, sampled every
``step`` video frames: interpolated with a cubic spline). Moving occluders (:func:`occluders`): textured
rectangles that slide across the image independently of the camera (players, cars: outliers to a rotation),
covering a given fraction of the frame. Compression: each frame through JPEG at ``jpeg_quality``, and the
video through OpenCV's MPEG-4 writer (``mp4v``; the FFmpeg of the opencv wheel has no H.264 encoder).

>>> import numpy as np
>>> traj = generated_trajectory(50, fps=25.0, seed=1)
>>> traj["pan_deg"].shape, bool(abs(traj["pan_deg"][-1] - traj["pan_deg"][0]) < 1e-9)
((50,), True)
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.validate import as_rng
from ..io.track_csv import TRACK_COLUMNS  # noqa: F401 - the truth is written in the track format


def generated_trajectory(n_frames: int, fps: float = 30.0, pan_amplitude_deg: float = 20.0,
                         tilt_amplitude_deg: float = 5.0, tilt0_deg: float = -5.0, focal0_px: float = 1100.0,
                         zoom_ratio: float = 1.6, seed: int = 0) -> dict:
    """Smooth pan, tilt and focal length per frame that start and end at the same pose.

    Pan: ``A (sin(2 pi t / T) + 0.3 sin(6 pi t / T + phase))`` minus its value at 0 (T the duration, so the camera
    sweeps out and comes back); tilt likewise at a different rate; focal ``f0 zoom_ratio^(sin^2(2 pi t / T))``
    (zooms in and back out twice). Returns ``{"time_s", "pan_deg", "tilt_deg", "focal_px"}`` arrays (n_frames,).
    """
    if n_frames < 2:
        raise InputError(f"a video needs at least 2 frames, got {n_frames}")
    rng = as_rng(seed)
    t = np.arange(n_frames) / fps
    u = t / t[-1]                                                   # 0 .. 1 over the video
    ph = rng.uniform(0, 2 * np.pi, 2)

    def wave(a, k, phase):
        return a * (np.sin(2 * np.pi * u) + 0.3 * np.sin(2 * np.pi * k * u + phase))

    pan = wave(pan_amplitude_deg, 3, ph[0])
    tilt = wave(tilt_amplitude_deg, 2, ph[1]) * np.sin(np.pi * u)
    pan, tilt = pan - pan[0], tilt0_deg + tilt - tilt[0]
    focal = focal0_px * zoom_ratio ** (np.sin(2 * np.pi * u) ** 2)
    return {"time_s": t, "pan_deg": pan, "tilt_deg": tilt, "focal_px": focal}


def sweep_trajectory(n_frames: int, fps: float = 30.0, pan_sweep_deg: float = 120.0, tilt_amplitude_deg: float = 3.0,
                     tilt0_deg: float = -5.0, focal0_px: float = 2200.0, zoom_ratio: float = 1.3) -> dict:
    """A long pan that does not come back (no loop closure: what keyframe-to-keyframe errors accumulate on).

    Pan ``sweep (3 u^2 - 2 u^3)`` (``u`` 0 .. 1 over the video: at rest at both ends), tilt
    ``tilt0 + A sin(3 pi u)``, focal ``f0 zoom_ratio^(sin^2(pi u))`` (zooms in and back out once). Returns the
    dict of :func:`generated_trajectory`.

    >>> t = sweep_trajectory(100, pan_sweep_deg=90.0)
    >>> float(t["pan_deg"][0]), float(t["pan_deg"][-1])
    (0.0, 90.0)
    """
    if n_frames < 2:
        raise InputError(f"a video needs at least 2 frames, got {n_frames}")
    t = np.arange(n_frames) / fps
    u = t / t[-1]
    return {"time_s": t, "pan_deg": pan_sweep_deg * (3 * u ** 2 - 2 * u ** 3),
            "tilt_deg": tilt0_deg + tilt_amplitude_deg * np.sin(3 * np.pi * u),
            "focal_px": focal0_px * zoom_ratio ** (np.sin(np.pi * u) ** 2)}


def recorded_trajectory(pan_deg, tilt_deg, focal_px, step: int = 10, fps: float = 30.0,
                        n_frames: int | None = None, focal_scale: float = 1.0) -> dict:
    """A recorded trajectory sampled every ``step`` video frames, interpolated to every frame (cubic spline).

    ``focal_scale`` multiplies the recorded focal lengths (a recording made for another image width).
    """
    from scipy.interpolate import CubicSpline

    pan_deg, tilt_deg, focal_px = (np.asarray(a, dtype=np.float64) for a in (pan_deg, tilt_deg, focal_px))
    k = np.arange(len(pan_deg)) * step
    n = (k[-1] + 1) if n_frames is None else min(int(n_frames), k[-1] + 1)
    frames = np.arange(n)
    out = {"time_s": frames / fps}
    for name, v in (("pan_deg", pan_deg), ("tilt_deg", tilt_deg), ("focal_px", np.log(focal_px * focal_scale))):
        out[name] = CubicSpline(k, v)(frames)
    out["focal_px"] = np.exp(out["focal_px"])
    return out


class SphereTexture:
    """A photograph as an equirectangular texture on the sphere of directions (module docstring)."""

    def __init__(self, photo: np.ndarray, deg_per_px: float, azimuth0_deg: float = 0.0, elevation0_deg: float = 0.0):
        self.photo = photo
        self.s = np.radians(deg_per_px)
        self.az0, self.el0 = np.radians(azimuth0_deg), np.radians(elevation0_deg)
        self.cu, self.cv = (photo.shape[1] - 1) / 2.0, (photo.shape[0] - 1) / 2.0
        self._grid = None

    def render(self, B: np.ndarray, focal_px: float, size: tuple[int, int], distortion=None) -> np.ndarray:
        """The view (H, W[, C]) of a camera with camera-to-base rotation ``B`` (3, 3) and square-pixel focal
        ``focal_px``, principal point at the image centre, image ``size`` (width, height); ``distortion``: OpenCV's
        coefficients of its lens (each pixel sees the direction of its undistorted ray,
        :func:`ptzcal.geometry.aim.rays_from_pixels`)."""
        import cv2

        u, v = self._normalized(focal_px, size, distortion)
        M = np.asarray(B, dtype=np.float32)
        dx = M[0, 0] * u + M[0, 1] * v + M[0, 2]
        dy = M[1, 0] * u + M[1, 1] * v + M[1, 2]
        dz = M[2, 0] * u + M[2, 1] * v + M[2, 2]
        az = np.arctan2(dx, dz)
        el = np.arctan2(-dy, np.hypot(dx, dz))
        map_u = (self.cu + (az - self.az0) / self.s).astype(np.float32)
        map_v = (self.cv - (el - self.el0) / self.s).astype(np.float32)
        return cv2.remap(self.photo, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)

    def _normalized(self, focal_px: float, size, distortion):
        """Normalized ideal coordinates (x, y) (H, W) float32 of every pixel (cached for the last camera)."""
        key = (tuple(size), float(focal_px), None if distortion is None else tuple(float(d) for d in distortion))
        if self._grid is None or self._grid[0] != key:
            w, h = size
            u, v = np.meshgrid(np.arange(w, dtype=np.float64) - (w - 1) / 2,
                               np.arange(h, dtype=np.float64) - (h - 1) / 2)
            if key[2] is not None and any(key[2]):
                from ..geometry.aim import rays_from_pixels
                from ..geometry.camera import Intrinsics, distortion_model_for

                cam = Intrinsics(fx=focal_px, fy=focal_px, ox=(w - 1) / 2, oy=(h - 1) / 2,
                                 distortion_model=distortion_model_for(len(key[2])), distortion=key[2])
                rays = rays_from_pixels(cam, np.c_[u.ravel() + (w - 1) / 2, v.ravel() + (h - 1) / 2])
                x, y = rays[:, 0].reshape(h, w), rays[:, 1].reshape(h, w)
            else:
                x, y = u / focal_px, v / focal_px
            self._grid = (key, x.astype(np.float32), y.astype(np.float32))
        return self._grid[1], self._grid[2]


def occluders(n_frames: int, size: tuple[int, int], fraction: float, photo: np.ndarray, seed: int = 0,
              count: int = 4) -> list[dict]:
    """``count`` textured rectangles covering ``fraction`` of a (width, height) frame together, each sliding at its
    own constant velocity (bouncing at the borders). Returns dicts with ``patch`` (h, w[, C]), ``xy`` (n_frames, 2)
    top-left corners."""
    if not 0 <= fraction < 1:
        raise InputError(f"the occluded fraction must be in [0, 1), got {fraction}")
    rng = as_rng(seed)
    w, h = size
    out = []
    if fraction == 0:
        return out
    area = fraction * w * h / count
    for _ in range(count):
        aspect = rng.uniform(0.4, 1.0)                                  # taller than wide, like people
        pw, ph = int(np.sqrt(area * aspect)), int(np.sqrt(area / aspect))
        pw, ph = min(pw, w - 2), min(ph, h - 2)
        y0, x0 = rng.integers(0, photo.shape[0] - ph), rng.integers(0, photo.shape[1] - pw)
        patch = np.ascontiguousarray(photo[y0:y0 + ph, x0:x0 + pw][::-1])  # upside down: not the scene itself
        start = rng.uniform([0, 0], [w - pw, h - ph])
        vel = rng.uniform(-6, 6, 2)                                     # px per frame
        xy = start + vel * np.arange(n_frames)[:, None]
        span = np.array([w - pw, h - ph], dtype=np.float64)
        xy = span - np.abs(np.mod(xy, 2 * span) - span)                 # bounce
        out.append({"patch": patch, "xy": np.rint(xy).astype(int)})
    return out


def _paste(frame: np.ndarray, occ: list[dict], k: int) -> None:
    for o in occ:
        x, y = o["xy"][k]
        ph, pw = o["patch"].shape[:2]
        frame[y:y + ph, x:x + pw] = o["patch"]


def frame_distortions(distortion, n_frames: int) -> list | None:
    """The lens distortion of each of ``n_frames`` frames: ``distortion`` is None (a pinhole camera), OpenCV's
    coefficients (one lens at every focal length) or one row of coefficients per frame (a lens whose distortion
    changes with zoom, e.g. a PTZ model's at each frame's focal length). Each set is validated by
    :func:`ptzcal.geometry.camera.check_distortion` (the rule every camera file follows); InputError naming the frame
    otherwise.

    >>> frame_distortions((-0.1, 0.01, 0, 0), 2)
    [(-0.1, 0.01, 0.0, 0.0), (-0.1, 0.01, 0.0, 0.0)]
    """
    from ..geometry.camera import check_distortion, distortion_model_for

    if distortion is None:
        return None
    try:
        d = np.asarray(distortion, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"distortion must be numbers, got {distortion!r}", key="distortion") from None
    rows = [d] * n_frames if d.ndim == 1 else list(d) if d.ndim == 2 and len(d) == n_frames else None
    if rows is None:
        raise InputError(f"distortion must be one set of coefficients or one per frame ({n_frames} rows), got shape "
                         f"{d.shape}", key="distortion")
    out = []
    for k, row in enumerate(rows):
        try:
            check_distortion(distortion_model_for(len(row)), tuple(row))
        except InputError as exc:
            where = f"frame {k}: " if d.ndim == 2 else ""
            raise InputError(f"{where}{exc.reason}", key="distortion") from None
        out.append(tuple(float(c) for c in row))
    return out


def render_video(photo: np.ndarray, trajectory: dict, size: tuple[int, int] = (1280, 720),
                 deg_per_px: float | None = None, occluded: float = 0.0, jpeg_quality: int | None = 90,
                 seed: int = 0, cuts: tuple = (), distortion=None):
    """Yield ``(k, frame)`` for every frame of ``trajectory`` (see :func:`generated_trajectory`) over ``photo``.

    ``deg_per_px``: angular size of a photo pixel (default: the frames' median angular pixel size, so the texture
    is sampled near its own resolution); the texture is centred on the trajectory's mean pan and tilt.
    ``cuts``: (first, last) frame ranges that show another scene (the photograph mirrored and inverted, seen by the
    same camera): a cut away and back, which a tracker must report as lost. ``distortion``: OpenCV's coefficients
    of the lens, applied at every frame's focal length, or one set per frame (a distortion that changes with zoom;
    :func:`frame_distortions`).
    """
    import cv2

    from ..geometry.rotations import base_from_camera

    pan, tilt, focal = (np.asarray(trajectory[k], dtype=np.float64) for k in ("pan_deg", "tilt_deg", "focal_px"))
    lens = frame_distortions(distortion, len(pan))
    if deg_per_px is None:
        deg_per_px = float(np.degrees(1.0 / np.median(focal)))
    args = (deg_per_px, float(np.mean(pan)), float(np.mean(tilt)))
    tex = SphereTexture(photo, *args)
    other = SphereTexture(np.ascontiguousarray(255 - photo[:, ::-1]), *args) if cuts else None
    occ = occluders(len(pan), size, occluded, photo, seed)
    for k in range(len(pan)):
        cut = any(a <= k <= b for a, b in cuts)
        frame = (other if cut else tex).render(base_from_camera(np.radians(pan[k]), np.radians(tilt[k])), focal[k],
                                               size, None if lens is None else lens[k])
        _paste(frame, occ, k)
        if jpeg_quality is not None:
            ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
            frame = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        yield k, frame


def truth_rows(trajectory: dict, cuts: tuple = ()) -> list[dict]:
    """The truth in the track CSV format (standard errors 0; status ``lost`` in cuts, ``truth`` elsewhere)."""
    rows = []
    for k, (t, p, ti, f) in enumerate(zip(trajectory["time_s"], trajectory["pan_deg"], trajectory["tilt_deg"],
                                           trajectory["focal_px"], strict=True)):
        lost = any(a <= k <= b for a, b in cuts)
        rows.append({"frame": k, "time_s": float(t), "pan_deg": float(p), "tilt_deg": float(ti), "roll_deg": 0.0,
                     "focal_px": float(f), "pan_se_deg": 0.0, "tilt_se_deg": 0.0, "roll_se_deg": 0.0,
                     "focal_se_px": 0.0, "inliers": 0, "rms_px": 0.0, "status": "lost" if lost else "truth"})
    return rows


#: the largest numerator of a frame rate in an MPEG-4 video (16-bit ``vop_time_increment_resolution``; FFmpeg's mpeg4
#: encoder refuses a larger time base)
MPEG4_MAX_RATE = 65535


def _mpeg4_rate(fps: float) -> tuple[int, int] | None:
    """OpenCV's frame rate for ``fps`` as ``(rate, base)``, base a power of ten, ``|rate / base - fps| <= 0.001``
    (cap_ffmpeg_impl.hpp), or None when the MPEG-4 encoder cannot take it (rate 0, or ``rate / gcd`` above
    MPEG4_MAX_RATE)."""
    import math

    if not 0 < fps <= MPEG4_MAX_RATE + 0.001:
        return None
    rate, base = int(fps + 0.5), 1
    while abs(rate / base - fps) > 0.001:
        base *= 10
        rate = int(fps * base + 0.5)
    return (rate, base) if rate > 0 and rate // math.gcd(rate, base) <= MPEG4_MAX_RATE else None


def mpeg4_fps(fps: float) -> float:
    """The frame rate OpenCV's MPEG-4 writer stores for ``fps``: ``fps`` rounded to within 0.001 (the first of
    ``fps`` to 0, 1, 2, 3 decimals that is), as a ratio whose reduced numerator is at most MPEG4_MAX_RATE; else
    InputError naming the nearest rate it can store (OpenCV only says it cannot open the writer).

    >>> mpeg4_fps(30.0), mpeg4_fps(29.97), mpeg4_fps(12.3456)
    (30.0, 29.97, 12.346)
    """
    from ..geometry.validate import as_positive

    fps = as_positive(fps, "fps")
    written = _mpeg4_rate(fps)
    if written is None:
        nearest = MPEG4_MAX_RATE if fps > MPEG4_MAX_RATE else 0.001 if fps < 0.001 else \
            next(r for r in (round(fps, d) for d in (2, 1, 0)) if _mpeg4_rate(r) is not None)
        raise InputError(f"an MPEG-4 video cannot have {fps:.10g} fps (OpenCV's writer stores the rate to 0.001 fps as "
                         f"a ratio with a numerator of at most {MPEG4_MAX_RATE}): give e.g. {nearest:g}")
    return written[0] / written[1]


def check_video_size(size) -> tuple[int, int]:
    """``size`` (width, height) if OpenCV's MPEG-4 writer keeps it, else InputError naming the nearest size it keeps.

    The ``mp4v`` encoder needs an even width and height: it silently drops an odd last column or row (321x181 is
    written 320x180), and the truth would then describe another camera (principal point half a pixel off).

    >>> check_video_size((320, 180))
    (320, 180)
    """
    w, h = (int(v) for v in size)
    if w % 2 or h % 2:
        raise InputError(f"an MPEG-4 video needs an even width and height (the writer would write "
                         f"{w - w % 2}x{h - h % 2}), got {w}x{h}: give {w - w % 2}x{h - h % 2} or "
                         f"{w + w % 2}x{h + h % 2}")
    return w, h


def check_cuts(cuts, n_frames: int) -> tuple:
    """``cuts`` ((first, last) frame ranges) if every one lies inside a video of ``n_frames`` frames, else InputError
    naming the cut and the frame count (a cut past the end would be listed in the summary and show nowhere).

    >>> check_cuts([(3, 5)], 10)
    ((3, 5),)
    """
    out = tuple((int(a), int(b)) for a, b in cuts)
    for a, b in out:
        if not 0 <= a <= b < n_frames:
            raise InputError(f"the cut {a}:{b} is not inside the video's frames 0:{n_frames - 1} ({n_frames} frames)")
    return out


def check_tilts(tilt_deg, source: str | None = None) -> None:
    """InputError naming the first frame whose tilt is at or past straight up or down (``|tilt| >=`` MAX_TILT_DEG):
    there pan is undefined (gimbal lock) and past it the pose reads as another pan and tilt, so a truth there is one
    ``ptzcal track`` can never report. ``source``: the trajectory file (a spline between rows can overshoot)."""
    from ..geometry.rotations import MAX_TILT_DEG

    tilt = np.asarray(tilt_deg, dtype=np.float64)
    over = np.flatnonzero(~(np.abs(tilt) < MAX_TILT_DEG))
    if over.size:
        k = int(over[0])
        raise InputError(f"the trajectory's tilt reaches {tilt[k]:.6g} deg at frame {k} (range {tilt.min():.6g}.."
                         f"{tilt.max():.6g}): a tilt must stay inside +-{MAX_TILT_DEG:g} deg (straight up or down "
                         f"leaves the pan undefined)", source=source)


def write_video(photo: np.ndarray, output: str, truth_out: str, size=(1280, 720), n_frames: int = 300,
                fps: float = 30.0, trajectory_file=None, step: int = 10, focal_scale: float = 1.0,
                focal_px: float = 1100.0, zoom_ratio: float = 1.6, pan_amplitude_deg: float = 20.0,
                tilt_amplitude_deg: float = 5.0, tilt0_deg: float = -5.0, occluded: float = 0.0,
                jpeg_quality: int | None = 90, cuts: tuple = (), seed: int = 0, distortion=None,
                pan_sweep_deg: float | None = None) -> dict:
    """Render the video to ``output`` (MPEG-4) and its truth to ``truth_out`` (track CSV); return a summary.

    The trajectory is generated (:func:`generated_trajectory`; with ``pan_sweep_deg`` a long pan that does not
    come back, :func:`sweep_trajectory`, from ``focal_px``, ``zoom_ratio``, ``tilt_amplitude_deg`` and
    ``tilt0_deg``) or read from ``trajectory_file`` (:func:`ptzcal.io.trajectory.read_trajectory`, then
    :func:`recorded_trajectory`). Both files are written atomically (the video to a temporary file next to it
    first).
    """
    import os
    import tempfile

    import cv2

    from ..io.atomic import check_writable, write_bytes
    from ..io.track_csv import write_track_csv

    if trajectory_file is not None and pan_sweep_deg is not None:
        raise InputError("give a trajectory file or a pan sweep, not both")
    fps = _written_fps(fps)
    if pan_sweep_deg is not None:
        traj = sweep_trajectory(n_frames, fps, pan_sweep_deg, tilt_amplitude_deg, tilt0_deg, focal_px, zoom_ratio)
    elif trajectory_file is not None:
        from ..io.trajectory import read_trajectory

        traj = recorded_trajectory(*read_trajectory(trajectory_file), step=step, fps=fps, n_frames=n_frames,
                                   focal_scale=focal_scale)
    else:
        traj = generated_trajectory(n_frames, fps, pan_amplitude_deg, tilt_amplitude_deg, tilt0_deg, focal_px,
                                    zoom_ratio, seed)
    size, cuts = check_video_size(size), check_cuts(cuts, len(traj["pan_deg"]))
    check_tilts(traj["tilt_deg"], None if trajectory_file is None else str(trajectory_file))
    lens = frame_distortions(distortion, len(traj["pan_deg"]))
    for path in (output, truth_out):
        check_writable(path)
    folder = os.path.dirname(os.path.abspath(output))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(output)}.", suffix=".mp4", dir=folder)
    os.close(fd)
    try:
        writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), float(fps), tuple(size))
        if not writer.isOpened():
            raise InputError(f"OpenCV cannot open an MPEG-4 writer there ({size[0]}x{size[1]} frames at {fps:g} fps)",
                             source=output)
        for _, frame in render_video(photo, traj, tuple(size), occluded=occluded, jpeg_quality=jpeg_quality,
                                     seed=seed, cuts=cuts, distortion=lens):
            writer.write(frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
        writer.release()
        _check_written(tmp, size, output)
        with open(tmp, "rb") as fh:
            data = fh.read()
    finally:
        os.unlink(tmp)
    write_bytes(output, data)
    write_track_csv(truth_out, truth_rows(traj, cuts))
    n = len(traj["pan_deg"])
    return {"video": output, "truth": truth_out, "frames": n, "fps": fps, "image_size": list(size),
            "pan_range_deg": [float(traj["pan_deg"].min()), float(traj["pan_deg"].max())],
            "tilt_range_deg": [float(traj["tilt_deg"].min()), float(traj["tilt_deg"].max())],
            "focal_range_px": [float(traj["focal_px"].min()), float(traj["focal_px"].max())],
            "first": {"pan_deg": float(traj["pan_deg"][0]), "tilt_deg": float(traj["tilt_deg"][0]),
                      "focal_px": float(traj["focal_px"][0])},
            "occluded_fraction": occluded, "jpeg_quality": jpeg_quality, "cuts": [list(c) for c in cuts],
            "distortion": None if lens is None else list(lens[0]) if len(set(lens)) == 1 else "per frame"}


def _written_fps(fps: float) -> float:
    """:func:`mpeg4_fps`, with a PtzcalWarning when the video will not have ``fps`` exactly (the truth's times and
    the summary use the rate written)."""
    import warnings

    from ..errors import PtzcalWarning

    written = mpeg4_fps(fps)
    if written != fps:
        warnings.warn(f"the MPEG-4 video has {written:g} fps, not {fps:.10g} (OpenCV's writer keeps 0.001 fps): the "
                      f"truth's times are at {written:g} fps", PtzcalWarning, stacklevel=3)
    return written


def _check_written(path: str, size: tuple[int, int], output: str) -> None:
    """The video at ``path`` read back (cv2.VideoCapture) has the frame size the summary states, else InputError."""
    import cv2

    cap = cv2.VideoCapture(path)
    try:
        got = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    finally:
        cap.release()
    if got != tuple(size):
        raise InputError(f"OpenCV's MPEG-4 writer wrote {got[0]}x{got[1]} frames, not {size[0]}x{size[1]}",
                         source=output)


__all__ = ["TRACK_COLUMNS", "SphereTexture", "check_cuts", "check_tilts", "check_video_size", "frame_distortions",
           "generated_trajectory", "mpeg4_fps", "occluders", "recorded_trajectory", "render_video", "sweep_trajectory",
           "truth_rows", "write_video"]
