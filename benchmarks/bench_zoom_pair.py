"""Benchmark of ``ptzcal pan --zoom-changed`` on rendered pairs of real photographs (zoom 1x to 10x).

Pairs: two 960x720 frames of a PTZ camera whose zoom changes by 1.5x between them, at base zooms 1x, 2x, 5x,
10x (f = 900 px times the zoom), turned by a quarter of the field of view in pan and a tenth in tilt, with a
principal point off the image centre and the head's first tilt -4 degrees; both frames rendered from one real
photograph facing the pair's mean direction (:func:`render_pair`: Lanczos-4, JPEG quality 95; the photograph,
band-limited, has the first frame's pixel density, so the texture is the same at every zoom and only the field
of view shrinks). The fit: ``estimate_zoom_rotation`` with the principal points known (a model file at the two
zoom readings with ``--zoom-changed``: the focal lengths are estimated), with the default matcher ``lk`` (SIFT for
the homography, then Lucas-Kanade at full resolution) and with SIFT matches alone (the previous default), in the
same run. Errors against the truth: each focal length (%), the ratio f2/f1, pan and tilt (degrees), and how many
standard errors they are. A Monte Carlo (the pair's direction jittered, 1 grey level of noise per frame) checks
that the standard errors match the scatter of the errors.

Run: ``python -m benchmarks --only zoom_pair [--quick]`` (or ``python -m benchmarks.bench_zoom_pair``).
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
TILT_DEG = -4.0
#: the photograph, downscaled to at most this many frame widths, covers both frames of every pair
PHOTO_WIDTH = 1.7
#: and by at least this factor (INTER_AREA): resampling detail near the photograph's own Nyquist limit (Lanczos-4,
#: at the first frame's pixel density) errs by amounts that depend on the sub-pixel phase, a smooth error field
#: over the frame that a lens (which blurs before the sensor samples) does not make: measured, it doubled the
#: focal scatter at 10x on panorama-outdoor1 (1.0 % against 0.48 % band-limited)
PHOTO_BAND_LIMIT = 0.8
JPEG_QUALITY = 95


def render_pair(photo, zoom: float, rng=None, noise_gray: float = 0.0):
    """Truth and rendered gray frames of one pair at base ``zoom``; with ``rng`` the pair's direction is jittered
    (up to a twentieth of the field of view: other pixels of the photograph, another sampling) and Gaussian noise of
    ``noise_gray`` grey levels is added to each frame before its JPEG compression (a Monte Carlo trial)."""
    import cv2

    from ptzcal.geometry.head import head_rotation
    from ptzcal.model import PTZModel, UnitMapping, ZoomStep
    from ptzcal.synth.sweep import jpeg_roundtrip, make_sweep

    f1, f2 = F0 * zoom, F0 * zoom * RATIO
    fov = np.degrees(2 * np.arctan(W / 2 / f1))
    steps = (ZoomStep(0.0, f1, f1, (W - 1) / 2 + 6.0, (H - 1) / 2 - 4.0),
             ZoomStep(1.0, f2, f2, (W - 1) / 2 + 3.0, (H - 1) / 2 - 2.0))
    model = PTZModel(camera_name="bench", image_width=W, image_height=H, zoom_table=steps,
                     pan_units=UnitMapping(1.0), tilt_units=UnitMapping(1.0))
    pan, tilt = 0.25 * fov, 0.1 * fov
    dp, dt = (0.0, 0.0) if rng is None else rng.uniform(-0.05 * fov, 0.05 * fov, 2)
    s = make_sweep(0, n_points=1, model=model, commanded=[[dp - pan / 2, TILT_DEG + dt - tilt / 2, 0.0],
                                                          [dp + pan / 2, TILT_DEG + dt + tilt / 2, 1.0]])
    # the photograph faces the pair's mean direction (pan 0, tilt TILT_DEG), at the first frame's pixel density
    ph, pw = photo.shape[:2]
    scale = min(PHOTO_BAND_LIMIT, PHOTO_WIDTH * W / pw)
    small = cv2.resize(photo, (round(pw * scale), round(ph * scale)), interpolation=cv2.INTER_AREA)
    k_photo = np.array([[f1, 0, (small.shape[1] - 1) / 2], [0, f1, (small.shape[0] - 1) / 2], [0, 0, 1]])
    B_photo = head_rotation(0.0, np.radians(TILT_DEG))
    frames = []
    for k, B in zip(s.intrinsics, s.bases, strict=True):
        Hp = k.K @ B.T @ B_photo @ np.linalg.inv(k_photo)
        img = cv2.warpPerspective(small, Hp / Hp[2, 2], (W, H), flags=cv2.INTER_LANCZOS4)
        if noise_gray > 0:
            img = np.clip(img + rng.normal(0.0, noise_gray, img.shape), 0, 255).astype(np.uint8)
        frames.append(cv2.cvtColor(jpeg_roundtrip(img, JPEG_QUALITY), cv2.COLOR_BGR2GRAY))
    return s, model, frames


#: Monte Carlo: trials (quick, full) at these zooms (quick: the last only), on the first photograph
MC_TRIALS = (4, 20)
MC_ZOOMS = (2.0, 10.0)
MATCHERS = ("lk", "sift")


def _fit(frames, s, model, features: str):
    """The zoom-aware fit of one rendered pair and its errors: a dict, or the reason of a refusal (str)."""
    import warnings

    from ptzcal.errors import DegenerateDataError
    from ptzcal.zoom_pan import estimate_zoom_rotation

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fit = estimate_zoom_rotation(*frames, model=model, zooms=[0.0, 1.0], zoom_changed=True,
                                         tilt1=np.radians(s.tilt_deg[0]), features=features)
    except DegenerateDataError as exc:  # an honest refusal: the pair does not determine the focal lengths
        return exc.reason
    dt = time.perf_counter() - t0
    true_f = [k.fx for k in s.intrinsics]
    a, b = fit.images
    err = {"f1": 100 * (a.focal_px / true_f[0] - 1), "f2": 100 * (b.focal_px / true_f[1] - 1),
           "ratio": 100 * (b.focal_ratio / (true_f[1] / true_f[0]) - 1),
           "pan": fit.pan_deg - s.pairs[0].pan_deg, "tilt": fit.tilt_deg - s.pairs[0].tilt_deg}
    se = {"f1": 100 * a.focal_se / a.focal_px, "f2": 100 * b.focal_se / b.focal_px,
          "ratio": 100 * b.focal_ratio_se / b.focal_ratio, "pan": np.degrees(b.pan_se),
          "tilt": np.degrees(b.tilt_se)}
    return {"err": err, "se": se, "z": max(abs(err[k]) / se[k] for k in err), "inliers": fit.inliers,
            "rms": fit.rms_px, "time": dt, "features": fit.features, "warned": bool(caught)}


def _accuracy(photos, zooms) -> tuple[list, dict]:
    """The accuracy table (every photograph, zoom and matcher) and the worst values of the lk rows."""
    import cv2

    rows, worst = [], {"f": 0.0, "a": 0.0, "z": 0.0, "ratio_z": 0.0, "refused": [], "time": [], "sift_f": 0.0}
    for parts in photos:
        photo = cv2.imread(str(DATA.joinpath(*parts)))
        for zoom in zooms:
            s, model, frames = render_pair(photo, zoom)
            head = [parts[0], f"{zoom:g}x to {zoom * RATIO:g}x", f"{s.intrinsics[0].fx:.0f} / "
                    f"{s.intrinsics[1].fx:.0f}", f"{s.pairs[0].pan_deg:.3f} / {s.pairs[0].tilt_deg:.3f}"]
            for features in MATCHERS:
                r = _fit(frames, s, model, features)
                if isinstance(r, str):
                    rows.append([*head, features, "-", f"refused: {r[:60]}...", "-", "-", "-", "-", "-", "-"])
                    if features == "lk":
                        worst["refused"].append(f"{parts[0]} {zoom:g}x")
                    continue
                e, se = r["err"], r["se"]
                rows.append([*head, r["features"], r["inliers"], f"{e['f1']:+.4f} / {e['f2']:+.4f}",
                             f"{se['f1']:.4f} / {se['f2']:.4f}{' (warned)' if r['warned'] else ''}",
                             f"{e['ratio']:+.5f} ({se['ratio']:.5f})", f"{e['pan']:+.5f} / {e['tilt']:+.5f}",
                             f"{r['z']:.1f}", f"{r['rms']:.3f}", f"{r['time']:.2f}"])
                if features != "lk":
                    worst["sift_f"] = max(worst["sift_f"], abs(e["f1"]), abs(e["f2"]))
                    continue
                worst["f"] = max(worst["f"], abs(e["f1"]), abs(e["f2"]))
                worst["a"] = max(worst["a"], abs(e["pan"]), abs(e["tilt"]))
                worst["z"] = max(worst["z"], r["z"])
                worst["time"].append(r["time"])
    return rows, worst


def _monte_carlo(photo_parts, zooms, trials: int) -> tuple[list, float]:
    """std(error) / mean(SE) of f1, the ratio, pan and tilt over jittered, noisy renders; and the worst |ratio - 1|."""
    import cv2

    photo = cv2.imread(str(DATA.joinpath(*photo_parts)))
    rows, worst = [], 0.0
    for zoom in zooms:
        rng = np.random.default_rng(int(zoom * 10))
        runs = [_fit(f, s, m, "lk") for s, m, f in (render_pair(photo, zoom, rng, 1.0) for _ in range(trials))]
        runs = [r for r in runs if not isinstance(r, str)]
        keys = ("f1", "ratio", "pan", "tilt")
        ratio = {k: float(np.std([r["err"][k] for r in runs], ddof=1) / np.mean([r["se"][k] for r in runs]))
                 for k in keys}
        worst = max(worst, *(abs(np.log(v)) for v in ratio.values()))
        rows.append([photo_parts[0], f"{zoom:g}x", len(runs),
                     f"{np.std([r['err']['f1'] for r in runs], ddof=1):.4f} / "
                     f"{np.mean([r['se']['f1'] for r in runs]):.4f}",
                     *(f"{ratio[k]:.2f}" for k in keys)])
    return rows, float(np.exp(worst))


def run(quick: bool = False) -> dict:
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()][: 1 if quick else None]
    rows, w = _accuracy(photos, (1.0, 10.0) if quick else ZOOMS)
    mc_zooms, trials = (MC_ZOOMS[-1:], MC_TRIALS[0]) if quick else (MC_ZOOMS, MC_TRIALS[1])
    mc_rows, mc_worst = _monte_carlo(photos[0], mc_zooms, trials) if photos else ([], 1.0)
    median_t = float(np.median(w["time"])) if w["time"] else float("nan")
    return {"name": "zoom_pair",
            "tables": [{"title": "pan --zoom-changed on rendered pairs of real photographs (960x720, zoom x1.5 "
                                 "within the pair, JPEG 95): lk (default) and SIFT matches in the same run",
                        "columns": ["photo", "zoom", "true f (px)", "true pan / tilt (deg)", "matcher", "inliers",
                                    "focal error (%)", "focal SE (%)", "f2/f1 error (SE) (%)",
                                    "pan / tilt error (deg)", "worst error / SE", "RMS (px)", "time (s)"],
                        "rows": rows},
                       {"title": "Monte Carlo of the lk fit: scatter of the errors over their standard errors "
                                 "(1 = honest; pair direction jittered, 1 grey level of noise, JPEG 95)",
                        "columns": ["photo", "zoom", "trials", "f1: std of error / mean SE (%)", "f1 std/SE",
                                    "f2/f1 std/SE", "pan std/SE", "tilt std/SE"],
                        "rows": mc_rows}],
            "targets": [{"what": "zoom-aware pair: each focal length (lk)", "target": "within 0.2 %",
                         "measured": f"worst {w['f']:.3f} % (SIFT matches: {w['sift_f']:.3f} %)",
                         "met": bool(w["f"] <= 0.2)},
                        {"what": "zoom-aware pair: pan and tilt (lk)", "target": "within 0.01 deg",
                         "measured": f"worst {w['a']:.4f} deg", "met": bool(w["a"] <= 0.01)},
                        {"what": "zoom-aware pair: errors against standard errors (lk)", "target": "within 3 SE",
                         "measured": f"worst {w['z']:.1f} SE", "met": bool(w["z"] <= 3.0)},
                        {"what": "zoom-aware pair: standard errors against Monte Carlo scatter",
                         "target": "std / SE within a factor 1.5",
                         "measured": f"worst factor {mc_worst:.2f}", "met": bool(mc_worst <= 1.5)},
                        {"what": "zoom-aware pair: every pair determines its focal lengths (lk)",
                         "target": "no refusal", "measured": f"refused: {', '.join(w['refused']) or 'none'}",
                         "met": not w["refused"]},
                        {"what": "zoom-aware pair: time per pair in process (lk, median)", "target": "-",
                         "measured": f"{median_t:.2f} s", "met": True}],
            "plots": []}


if __name__ == "__main__":
    main(run)
