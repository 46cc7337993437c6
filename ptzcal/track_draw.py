"""Pictures of a track: pan, tilt and focal against time (``--plot``), and the overlay of a frame (``--draw``).

Both are drawn with OpenCV (no matplotlib needed). The overlay shows the tracked points of the frame and a grid
of constant pan and constant tilt readings every ``GRID_DEG`` degrees, the optical axes of the head at those
readings (with the frame's head errors: a tilt-axis error moves them) projected from the estimated pose
(``x ~ K B^T d``), with the horizon (tilt 0) drawn thicker: when the estimate is right the grid sticks to the
scene as the camera turns and zooms, and the frame's centre sits on the grid where its readings are.
"""

from __future__ import annotations

import functools

import numpy as np

GRID_DEG = 5.0
STATUS_COLOURS = {"tracked": (80, 200, 60), "keyframe": (240, 160, 40), "relocalized": (40, 200, 240),
                  "lost": (40, 40, 230)}


def _directions(pan_deg: np.ndarray, tilt_deg: np.ndarray, tilt_axis_error: float = 0.0) -> np.ndarray:
    """Base-frame optical axes (N, 3) of the head at readings (pan, tilt) degrees: ``Ry(p) Rz(δ) Rx(t) [0, 0, 1]``
    (the base roll turns the image about it, :func:`ptzcal.geometry.head.head_rotation`); for the ideal head
    (δ = 0) azimuth and elevation."""
    p, t = np.radians(pan_deg), np.radians(tilt_deg)
    if not tilt_axis_error:
        return np.stack([np.cos(t) * np.sin(p), -np.sin(t), np.cos(t) * np.cos(p)], axis=-1)
    from .geometry.head import head_rotation

    return head_rotation(p, t, tilt_axis_error)[..., :, 2]


@functools.lru_cache(maxsize=4)
def _grid(tilt_axis_error: float) -> tuple:
    """The lines of the pan/tilt grid, every ``GRID_DEG``: ``(directions (N, 3) in the base frame, horizon)`` per
    line, of constant pan and of constant tilt (the horizon, tilt 0, marked); the same for every frame of a track,
    so built once per tilt-axis error (read only)."""
    fine = np.linspace(-89.0, 89.0, 357)
    lines = [(np.full_like(fine, a), fine, False) for a in np.arange(-180, 180, GRID_DEG)]  # constant pan
    lines += [(np.linspace(-180, 180, 721), np.full(721, a), a == 0) for a in np.arange(-85, 90, GRID_DEG)]
    return tuple((_directions(pan, tilt, tilt_axis_error), horizon) for pan, tilt, horizon in lines)


def draw_overlay(frame: np.ndarray, result, principal_point) -> np.ndarray:
    """A BGR copy of ``frame`` with the pan/tilt grid of ``result``'s pose, its inlier points and a status line."""
    import cv2

    from .geometry.rotations import Rx, Ry, Rz

    img = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame.copy()
    colour = STATUS_COLOURS.get(result.status, (255, 255, 255))
    if result.status != "lost":
        B = getattr(result, "base_from_camera", None)  # the estimate: with head errors not Ry Rx Rz of its angles
        if B is None:
            B = Ry(np.radians(result.pan_deg)) @ Rx(np.radians(result.tilt_deg)) @ Rz(np.radians(result.roll_deg))
        K = np.array([[result.focal_px, 0, principal_point[0]], [0, result.focal_px, principal_point[1]], [0, 0, 1]])
        delta = getattr(result, "head_errors", (0.0, 0.0))[0]      # the grid of the head's readings
        for directions, horizon in _grid(float(delta)):
            d = directions @ B                                      # camera-frame rays B^T d, one per row
            ok = d[:, 2] > 1e-3
            x = (d[:, :2] / np.where(ok, d[:, 2], 1.0)[:, None]) * result.focal_px + K[:2, 2]
            x[~ok] = np.nan
            for seg in _segments(x, img.shape):
                cv2.polylines(img, [seg], False, (255, 255, 255) if horizon else (230, 230, 230), 2 if horizon else 1,
                              cv2.LINE_AA)
        if result.points is not None:
            for u, v in np.rint(result.points).astype(int):
                cv2.circle(img, (int(u), int(v)), 2, colour, -1, cv2.LINE_AA)
    text = (f"frame {result.frame}  {result.status}" if result.status == "lost" else
            f"frame {result.frame}  pan {result.pan_deg:+.3f}  tilt {result.tilt_deg:+.3f}  f {result.focal_px:.0f} px"
            f"  {result.inliers} inliers  {result.status}")
    cv2.rectangle(img, (0, 0), (img.shape[1], 28), (30, 30, 30), -1)
    cv2.putText(img, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 1, cv2.LINE_AA)
    return img


