"""Benchmark of ``ptzcal pan --zoom-changed`` on rendered pairs of real photographs (zoom 1x to 10x).

Pairs: two 960x720 frames of a PTZ camera whose zoom changes by 1.5x between them, at base zooms 1x, 2x, 5x, 6.67x
(the pair ends at 10x, the top of the issue's range 1x-10x) and 10x (10x to 15x: beyond that range, reported on its
own row), f = 900 px times the zoom, turned by a quarter of the field of view in pan and a tenth in tilt, with a
principal point off the image centre and the head's first tilt -4 degrees; both frames rendered from one real
photograph facing the pair's mean direction (:func:`ptzcal.synth.pair.render_zoom_pair`: the photograph,
band-limited and blurred by a lens PSF, at the first frame's pixel density, so the texture is the same at every zoom
and only the field of view shrinks; Lanczos-4, JPEG quality 95). The fit: ``estimate_zoom_rotation`` with the
principal points known (a model file at the two zoom readings with ``--zoom-changed``: the focal lengths are
estimated), with the default matcher ``lk`` (ORB for the homography, then Lucas-Kanade at full resolution) and with
SIFT matches alone (the previous default), in the same run. Errors against the truth: each focal length (%), the
ratio f2/f1, pan and tilt (degrees), and how many standard errors they are. OpenCV's stitching pipeline on the same
frames (:mod:`benchmarks.cv_detail`: SIFT, BestOf2NearestRangeMatcher, HomographyBasedEstimator, BundleAdjusterRay
with a focal length per image): its focal errors and its rotation error (the angle between the estimated and the
true rotation from frame 1 to frame 2, given for every row). What limits the focal (:func:`_bounds`): the Cramer-Rao
bound given the correspondences (the fit's noise-only covariance, noise from the residuals of the Lucas-Kanade
correspondences) and given every pixel of the zoomed-in frame (its intensity noise from the aligned frames'
difference). A Monte Carlo (the pair's direction jittered, 1 grey level of noise per frame) checks that the standard
errors match the scatter of the errors; one diagnostic row renders without the lens PSF, as the previous round did.

Run: ``python -m benchmarks --only zoom_pair [--quick]`` (or ``python -m benchmarks.bench_zoom_pair``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import main
from ptzcal.synth.pair import ZoomPairScene, render_zoom_pair, zoom_pair_errors

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
PHOTOS = [("sf-pair", "San_Francisco_2315.jpg"), ("panorama-outdoor1", "img2.jpg"), ("alcatraz-pair", "alcatraz1.jpg")]
ZOOMS = (1.0, 2.0, 5.0, 20.0 / 3.0, 10.0)
#: the issue's targets are for zoom 1x to 10x: a pair ending beyond this zoom is reported on its own target row
RANGE_TOP = 10.0
#: the pairs' scene (frame size, f = 900 px times the zoom, ratio 1.5, first tilt, the photograph's band limit and
#: lens PSF, JPEG): ptzcal.synth.pair.ZoomPairScene, rendered by render_zoom_pair
SCENE = ZoomPairScene()


#: Monte Carlo: trials (quick, full) at these zooms (quick: the last only), on the first photograph
MC_TRIALS = (4, 20)
MC_ZOOMS = (2.0, 10.0)
MATCHERS = ("lk", "sift")
#: cv2.detail's matcher window for a pair (every frame within it of another is matched)
DETAIL_WINDOW = 2


def _rotation_error_deg(R_est, R_true) -> float:
    """Angle (deg) of ``R_est R_true^T``: how far an estimated rotation is from the truth."""
    c = (np.trace(np.asarray(R_est) @ np.asarray(R_true).T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _true_rotation(s) -> np.ndarray:
    """The rotation from frame 1's camera coordinates to frame 2's (``B_2^T B_1``)."""
    return s.bases[1].T @ s.bases[0]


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
    err, se = zoom_pair_errors(fit, s)
    a, b = fit.images
    k = fit.covariance.shape[0] - 2                               # the focal lengths are the last two parameters
    crlb = 100 * np.sqrt(fit.noise_covariance[k, k]) / a.focal_px
    return {"err": err, "se": se, "z": max(abs(err[k]) / se[k] for k in err), "inliers": fit.inliers,
            "rms": fit.rms_px, "time": dt, "features": fit.features, "warned": bool(caught),
            "rot": _rotation_error_deg(b.R_1k, _true_rotation(s)), "crlb_f1": crlb}


def _detail_row(frames, s, head) -> tuple[list, dict]:
    """cv2.detail on the same frames (:func:`benchmarks.cv_detail.detail_cameras`): a table row and its errors."""
    from benchmarks.cv_detail import detail_cameras

    t0 = time.perf_counter()
    f, R = detail_cameras(frames, DETAIL_WINDOW, keep_close_pairs=True)
    dt = time.perf_counter() - t0
    if not np.all(np.isfinite(f)):
        return [*head, "cv2.detail", "-", "failed", "-", "-", "-", "-", "-", "-", f"{dt:.2f}"], {}
    e1, e2 = (100 * (f[k] / s.intrinsics[k].fx - 1) for k in (0, 1))
    rot = _rotation_error_deg(R[1].T @ R[0], _true_rotation(s))
    ratio = 100 * (f[1] / f[0] / (s.intrinsics[1].fx / s.intrinsics[0].fx) - 1)
    return ([*head, "cv2.detail (BundleAdjusterRay)", "-", f"{e1:+.4f} / {e2:+.4f}", "-", f"{ratio:+.5f}", "-",
             f"{rot:.5f}", "-", "-", f"{dt:.2f}"], {"f": max(abs(e1), abs(e2)), "rot": rot})


def _lk_row(r, head) -> list:
    e, se = r["err"], r["se"]
    return [*head, r["features"], r["inliers"], f"{e['f1']:+.4f} / {e['f2']:+.4f}",
            f"{se['f1']:.4f} / {se['f2']:.4f}{' (warned)' if r['warned'] else ''}",
            f"{e['ratio']:+.5f} ({se['ratio']:.5f})", f"{e['pan']:+.5f} / {e['tilt']:+.5f}", f"{r['rot']:.5f}",
            f"{r['z']:.1f}", f"{r['rms']:.3f}", f"{r['time']:.2f}"]


def _bounds(frames, s, r: dict) -> dict:
    """What limits the focal length of one pair: the Cramer-Rao bound of f1 (%) given the correspondences (``r``'s
    ``crlb_f1``: the fit's noise-only covariance) and given every pixel of the zoomed-in frame.

    The pixel bound: the zoomed-out frame warped onto the zoomed-in one by the true homography (bicubic) predicts
    every pixel ``T(x) = W_theta(x) + n`` with ``theta`` (pan, tilt, f1, f2), the zoomed-in frame taken as exact and
    ``n`` white with the robust sigma of ``T - W``; Fisher information ``sum_x g g^T / sigma^2`` with
    ``g = dW_theta(x) / dtheta = grad W(x)^T D(x)^-1 dg_theta(x) / dtheta`` (``g_theta(x)``: the pixel of the
    zoomed-out frame x shows, D its Jacobian in x; derivatives by central differences). JPEG's correlated
    noise makes it a bound no matcher of these frames can beat, if optimistic.
    """
    import cv2

    from ptzcal.geometry.head import head_rotation
    from ptzcal.geometry.rotation_fit import transfer

    k0, k1 = (k.K for k in s.intrinsics)
    tilt1 = np.radians(s.tilt_deg[0])

    def inverse_h(theta):  # zoomed-in pixel -> zoomed-out pixel
        pan, tilt, f1, f2 = theta
        K0 = k0.copy()
        K0[0, 0] = K0[1, 1] = f1
        K1 = k1.copy()
        K1[0, 0] = K1[1, 1] = f2
        B0, B1 = head_rotation(0.0, tilt1), head_rotation(pan, tilt1 + tilt)
        return K0 @ B0.T @ B1 @ np.linalg.inv(K1)

    theta = np.array([np.radians(s.pairs[0].pan_deg), np.radians(s.pairs[0].tilt_deg), k0[0, 0], k1[0, 0]])
    Hinv = inverse_h(theta)
    T, O = (np.float32(f) for f in frames[::-1])
    W = cv2.warpPerspective(O, Hinv, T.shape[::-1], flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    gx, gy = (cv2.Scharr(W, cv2.CV_32F, *d) / 32.0 for d in ((1, 0), (0, 1)))
    h, w = T.shape
    ys, xs = np.mgrid[4:h - 4, 4:w - 4]
    x = np.column_stack([xs.ravel(), ys.ravel()]).astype(np.float64)
    grad = np.column_stack([gx[4:h - 4, 4:w - 4].ravel(), gy[4:h - 4, 4:w - 4].ravel()]).astype(np.float64)
    diff = (T - W)[4:h - 4, 4:w - 4].ravel()
    ok = np.isfinite(diff) & np.all(np.isfinite(grad), axis=1)
    x, grad, diff = x[ok], grad[ok], diff[ok]
    sigma = 1.4826 * np.median(np.abs(diff - np.median(diff)))
    step = np.array([1e-6, 1e-6, 1e-3 * theta[2], 1e-3 * theta[3]])
    dg = np.stack([(transfer(inverse_h(theta + step[i] * np.eye(4)[i]), x)
                    - transfer(inverse_h(theta - step[i] * np.eye(4)[i]), x)) / (2 * step[i]) for i in range(4)], -1)
    e = 0.5
    D = np.stack([(transfer(Hinv, x + [e, 0]) - transfer(Hinv, x - [e, 0])),
                  (transfer(Hinv, x + [0, e]) - transfer(Hinv, x - [0, e]))], -1) / (2 * e)       # (n, 2, 2)
    g = np.einsum("na,nab,nbp->np", grad, np.linalg.inv(D), dg)
    cov = np.linalg.inv(g.T @ g / sigma ** 2)
    return {"pixels": 100 * np.sqrt(cov[2, 2]) / theta[2], "matches": r["crlb_f1"], "sigma": sigma, "n": len(x)}


def _accuracy(photos, zooms) -> tuple[list, list, dict]:
    """The accuracy table (every photograph, zoom and matcher, and cv2.detail), the bounds table of the lk rows,
    and the worst values (lk rows within the issue's zoom range, the pairs beyond it, cv2.detail)."""
    import cv2

    rows, bound_rows = [], []
    worst = {"f": 0.0, "f_beyond": 0.0, "a": 0.0, "z": 0.0, "refused": [], "time": [], "sift_f": 0.0,
             "rot": 0.0, "cv_f": 0.0, "cv_rot": 0.0, "beyond": [], "bound_beyond": 0.0}
    for parts in photos:
        photo = cv2.imread(str(DATA.joinpath(*parts)))
        for zoom in zooms:
            s, model, frames = render_zoom_pair(photo, zoom)
            beyond = zoom * SCENE.ratio > RANGE_TOP + 1e-9
            head = [parts[0], f"{zoom:.3g}x to {zoom * SCENE.ratio:.3g}x{' (beyond 10x)' if beyond else ''}",
                    f"{s.intrinsics[0].fx:.0f} / {s.intrinsics[1].fx:.0f}",
                    f"{s.pairs[0].pan_deg:.3f} / {s.pairs[0].tilt_deg:.3f}"]
            for features in MATCHERS:
                r = _fit(frames, s, model, features)
                if isinstance(r, str):
                    rows.append([*head, features, "-", f"refused: {r[:60]}...", *["-"] * 7])
                    if features == "lk":
                        worst["refused"].append(f"{parts[0]} {zoom:.3g}x")
                    continue
                rows.append(_lk_row(r, head))
                if features != "lk":
                    worst["sift_f"] = max(worst["sift_f"], abs(r["err"]["f1"]), abs(r["err"]["f2"]))
                    continue
                _worst_lk(worst, r, beyond)
                b = _bounds(frames, s, r)
                if beyond:
                    worst["bound_beyond"] = max(worst["bound_beyond"], b["pixels"], b["matches"])
                # the RMS change of the correspondences (rotation and ratio refitted) that 0.2 % of f1 makes: with
                # the bound SE = sigma / |J_f (orthogonal)|, it is (0.2 / SE) sigma / sqrt(n), sigma per coordinate
                moved = 0.2 / b["matches"] * r["rms"] / np.sqrt(2.0) / np.sqrt(r["inliers"])
                bound_rows.append([*head[:2], r["inliers"], f"{r['err']['f1']:+.4f}", f"{r['se']['f1']:.4f}",
                                   f"{b['matches']:.4f}", f"{b['pixels']:.4f}", f"{b['sigma']:.2f}",
                                   f"{abs(r['err']['f1']) / b['matches']:.1f}", f"{moved:.4f}"])
            row, cv = _detail_row(frames, s, head)
            rows.append(row)
            worst["cv_f"] = max(worst["cv_f"], cv.get("f", np.inf))
            worst["cv_rot"] = max(worst["cv_rot"], cv.get("rot", np.inf))
    return rows, bound_rows, worst


def _worst_lk(worst: dict, r: dict, beyond: bool) -> None:
    """Fold one lk row into the worst values: the focal errors within the issue's range and beyond it apart."""
    f = max(abs(r["err"]["f1"]), abs(r["err"]["f2"]))
    worst["f_beyond" if beyond else "f"] = max(worst["f_beyond" if beyond else "f"], f)
    worst["a"] = max(worst["a"], abs(r["err"]["pan"]), abs(r["err"]["tilt"]))
    worst["z"] = max(worst["z"], r["z"])
    worst["rot"] = max(worst["rot"], r["rot"])
    worst["time"].append(r["time"])


def _monte_carlo(photo_parts, zooms, trials: int, psf_px: float = SCENE.psf_px) -> tuple[list, float]:
    """std(error) / mean(SE) of f1, the ratio, pan and tilt over jittered, noisy renders; and the worst factor."""
    import cv2

    photo = cv2.imread(str(DATA.joinpath(*photo_parts)))
    rows, worst = [], 0.0
    for zoom in zooms:
        rng = np.random.default_rng(int(zoom * 10))
        runs = [_fit(f, s, m, "lk") for s, m, f in (render_zoom_pair(photo, zoom, rng, 1.0, psf_px)
                                                       for _ in range(trials))]
        runs = [r for r in runs if not isinstance(r, str)]
        keys = ("f1", "ratio", "pan", "tilt")
        ratio = {k: float(np.std([r["err"][k] for r in runs], ddof=1) / np.mean([r["se"][k] for r in runs]))
                 for k in keys}
        worst = max(worst, *(abs(np.log(v)) for v in ratio.values()))
        rows.append([photo_parts[0], f"{zoom:g}x to {zoom * SCENE.ratio:g}x",
                     f"{psf_px:g} px" if psf_px > 0 else "none (diagnostic: the previous round's renders)",
                     len(runs), f"{np.std([r['err']['f1'] for r in runs], ddof=1):.4f} / "
                     f"{np.mean([r['se']['f1'] for r in runs]):.4f} / {np.mean([r['crlb_f1'] for r in runs]):.4f}",
                     *(f"{ratio[k]:.2f}" for k in keys)])
    return rows, float(np.exp(worst))


def _targets(w: dict, mc_worst: float) -> list:
    median_t = float(np.median(w["time"])) if w["time"] else float("nan")
    return [{"what": "zoom-aware pair: each focal length (lk), pairs within the issue's zoom range 1x-10x",
             "target": "within 0.2 %", "measured": f"worst {w['f']:.3f} % (SIFT matches, all pairs: "
                                                   f"{w['sift_f']:.3f} %)", "met": bool(w["f"] <= 0.2)},
            {"what": "zoom-aware pair: each focal length (lk), the 10x-15x pair (beyond the issue's range)",
             "target": "within 0.2 %", "measured": f"worst {w['f_beyond']:.3f} % (its Cramer-Rao bound up to "
                                                   f"{w['bound_beyond']:.3f} %)", "met": bool(w["f_beyond"] <= 0.2)},
            {"what": "zoom-aware pair: pan and tilt (lk)", "target": "within 0.01 deg",
             "measured": f"worst {w['a']:.4f} deg", "met": bool(w["a"] <= 0.01)},
            {"what": "zoom-aware pair: errors against standard errors (lk)", "target": "within 3 SE",
             "measured": f"worst {w['z']:.1f} SE", "met": bool(w["z"] <= 3.0)},
            {"what": "zoom-aware pair: standard errors against Monte Carlo scatter",
             "target": "std / SE within a factor 1.5", "measured": f"worst factor {mc_worst:.2f}",
             "met": bool(mc_worst <= 1.5)},
            {"what": "zoom-aware pair: against OpenCV's cv2.detail bundle adjustment (focal per image), same frames",
             "target": "more accurate", "measured": f"worst focal {w['f']:.3f} / {w['f_beyond']:.3f} % (cv2.detail "
                                                    f"{w['cv_f']:.3f} %), rotation {w['rot']:.4f} deg (cv2.detail "
                                                    f"{w['cv_rot']:.4f} deg)",
             "met": bool(max(w["f"], w["f_beyond"]) < w["cv_f"] and w["rot"] < w["cv_rot"])},
            {"what": "zoom-aware pair: every pair determines its focal lengths (lk)",
             "target": "no refusal", "measured": f"refused: {', '.join(w['refused']) or 'none'}",
             "met": not w["refused"]},
            {"what": "zoom-aware pair: time per pair in process (lk, median)", "target": "-",
             "measured": f"{median_t:.2f} s", "met": True}]


def run(quick: bool = False) -> dict:
    photos = [p for p in PHOTOS if DATA.joinpath(*p).exists()][: 1 if quick else None]
    rows, bound_rows, w = _accuracy(photos, (1.0, 10.0) if quick else ZOOMS)
    mc_zooms, trials = (MC_ZOOMS[-1:], MC_TRIALS[0]) if quick else (MC_ZOOMS, MC_TRIALS[1])
    mc_rows, mc_worst = _monte_carlo(photos[0], mc_zooms, trials) if photos else ([], 1.0)
    if photos:  # the diagnostic: the same Monte Carlo at the narrowest pair on the previous round's renders
        mc_rows += _monte_carlo(photos[0], mc_zooms[-1:], trials, psf_px=0.0)[0]
    return {"name": "zoom_pair",
            "tables": [{"title": "pan --zoom-changed on rendered pairs of real photographs (960x720, zoom x1.5 "
                                 "within the pair, lens PSF 0.7 px, JPEG 95): lk (default), SIFT matches and "
                                 "OpenCV's cv2.detail bundle adjustment in the same run",
                        "columns": ["photo", "zoom", "true f (px)", "true pan / tilt (deg)", "matcher", "inliers",
                                    "focal error (%)", "focal SE (%)", "f2/f1 error (SE) (%)",
                                    "pan / tilt error (deg)", "rotation error (deg)", "worst error / SE",
                                    "RMS (px)", "time (s)"],
                        "rows": rows},
                       {"title": "What limits the focal length (lk): its error and SE against the Cramer-Rao "
                                 "bound given the correspondences (noise from their residuals) and given every "
                                 "pixel of the zoomed-in frame (noise from the aligned frames' difference)",
                        "columns": ["photo", "zoom", "correspondences", "f1 error (%)", "f1 SE (%)",
                                    "bound, correspondences (%)", "bound, every pixel (%)", "pixel noise (grey)",
                                    "|error| / bound", "0.2 % of f1 moves the matches by (px RMS)"],
                        "rows": bound_rows},
                       {"title": "Monte Carlo of the lk fit: scatter of the errors over their standard errors "
                                 "(1 = honest; pair direction jittered, 1 grey level of noise, JPEG 95); the "
                                 "last row renders without the lens PSF and is not in the target",
                        "columns": ["photo", "zoom", "lens PSF", "trials",
                                    "f1: std of error / mean SE / mean bound (%)", "f1 std/SE", "f2/f1 std/SE",
                                    "pan std/SE", "tilt std/SE"],
                        "rows": mc_rows}],
            "targets": _targets(w, mc_worst),
            "plots": []}


if __name__ == "__main__":
    main(run)
