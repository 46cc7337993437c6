"""Benchmark of ``ptzcal pan --zoom-changed`` on rendered pairs of real photographs (zoom 1x to 10x).

Pairs: two 960x720 frames of a PTZ camera whose zoom changes by 1.5x between them, at base zooms 1x, 2x, 5x,
10x (f = 900 px times the zoom), turned by a quarter of the field of view in pan and a tenth in tilt, with a
principal point off the image centre and the head's first tilt -4 degrees; both frames rendered from one real
photograph (``ptzcal.synth.sweep.render_frames``, Lanczos-4, JPEG quality 95; the photograph's pixel density
equals the first frame's, so the texture is the same at every zoom and only the field of view shrinks). The
fit: SIFT matches, ``estimate_zoom_rotation`` with the principal points known (a model file at the two zoom
readings with ``--zoom-changed``: the focal lengths are estimated). Errors against the truth: each focal
length (%), pan and tilt (degrees), and how many standard errors they are.

Run: ``python -m benchmarks.bench_zoom_pair [--quick]``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import main

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("panorama-outdoor1", "img2.jpg"), ("alcatraz-pair", "alcatraz1.jpg")]
ZOOMS = (1.0, 2.0, 5.0, 10.0)
F0, W, H = 900.0, 960, 720
RATIO = 1.5


def _case(photo, zoom: float):
    """Truth and rendered gray frames of one pair at base ``zoom``."""
    import cv2

    from ptzcal.model import PTZModel, UnitMapping, ZoomStep
    from ptzcal.synth.sweep import make_sweep, render_frames

    f1, f2 = F0 * zoom, F0 * zoom * RATIO
    fov = np.degrees(2 * np.arctan(W / 2 / f1))
    steps = (ZoomStep(0.0, f1, f1, (W - 1) / 2 + 6.0, (H - 1) / 2 - 4.0),
             ZoomStep(1.0, f2, f2, (W - 1) / 2 + 3.0, (H - 1) / 2 - 2.0))
    model = PTZModel(camera_name="bench", image_width=W, image_height=H, zoom_table=steps,
                     pan_units=UnitMapping(1.0), tilt_units=UnitMapping(1.0))
    pan, tilt = 0.25 * fov, 0.1 * fov
    s = make_sweep(0, n_points=1, model=model, commanded=[[-pan / 2, -4.0 - tilt / 2, 0.0], [pan / 2, -4.0 + tilt / 2,
                                                                                                 1.0]])
    ph, pw = photo.shape[:2]
    frames = render_frames(s, photo, photo_focal_px=f1 * min(pw / W, ph / H) * 0.999, jpeg_quality=95,
                           interpolation="lanczos")
    return s, model, [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]


def run(quick: bool = False) -> dict:
    import cv2

    from ptzcal.errors import DegenerateDataError
    from ptzcal.zoom_pan import estimate_zoom_rotation

    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()][: 1 if quick else None]
    rows, worst_f, worst_a, worst_z, refused = [], 0.0, 0.0, 0.0, []
    for parts in photos:
        photo = cv2.imread(str(DATA.joinpath(*parts)))
        for zoom in (ZOOMS[:2] if quick else ZOOMS):
            s, model, (g1, g2) = _case(photo, zoom)
            true_f = [k.fx for k in s.intrinsics]
            t0 = time.perf_counter()
            try:
                fit = estimate_zoom_rotation(g1, g2, model=model, zooms=[0.0, 1.0], zoom_changed=True,
                                             tilt1=np.radians(s.tilt_deg[0]))
            except DegenerateDataError as exc:  # an honest refusal: the pair does not determine the focal lengths
                refused.append(f"{parts[0]} {zoom:g}x")
                rows.append([parts[0], f"{zoom:g}x to {zoom * RATIO:g}x", f"{true_f[0]:.0f} / {true_f[1]:.0f}",
                             f"{s.pairs[0].pan_deg:.3f} / {s.pairs[0].tilt_deg:.3f}", "-",
                             f"refused: {exc.reason[:60]}...", "-", "-", "-", "-", "-"])
                continue
            dt = time.perf_counter() - t0
            ferr = [100 * (im.focal_px / f - 1) for im, f in zip(fit.images, true_f, strict=True)]
            fz = [abs(im.focal_px - f) / im.focal_se for im, f in zip(fit.images, true_f, strict=True)]
            p, t = s.pairs[0].pan_deg, s.pairs[0].tilt_deg
            im = fit.images[1]
            ea, et = fit.pan_deg - p, fit.tilt_deg - t
            za = max(abs(ea) / np.degrees(im.pan_se), abs(et) / np.degrees(im.tilt_se))
            worst_f = max(worst_f, *map(abs, ferr))
            worst_a = max(worst_a, abs(ea), abs(et))
            worst_z = max(worst_z, za, *fz)
            rows.append([parts[0], f"{zoom:g}x to {zoom * RATIO:g}x", f"{true_f[0]:.0f} / {true_f[1]:.0f}",
                         f"{p:.3f} / {t:.3f}", fit.inliers, f"{ferr[0]:+.3f} / {ferr[1]:+.3f}",
                         f"{100 * fit.images[0].focal_se / true_f[0]:.3f} / {100 * im.focal_se / true_f[1]:.3f}",
                         f"{ea:+.4f} / {et:+.4f}", f"{max(za, *fz):.1f}", f"{fit.rms_px:.3f}", f"{dt:.2f}"])
    return {"name": "zoom_pair",
            "tables": [{"title": "pan --zoom-changed on rendered pairs of real photographs (960x720, zoom x1.5 "
                                 "within the pair, JPEG 95)",
                        "columns": ["photo", "zoom", "true f (px)", "true pan / tilt (deg)", "inliers",
                                    "focal error (%)", "focal SE (%)", "pan / tilt error (deg)",
                                    "worst error / SE", "RMS (px)", "time (s)"],
                        "rows": rows}],
            "targets": [{"what": "zoom-aware pair: each focal length", "target": "within 0.2 %",
                         "measured": f"worst {worst_f:.3f} %", "met": bool(worst_f <= 0.2)},
                        {"what": "zoom-aware pair: pan and tilt", "target": "within 0.01 deg",
                         "measured": f"worst {worst_a:.4f} deg", "met": bool(worst_a <= 0.01)},
                        {"what": "zoom-aware pair: errors against standard errors", "target": "within 3 SE",
                         "measured": f"worst {worst_z:.1f} SE", "met": bool(worst_z <= 3.0)},
                        {"what": "zoom-aware pair: every pair determines its focal lengths",
                         "target": "no refusal", "measured": f"refused: {', '.join(refused) or 'none'}",
                         "met": not refused}],
            "plots": []}


if __name__ == "__main__":
    main(run)
