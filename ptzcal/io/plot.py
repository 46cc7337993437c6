"""Line plots drawn with OpenCV (no matplotlib): axes, ticks, labels with ``cv2.putText``.

:func:`plot_curve_png` draws one interpolated curve and the measured points (e.g. focal length
against zoom from a PTZ model's table) and writes the PNG atomically.
"""

from __future__ import annotations

import numpy as np

from .atomic import write_png


def nice_ticks(lo: float, hi: float, count: int = 6) -> np.ndarray:
    """Round tick values covering [lo, hi] with about ``count`` steps of 1, 2 or 5 x 10^k.

    >>> nice_ticks(1436.0, 4137.0).tolist()
    [1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0]
    """
    if hi <= lo:
        hi = lo + (abs(lo) or 1.0)
    raw = (hi - lo) / max(count, 1)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = mag * min((m for m in (1, 2, 5, 10) if m * mag >= raw), default=10)
    start = np.ceil(lo / step - 1e-9) * step
    ticks = np.arange(start, hi + step * 1e-9, step)
    return np.round(ticks / step) * step + 0.0  # + 0.0: no '-0' label


def _fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) < 1e5 else f"{v:.3g}"


def render_curve(x_curve, y_curve, x_points=None, y_points=None, title: str = "", xlabel: str = "",
                 ylabel: str = "", size: tuple[int, int] = (800, 500)) -> np.ndarray:
    """A BGR uint8 image of the curve (blue line) and points (red dots) with axes, ticks and labels."""
    import cv2

    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 90, 25, 45, 60
    xs = np.concatenate([np.ravel(x_curve), np.ravel(x_points if x_points is not None else [])])
    ys = np.concatenate([np.ravel(y_curve), np.ravel(y_points if y_points is not None else [])])
    # 4% margins so the end points (dots) sit inside the frame, not on it
    xpad = 0.04 * (np.ptp(xs) or abs(xs[0]) or 1.0)
    ypad = 0.04 * (np.ptp(ys) or abs(ys[0]) or 1.0)
    x0, x1 = xs.min() - xpad, xs.max() + xpad
    y0, y1 = ys.min() - ypad, ys.max() + ypad
    xt, yt = nice_ticks(x0, x1), nice_ticks(y0, y1)

    def to_px(x, y):
        u = left + (np.asarray(x, float) - x0) / (x1 - x0) * (w - left - right)
        v = h - bottom - (np.asarray(y, float) - y0) / (y1 - y0) * (h - top - bottom)
        return np.stack([u, v], -1)

    black, grey, font = (0, 0, 0), (220, 220, 220), cv2.FONT_HERSHEY_SIMPLEX
    for t in xt:
        (u, v0), (_, v1) = to_px(t, y0), to_px(t, y1)
        cv2.line(img, (int(u), int(v0)), (int(u), int(v1)), grey, 1)
        cv2.line(img, (int(u), int(v0)), (int(u), int(v0) + 6), black, 1)
        (tw, _), _ = cv2.getTextSize(_fmt(t), font, 0.45, 1)
        cv2.putText(img, _fmt(t), (int(u) - tw // 2, int(v0) + 22), font, 0.45, black, 1, cv2.LINE_AA)
    for t in yt:
        (u0, v), (u1, _) = to_px(x0, t), to_px(x1, t)
        cv2.line(img, (int(u0), int(v)), (int(u1), int(v)), grey, 1)
        cv2.line(img, (int(u0) - 6, int(v)), (int(u0), int(v)), black, 1)
        (tw, _), _ = cv2.getTextSize(_fmt(t), font, 0.45, 1)
        cv2.putText(img, _fmt(t), (int(u0) - 10 - tw, int(v) + 5), font, 0.45, black, 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), black, 1)
    curve = to_px(x_curve, y_curve).round().astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(img, [curve], False, (200, 80, 0), 2, cv2.LINE_AA)
    if x_points is not None:
        for u, v in to_px(x_points, y_points).round().astype(int):  # a few table steps
            cv2.circle(img, (int(u), int(v)), 5, (0, 0, 220), -1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 28), font, 0.65, black, 1, cv2.LINE_AA)
    (tw, _), _ = cv2.getTextSize(xlabel, font, 0.55, 1)
    cv2.putText(img, xlabel, (left + (w - left - right - tw) // 2, h - 15), font, 0.55, black, 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, top - 12), font, 0.5, black, 1, cv2.LINE_AA)
    return img


def plot_curve_png(path, x_curve, y_curve, x_points=None, y_points=None, **kw) -> None:
    """Draw :func:`render_curve` and write it to ``path`` atomically."""
    write_png(path, render_curve(x_curve, y_curve, x_points, y_points, **kw))
