"""Pictures of the camera in its world, drawn with OpenCV (no matplotlib): a top view of a footprint with the
camera and targets (``ptzcal footprint --plot``), and time series of a followed target (``ptzcal follow --plot``).
"""

from __future__ import annotations

import numpy as np

from ..drawing import _fmt, nice_ticks
from .atomic import write_png

_BLUE, _RED, _GREEN, _GREY, _BLACK = (200, 90, 20), (40, 40, 220), (40, 160, 40), (200, 200, 200), (0, 0, 0)


class _Frame:
    """World metres -> image pixels of a plot area (y up), with ticks on both axes."""

    def __init__(self, img, x_range, y_range, margin=(70, 30, 30, 50), equal=True):
        h, w = img.shape[:2]
        left, top, right, bottom = margin
        self.box = (left, top, w - right, h - bottom)
        (x0, x1), (y0, y1) = x_range, y_range
        if equal:  # one metre is the same length on both axes
            sx, sy = (self.box[2] - left) / (x1 - x0), (self.box[3] - top) / (y1 - y0)
            s = min(sx, sy)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            half_x, half_y = 0.5 * (self.box[2] - left) / s, 0.5 * (self.box[3] - top) / s
            x0, x1, y0, y1 = cx - half_x, cx + half_x, cy - half_y, cy + half_y
        self.x0, self.x1, self.y0, self.y1 = x0, x1, y0, y1

    def px(self, x, y) -> np.ndarray:
        left, top, right, bottom = self.box
        u = left + (np.asarray(x) - self.x0) / (self.x1 - self.x0) * (right - left)
        v = bottom - (np.asarray(y) - self.y0) / (self.y1 - self.y0) * (bottom - top)
        return np.stack([u, v], axis=-1)

    def axes(self, img, xlabel: str, ylabel: str, title: str) -> None:
        import cv2

        left, top, right, bottom = self.box
        cv2.rectangle(img, (left, top), (right, bottom), _BLACK, 1)
        font = cv2.FONT_HERSHEY_SIMPLEX
        for t in nice_ticks(self.x0, self.x1):  # a handful of ticks
            u = int(round(self.px(t, self.y0)[0]))
            cv2.line(img, (u, bottom), (u, bottom + 5), _BLACK, 1)
            cv2.putText(img, _fmt(t), (u - 20, bottom + 20), font, 0.4, _BLACK, 1, cv2.LINE_AA)
        for t in nice_ticks(self.y0, self.y1):
            v = int(round(self.px(self.x0, t)[1]))
            cv2.line(img, (left - 5, v), (left, v), _BLACK, 1)
            cv2.putText(img, _fmt(t), (5, v + 4), font, 0.4, _BLACK, 1, cv2.LINE_AA)
        cv2.putText(img, xlabel, ((left + right) // 2 - 40, bottom + 40), font, 0.5, _BLACK, 1, cv2.LINE_AA)
        cv2.putText(img, ylabel, (5, top - 10), font, 0.5, _BLACK, 1, cv2.LINE_AA)
        cv2.putText(img, title, (left + 5, top + 18), font, 0.5, _BLACK, 1, cv2.LINE_AA)


def render_footprint(vertices, camera_xy, targets=None, in_view=None, title: str = "",
                     size: tuple[int, int] = (800, 800), max_range=None) -> np.ndarray:
    """A top view (x east right, y north up, metres): the footprint polygon, the camera's foot (blue), targets
    in view (green; hollow when beyond ``max_range``, outside the clipped polygon) and out of view (red crosses).
    Returns a BGR uint8 image."""
    import cv2

    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    V = np.asarray(vertices, dtype=np.float64)[:, :2]
    pts = [V, np.asarray(camera_xy, dtype=np.float64)[None, :2]]
    if targets is not None and len(targets):
        pts.append(np.asarray(targets, dtype=np.float64)[:, :2])
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * max(float((hi - lo).max()), 1.0)
    frame = _Frame(img, (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad))
    poly = np.round(frame.px(V[:, 0], V[:, 1])).astype(np.int32)
    overlay = img.copy()
    cv2.fillPoly(overlay, [poly], (250, 220, 180))
    img[:] = cv2.addWeighted(overlay, 0.6, img, 0.4, 0)
    cv2.polylines(img, [poly], True, _BLUE, 2, cv2.LINE_AA)
    c = np.round(frame.px(*camera_xy[:2])).astype(int)
    cv2.circle(img, tuple(c), 7, _BLUE, -1, cv2.LINE_AA)
    if targets is not None and len(targets):
        T = np.round(frame.px(targets[:, 0], targets[:, 1])).astype(int)
        far = np.zeros(len(T), bool) if max_range is None else \
            np.hypot(targets[:, 0] - camera_xy[0], targets[:, 1] - camera_xy[1]) > max_range
        for (u, v), ok, beyond in zip(T, in_view, far, strict=True):  # one marker per target
            if ok:
                cv2.circle(img, (int(u), int(v)), 6, _GREEN, 2 if beyond else -1, cv2.LINE_AA)
            else:
                cv2.drawMarker(img, (int(u), int(v)), _RED, cv2.MARKER_TILTED_CROSS, 12, 2, cv2.LINE_AA)
    frame.axes(img, "x (east) m", "y (north) m", title)
    return img


def plot_footprint_png(path, *args, **kw) -> None:
    """:func:`render_footprint`, written atomically as a PNG."""
    write_png(path, render_footprint(*args, **kw))


def render_series(t, panels, size: tuple[int, int] = (900, 700)) -> np.ndarray:
    """Stacked time plots: ``panels`` is a list of (title, [(label, values (n,), BGR colour), ...]); NaN gaps."""
    import cv2

    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    n = len(panels)
    ph = h // n
    font = cv2.FONT_HERSHEY_SIMPLEX
    for k, (title, curves) in enumerate(panels):  # a few panels
        sub = img[k * ph:(k + 1) * ph]
        vals = np.concatenate([np.asarray(c[1], dtype=np.float64) for c in curves])
        vals = vals[np.isfinite(vals)]
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        frame = _Frame(sub, (float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1), (lo, hi),
                       margin=(70, 25, 30, 45), equal=False)
        for j, (label, y, colour) in enumerate(curves):  # a few curves per panel
            P = frame.px(t, np.asarray(y, dtype=np.float64))
            ok = np.isfinite(P).all(axis=1)
            runs = np.split(np.flatnonzero(ok), np.flatnonzero(np.diff(np.flatnonzero(ok)) > 1) + 1)
            for run in runs:  # contiguous stretches (gaps where the target is not in view)
                if len(run) > 1:
                    cv2.polylines(sub, [np.round(P[run]).astype(np.int32)], False, colour, 1, cv2.LINE_AA)
            cv2.putText(sub, label, (frame.box[2] - 200, frame.box[1] + 18 + 16 * j), font, 0.45, colour, 1,
                        cv2.LINE_AA)
        frame.axes(sub, "t (s)", "", title)
    return img


def plot_series_png(path, t, panels, **kw) -> None:
    """:func:`render_series`, written atomically as a PNG."""
    write_png(path, render_series(t, panels, **kw))