def _segments(x: np.ndarray, shape) -> list[np.ndarray]:
    """Runs of finite points of a polyline (N, 2) within a margin of the image, as int32 arrays for cv2."""
    h, w = shape[:2]
    good = np.all(np.isfinite(x), axis=1) & (np.abs(x[:, 0] - w / 2) < 2 * w) & (np.abs(x[:, 1] - h / 2) < 2 * h)
    out, start = [], None
    for i, g in enumerate(np.append(good, False)):  # a few hundred points per line
        if g and start is None:
            start = i
        elif not g and start is not None:
            if i - start >= 2:
                out.append(np.rint(x[start:i]).astype(np.int32))
            start = None
    return out


def plot_track(rows: list[dict], truth: list[dict] | None = None, width: int = 1200, panel_h: int = 220) -> np.ndarray:
    """A BGR picture: pan, tilt and focal length against time, one panel each (lost frames as red ticks)."""
    import cv2

    t = np.array([r["time_s"] for r in rows], dtype=float)
    keys = (("pan_deg", "pan (deg)"), ("tilt_deg", "tilt (deg)"), ("focal_px", "focal (px)"))
    panels = []
    for key, label in keys:
        y = np.array([r[key] for r in rows], dtype=float)
        yt = None if truth is None else np.array([r[key] for r in truth], dtype=float)[:len(y)]
        panels.append(_panel(t, y, yt, label, width, panel_h, [r["status"] == "lost" for r in rows]))
    img = np.concatenate(panels, axis=0)
    cv2.putText(img, "time (s)", (width // 2 - 30, img.shape[0] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (60, 60, 60), 1,
                cv2.LINE_AA)
    return img


def _panel(t, y, yt, label, width, height, lost) -> np.ndarray:
    import cv2

    img = np.full((height, width, 3), 255, np.uint8)
    left, right, top, bottom = 90, 20, 14, 30
    vals = np.concatenate([y[np.isfinite(y)], [] if yt is None else yt[np.isfinite(yt)]])
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 1, hi + 1
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) > 1 and t[-1] > t[0] else (0.0, 1.0)

    def px(tt, yy):
        return np.stack([left + (tt - t0) / (t1 - t0) * (width - left - right),
                         top + (hi - yy) / (hi - lo) * (height - top - bottom)], -1)

    cv2.rectangle(img, (left, top), (width - right, height - bottom), (200, 200, 200), 1)
    for v in np.linspace(lo + pad, hi - pad, 5):
        yy = int(px(np.array([t0]), np.array([v]))[0, 1])
        cv2.line(img, (left, yy), (width - right, yy), (235, 235, 235), 1)
        cv2.putText(img, f"{v:.4g}", (6, yy + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (90, 90, 90), 1, cv2.LINE_AA)
    for v in np.linspace(t0, t1, 7):
        xx = int(px(np.array([v]), np.array([lo]))[0, 0])
        cv2.putText(img, f"{v:.3g}", (xx - 10, height - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (90, 90, 90), 1,
                    cv2.LINE_AA)
    if yt is not None:
        _curve(img, px(t[:len(yt)], yt), (170, 170, 170), 5)
    _curve(img, px(t, y), (200, 90, 30), 1)
    for k in np.flatnonzero(lost):
        xx = int(px(np.array([t[k]]), np.array([lo]))[0, 0])
        cv2.line(img, (xx, height - bottom - 8), (xx, height - bottom), (40, 40, 230), 1)
    cv2.putText(img, label + ("  (grey: truth)" if yt is not None else ""), (left + 8, top + 16),
                cv2.FONT_HERSHEY_SIMPLEX, 0.5, (40, 40, 40), 1, cv2.LINE_AA)
    return img


def _curve(img, pts, colour, thickness) -> None:
    import cv2

    for seg in _segments_finite(pts):
        cv2.polylines(img, [seg], False, colour, thickness, cv2.LINE_AA)


def _segments_finite(pts) -> list[np.ndarray]:
    good = np.all(np.isfinite(pts), axis=1)
    cuts = np.flatnonzero(np.diff(good.astype(int)) != 0) + 1
    return [np.rint(s).astype(np.int32) for s, g in zip(np.split(pts, cuts), np.split(good, cuts), strict=True)
            if g.all() and len(s) >= 2]


__all__ = ["draw_overlay", "plot_track"]
