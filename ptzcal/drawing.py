"""The pictures ptzcal draws for a person to look at: matches and residuals, chessboard corners, line plots.

Pure functions returning BGR uint8 images (OpenCV drawing, no matplotlib), plus :func:`plot_curve_png`,
which writes a plot atomically.

- :func:`draw_matches`: two images side by side, the inlier matches and their magnified residuals (``pan --draw``);
- :func:`draw_corners`: detected chessboard corners and reprojection errors (``calibrate --draw``);
- :func:`render_curve` / :func:`plot_curve_png`: one curve and its measured points (``model show --plot``);
- :func:`render_footprint` / :func:`plot_footprint_png`: a top view of a footprint, the camera and targets
  (``footprint --plot``); :func:`render_series` / :func:`plot_series_png`: time series of a followed target
  (``follow --plot``).

Example
-------
>>> nice_ticks(1436.0, 4137.0).tolist()
[1500.0, 2000.0, 2500.0, 3000.0, 3500.0, 4000.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .io.atomic import write_png

# ------------------------------------------------------------------------------- matches (pan --draw)
#: --draw: residual magnitude bins (px) and their BGR colours (green, yellow, orange, red)
DRAW_BINS_PX = (0.5, 1.0, 2.0)
DRAW_COLOURS = ((80, 210, 60), (40, 220, 240), (0, 140, 255), (40, 40, 235))


def draw_matches(image1: np.ndarray, image2: np.ndarray, pts1, pts2, residuals, magnify: float = 20.0,
                 max_width: int = 2400, max_lines: int = 150, title: str | None = None) -> np.ndarray:
    """A BGR picture of a fit for a person: the two images side by side (slightly dimmed), every inlier
    marked in both, a spatially spread subset of at most ``max_lines`` matches as thin translucent
    lines, and in image 2 every residual vector (model prediction minus measurement) magnified
    ``magnify`` times, coloured by its length (green < 0.5 px, yellow < 1, orange < 2, red >= 2 px).
    A banner holds ``title`` and a legend; the picture is at most ``max_width`` pixels wide.
    """
    def bgr(im):
        return cv2.cvtColor(im, cv2.COLOR_GRAY2BGR) if im.ndim == 2 else im.copy()

    a, b = bgr(image1), bgr(image2)
    gap = max(4, a.shape[1] // 200)
    h = max(a.shape[0], b.shape[0])
    canvas = np.full((h, a.shape[1] + gap + b.shape[1], 3), 255, np.uint8)
    canvas[:a.shape[0], :a.shape[1]] = a
    canvas[:b.shape[0], a.shape[1] + gap:] = b
    s = min(1.0, max_width / canvas.shape[1])
    if s < 1.0:
        canvas = cv2.resize(canvas, (round(canvas.shape[1] * s), round(canvas.shape[0] * s)),
                            interpolation=cv2.INTER_AREA)
    canvas = cv2.addWeighted(canvas, 0.7, np.zeros_like(canvas), 0.0, 20.0)  # dim: the overlay stands out
    pts1, pts2, res = (np.asarray(x, dtype=np.float64).reshape(-1, 2) for x in (pts1, pts2, residuals))
    off = np.array([a.shape[1] + gap, 0.0])
    p1, p2 = pts1 * s, (pts2 + off) * s
    # match lines: one per cell of a 16 x 12 grid over image 1 (spread over the picture), at most max_lines
    cell = np.floor(pts1 / np.maximum([a.shape[1] / 16, a.shape[0] / 12], 1)).astype(int)
    _, pick = np.unique(cell[:, 0] * 1000 + cell[:, 1], return_index=True)
    pick = pick[np.linspace(0, len(pick) - 1, min(max_lines, len(pick))).astype(int)] if len(pick) else pick
    overlay = canvas.copy()
    cv2.polylines(overlay, list(np.stack([p1[pick], p2[pick]], 1).round().astype(np.int32)), False,
                  (255, 200, 80), 1, cv2.LINE_AA)
    canvas = cv2.addWeighted(overlay, 0.55, canvas, 0.45, 0.0)
    # every inlier: a small cross in both images
    r = 2
    for p in (p1, p2):
        q = p.round().astype(np.int32)
        ticks = np.concatenate([np.stack([q - [r, 0], q + [r, 0]], 1), np.stack([q - [0, r], q + [0, r]], 1)])
        cv2.polylines(canvas, list(ticks), False, (255, 255, 255), 1, cv2.LINE_AA)
    # residual vectors by length bin
    length = np.hypot(res[:, 0], res[:, 1])
    bins = np.digitize(length, DRAW_BINS_PX)
    tips = p2 + res * magnify * s
    lw = max(1, round(2 * s))
    for k, colour in enumerate(DRAW_COLOURS):
        sel = bins == k
        if sel.any():
            cv2.polylines(canvas, list(np.stack([p2[sel], tips[sel]], 1).round().astype(np.int32)), False, colour,
                          lw, cv2.LINE_AA)
    # banner: title, then the legend with the count in each bin
    font, fs = cv2.FONT_HERSHEY_SIMPLEX, 0.6
    banner = np.full((64, canvas.shape[1], 3), 30, np.uint8)
    cv2.putText(banner, title or f"{len(p1)} inliers", (10, 24), font, fs, (255, 255, 255), 1, cv2.LINE_AA)
    x = 10
    labels = [f"< {DRAW_BINS_PX[0]:g} px", *(f"{lo:g}-{hi:g} px" for lo, hi in zip(DRAW_BINS_PX, DRAW_BINS_PX[1:],
                                                                                 strict=False)),
              f">= {DRAW_BINS_PX[-1]:g} px"]
    head = f"residuals x{magnify:g} in image 2 (median {np.median(length) if len(length) else 0:.2f} px):"
    cv2.putText(banner, head, (x, 52), font, fs, (255, 255, 255), 1, cv2.LINE_AA)
    x += cv2.getTextSize(head, font, fs, 1)[0][0] + 14
    for colour, label, count in zip(DRAW_COLOURS, labels, np.bincount(bins, minlength=4), strict=True):
        cv2.line(banner, (x, 47), (x + 24, 47), colour, 3, cv2.LINE_AA)
        text = f"{label} ({count})"
        cv2.putText(banner, text, (x + 30, 52), font, fs, (255, 255, 255), 1, cv2.LINE_AA)
        x += 30 + cv2.getTextSize(text, font, fs, 1)[0][0] + 18
    note = f"{len(pick)} of {len(p1)} matches drawn as lines"
    cv2.putText(banner, note, (canvas.shape[1] - cv2.getTextSize(note, font, fs, 1)[0][0] - 10, 24), font, fs,
                (200, 200, 200), 1, cv2.LINE_AA)
    return np.concatenate([banner, canvas], axis=0)


# ------------------------------------------------------------------------- corners (calibrate --draw)
def _draw_rows(out: np.ndarray, board: tuple[int, int], corners: np.ndarray, s: int) -> None:
    """drawChessboardCorners' picture with lines and marks ``s`` times thicker: each row of corners in its own
    colour (red to blue), joined in detection order, a cross on every corner."""
    cols, rows = board
    hues = np.linspace(0, 120, rows, endpoint=True).astype(np.uint8)  # OpenCV hue: red .. blue
    colours = cv2.cvtColor(np.stack([hues, np.full(rows, 255, np.uint8), np.full(rows, 230, np.uint8)], 1)
                           .reshape(-1, 1, 3), cv2.COLOR_HSV2BGR).reshape(-1, 3)
    r = 5 * s
    for k in range(rows):  # one polyline call per row of the board (a handful), not per corner
        row = corners[k * cols:(k + 1) * cols]
        colour = tuple(int(c) for c in colours[k])
        cv2.polylines(out, [row.round().astype(np.int32)], False, colour, s, cv2.LINE_AA)
        arms = np.concatenate([np.stack([row - (r, 0), row + (r, 0)], 1), np.stack([row - (0, r), row + (0, r)], 1)])
        cv2.polylines(out, list(arms.round().astype(np.int32)), False, colour, s, cv2.LINE_AA)
    if rows > 1:  # the jump from the end of one row to the start of the next, as OpenCV draws it
        jumps = np.stack([corners[cols - 1:-1:cols], corners[cols::cols]], 1).round().astype(np.int32)
        cv2.polylines(out, list(jumps), False, (200, 200, 200), s, cv2.LINE_AA)


def draw_corners(image: np.ndarray, board: tuple[int, int], corners: np.ndarray | None,
                 reprojected: np.ndarray | None = None, caption: str | None = None,
                 error_scale: float = 20.0) -> np.ndarray:
    """A BGR copy of ``image`` with the detected corners drawn for a person to check.

    ``corners`` (N, 2) px are drawn with ``cv2.drawChessboardCorners`` (coloured rows joined in detection
    order, so a flipped or shifted board shows), or "board not found" when None. With ``reprojected``
    (N, 2) px (the calibrated camera's projection of the model points), each reprojection error is drawn
    as a magenta line from the corner, ``error_scale`` times longer than it is (errors are sub-pixel). A
    ``caption`` is written on a dark band at the top. Marks scale with the image (about 1 px per 800 px).

    Example: ``draw_corners(gray, (9, 6), corners, projected, "left01.jpg: RMS 0.19 px")`` -> (H, W, 3) uint8.
    """
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    h, w = out.shape[:2]
    s = max(1, round(max(h, w) / 800))  # line thickness / font scale for big images
    if corners is not None:
        if s == 1:
            cv2.drawChessboardCorners(out, board, corners.reshape(-1, 1, 2).astype(np.float32), True)
        else:  # OpenCV's marks are a few pixels whatever the image: draw the same picture scaled by s
            _draw_rows(out, board, corners.reshape(-1, 2), s)
        if reprojected is not None:
            c = corners.reshape(-1, 2)
            tips = c + error_scale * (np.asarray(reprojected, dtype=np.float64).reshape(-1, 2) - c)
            segs = np.stack([c, tips], axis=1).round().astype(np.int32)  # (N, 2, 2): one segment per corner
            cv2.polylines(out, list(segs), False, (255, 0, 255), s + 1, cv2.LINE_AA)
    else:
        caption = (caption + ": " if caption else "") + f"{board[0]}x{board[1]} board not found"
    if caption:
        scale = 0.6 * s
        (tw, th), base = cv2.getTextSize(caption, cv2.FONT_HERSHEY_SIMPLEX, scale, s)
        band = th + base + 12 * s
        out[:band] = (out[:band] * 0.35).astype(np.uint8)  # darken the band under the text
        colour = (255, 255, 255) if corners is not None else (80, 80, 255)
        cv2.putText(out, caption, (8 * s, 6 * s + th), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, s, cv2.LINE_AA)
    return out


# ------------------------------------------------------------------------------------------- line plots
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
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    xs = np.concatenate([np.ravel(x_curve), np.ravel(x_points if x_points is not None else [])])
    ys = np.concatenate([np.ravel(y_curve), np.ravel(y_points if y_points is not None else [])])
    # 4% margins so the end points (dots) sit inside the frame, not on it
    xpad = 0.04 * (np.ptp(xs) or abs(xs[0]) or 1.0)
    ypad = 0.04 * (np.ptp(ys) or abs(ys[0]) or 1.0)
    to_px = _axes(img, (xs.min() - xpad, xs.max() + xpad), (ys.min() - ypad, ys.max() + ypad), title, xlabel, ylabel,
                  _CURVE_AXES)
    curve = to_px(x_curve, y_curve).round().astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(img, [curve], False, (200, 80, 0), 2, cv2.LINE_AA)
    if x_points is not None:
        for u, v in to_px(x_points, y_points).round().astype(int):  # a few table steps
            cv2.circle(img, (int(u), int(v)), 5, (0, 0, 220), -1, cv2.LINE_AA)
    return img


def plot_curve_png(path, x_curve, y_curve, x_points=None, y_points=None, **kw) -> None:
    """Draw :func:`render_curve` and write it to ``path`` atomically."""
    write_png(path, render_curve(x_curve, y_curve, x_points, y_points, **kw))


def render_drift(table: list[dict], threshold_deg: float | None = None,
                 size: tuple[int, int] = (900, 500)) -> np.ndarray:
    """A BGR bar chart of the largest drift per camera (``table``: rows of :func:`ptzcal.fleet.summarize`):
    one bar per camera and night (oldest left, darker later), red above ``threshold_deg`` (a dashed line),
    a grey cross for a camera with no measured preset."""
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 80, 20, 45, 110
    cameras = list(dict.fromkeys(r["camera"] for r in table))
    nights = sorted({r.get("night", 1) for r in table})
    drift = {(r["camera"], r.get("night", 1)): r["max_drift_deg"] for r in table}
    values = [v for v in drift.values() if v is not None] + ([threshold_deg] if threshold_deg else [])
    y1 = float(max(values, default=1.0)) * 1.1 or 1.0
    ticks = nice_ticks(0.0, y1)
    black, grey, font = (0, 0, 0), (220, 220, 220), cv2.FONT_HERSHEY_SIMPLEX
    slot = (w - left - right) / max(len(cameras), 1)
    bar = max(slot * 0.8 / len(nights), 1.0)
    every = max(1, int(np.ceil(70 / slot)))  # camera names at least 70 px apart

    def v_of(y):
        return int(round(h - bottom - y / y1 * (h - top - bottom)))

    for t in ticks:
        cv2.line(img, (left, v_of(t)), (w - right, v_of(t)), grey, 1)
        (tw, _), _ = cv2.getTextSize(_fmt(t), font, 0.45, 1)
        cv2.putText(img, _fmt(t), (left - 10 - tw, v_of(t) + 5), font, 0.45, black, 1, cv2.LINE_AA)
    for c, camera in enumerate(cameras):
        x0 = left + c * slot + slot * 0.1
        for k, night in enumerate(nights):
            v = drift.get((camera, night))
            u0, u1 = int(x0 + k * bar), int(x0 + (k + 1) * bar) - 1
            if v is None:
                if (camera, night) in drift:  # no preset measured: a cross on the axis
                    cv2.drawMarker(img, ((u0 + u1) // 2, v_of(0) - 8), (150, 150, 150), cv2.MARKER_TILTED_CROSS, 12, 2)
                continue
            shade = 1.0 - 0.5 * k / max(len(nights) - 1, 1)
            above = threshold_deg is not None and v > threshold_deg
            colour = tuple(int(x * shade) for x in ((40, 40, 220) if above else (200, 120, 30)))
            cv2.rectangle(img, (u0, v_of(v)), (max(u1, u0), v_of(0)), colour, -1)
        if c % every == 0:
            cv2.putText(img, str(camera)[:12], (int(x0), h - bottom + 18), font, 0.45, black, 1, cv2.LINE_AA)
    if threshold_deg is not None:
        for u in range(left, w - right, 12):
            cv2.line(img, (u, v_of(threshold_deg)), (min(u + 6, w - right), v_of(threshold_deg)), (0, 0, 200), 1)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), black, 1)
    title = "largest drift per camera" + (f" ({len(nights)} reports, oldest left)" if len(nights) > 1 else "")
    cv2.putText(img, title, (left, 28), font, 0.65, black, 1, cv2.LINE_AA)
    cv2.putText(img, "deg", (5, top - 12), font, 0.5, black, 1, cv2.LINE_AA)
    if threshold_deg is not None:
        cv2.putText(img, f"threshold {threshold_deg:g} deg (dashed); red: drifted", (left, h - 20), font, 0.5,
                    (0, 0, 200), 1, cv2.LINE_AA)
    return img


def plot_drift_png(path, table: list[dict], threshold_deg: float | None = None) -> None:
    """Draw :func:`render_drift` and write it to ``path`` atomically."""
    write_png(path, render_drift(table, threshold_deg))


# ------------------------------------------------------------------ the camera in its world (footprint, follow)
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


# ------------------------------------------------------------------------------- panels (selfcal --plot)
@dataclass(frozen=True)
class _AxesStyle:
    """How :func:`_axes` draws a plot's frame: margins (px), about how many ticks, the tick labels' font scale and
    offsets (below the frame, left of it), the length of the tick marks (0: none), whether ticks outside the frame
    are skipped, and the (y or offset, font scale) of the title, the x label and the y label."""

    margins: tuple[int, int, int, int]  # left, right, top, bottom
    ticks: int
    tick_font: float
    tick_below: int
    tick_left: int
    tick_mark: int
    clip_ticks: bool
    title: tuple[int, float]  # baseline y, font scale
    xlabel: tuple[int, float]  # baseline above the image's bottom, font scale
    ylabel: tuple[int, float]  # baseline above the frame's top, font scale


_CURVE_AXES = _AxesStyle((90, 25, 45, 60), 6, 0.45, 22, 10, 6, False, (28, 0.65), (15, 0.55), (12, 0.5))
_PANEL_AXES = _AxesStyle((80, 20, 45, 55), 5, 0.42, 20, 8, 0, True, (26, 0.55), (12, 0.5), (6, 0.45))


def _axes(img: np.ndarray, x_range, y_range, title: str, xlabel: str, ylabel: str, style: _AxesStyle = _PANEL_AXES):
    """Frame, grid, ticks and labels of a plot filling ``img`` (drawn in place); returns ``to_px(x, y)`` (..., 2)."""
    h, w = img.shape[:2]
    left, right, top, bottom = style.margins
    (x0, x1), (y0, y1) = x_range, y_range
    black, grey, font, fs = (0, 0, 0), (220, 220, 220), cv2.FONT_HERSHEY_SIMPLEX, style.tick_font

    def to_px(x, y):
        u = left + (np.asarray(x, float) - x0) / (x1 - x0) * (w - left - right)
        v = h - bottom - (np.asarray(y, float) - y0) / (y1 - y0) * (h - top - bottom)
        return np.stack([u, v], -1)

    for t in nice_ticks(x0, x1, style.ticks):
        u = int(to_px(t, y0)[0])
        if not style.clip_ticks or left <= u <= w - right:
            cv2.line(img, (u, top), (u, h - bottom), grey, 1)
            if style.tick_mark:
                cv2.line(img, (u, h - bottom), (u, h - bottom + style.tick_mark), black, 1)
            (tw, _), _ = cv2.getTextSize(_fmt(t), font, fs, 1)
            cv2.putText(img, _fmt(t), (u - tw // 2, h - bottom + style.tick_below), font, fs, black, 1, cv2.LINE_AA)
    for t in nice_ticks(y0, y1, style.ticks):
        v = int(to_px(x0, t)[1])
        if not style.clip_ticks or top <= v <= h - bottom:
            cv2.line(img, (left, v), (w - right, v), grey, 1)
            if style.tick_mark:
                cv2.line(img, (left - style.tick_mark, v), (left, v), black, 1)
            (tw, _), _ = cv2.getTextSize(_fmt(t), font, fs, 1)
            cv2.putText(img, _fmt(t), (left - style.tick_left - tw, v + 5), font, fs, black, 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), black, 1)
    cv2.putText(img, title, (left, style.title[0]), font, style.title[1], black, 1, cv2.LINE_AA)
    (tw, _), _ = cv2.getTextSize(xlabel, font, style.xlabel[1], 1)
    cv2.putText(img, xlabel, (left + (w - left - right - tw) // 2, h - style.xlabel[0]), font, style.xlabel[1], black,
                1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, top - style.ylabel[0]), font, style.ylabel[1], black, 1, cv2.LINE_AA)
    return to_px


def _padded(lo: float, hi: float, fraction: float = 0.06) -> tuple[float, float]:
    pad = fraction * ((hi - lo) or abs(lo) or 1.0)
    return lo - pad, hi + pad


def render_error_bars(x, y, y_err, labels=None, title: str = "", xlabel: str = "", ylabel: str = "",
                      colour=(200, 80, 0), size: tuple[int, int] = (520, 420)) -> np.ndarray:
    """A BGR uint8 plot of points ``(x, y)`` joined by a line, each with a vertical error bar of half-length
    ``y_err`` (capped) and an optional text label (``labels``, one per point) beside it."""
    x, y, e = (np.asarray(a, dtype=np.float64).ravel() for a in (x, y, y_err))
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    to_px = _axes(img, _padded(x.min(), x.max()), _padded(float(np.min(y - e)), float(np.max(y + e))),
                        title, xlabel, ylabel)
    pts = to_px(x, y).round().astype(np.int32)
    cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, colour, 2, cv2.LINE_AA)
    lo, hi = to_px(x, y - e).round().astype(int), to_px(x, y + e).round().astype(int)
    for k, ((u, v), (_, va), (_, vb)) in enumerate(zip(pts, lo, hi, strict=True)):  # a handful of zoom steps
        cv2.line(img, (int(u), int(va)), (int(u), int(vb)), colour, 1, cv2.LINE_AA)
        for vv in (va, vb):
            cv2.line(img, (int(u) - 5, int(vv)), (int(u) + 5, int(vv)), colour, 1, cv2.LINE_AA)
        cv2.circle(img, (int(u), int(v)), 4, (0, 0, 200), -1, cv2.LINE_AA)
        if labels is not None:  # right of the point, or left of it near the right edge
            (tw, _), _ = cv2.getTextSize(str(labels[k]), cv2.FONT_HERSHEY_SIMPLEX, 0.38, 1)
            at = int(u) + 7 if int(u) + 7 + tw < w - 22 else int(u) - 7 - tw
            cv2.putText(img, str(labels[k]), (at, int(v) - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (60, 60, 60), 1,
                        cv2.LINE_AA)
    return img


def render_histogram(values, bins: int = 40, title: str = "", xlabel: str = "", ylabel: str = "count",
                     colour=(60, 160, 40), size: tuple[int, int] = (520, 420)) -> np.ndarray:
    """A BGR uint8 histogram of ``values`` (``bins`` equal bins from 0, or the minimum when negative, to the
    99.5th percentile; values beyond it counted in the last bin)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    lo = min(0.0, float(v.min())) if v.size else 0.0
    hi = float(np.percentile(v, 99.5)) if v.size else 1.0
    hi = hi if hi > lo else lo + 1.0
    counts, edges = np.histogram(np.clip(v, lo, hi), bins=bins, range=(lo, hi))
    to_px = _axes(img, (lo, hi), (0.0, max(1.0, counts.max() * 1.08)), title, xlabel, ylabel)
    a, b = to_px(edges[:-1], np.zeros(bins)).round().astype(int), to_px(edges[1:], counts).round().astype(int)
    for (u0, v0), (u1, v1) in zip(a, b, strict=True):  # tens of bars
        cv2.rectangle(img, (int(u0), int(v1)), (max(int(u1) - 1, int(u0)), int(v0)), colour, -1)
    return img
