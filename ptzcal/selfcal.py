"""``ptzcal selfcal``: calibrate a PTZ camera over its whole zoom range from a sweep of its own frames.

Pipeline (docs/selfcal.md): the readings table (``file pan tilt zoom`` per frame, device units or degrees);
features of every frame and matches of the pairs within ``window`` frames of each other in the order given;
per pair a MAGSAC homography (inliers, the parallax check) and, for the start, the closed-form focal
lengths (:func:`ptzcal.geometry.zoom_pair.focals_from_homography`); chained rotations regressed on the
readings for the unit mappings; then the joint robust fit of :mod:`ptzcal.geometry.selfcal` with standard
errors, a cross-validation on held-out frames, and a ptzcal model file.

Example
-------
>>> from ptzcal.synth.sweep import make_sweep, default_model
>>> m = default_model((640, 480), (500.0, 1000.0), zoom_steps=2)
>>> cmd = [[p, t, z] for z in (0.0, 1.0) for t in (300, 900) for p in (-400, 0, 400)]
>>> s = make_sweep(0, n_points=80, noise_px=0.2, model=m, commanded=cmd,
...                pairs=[(i, j) for i in range(12) for j in range(i + 1, 12)])
>>> res = calibrate_matches([(p.first, p.second, p.pts1, p.pts2) for p in s.pairs if len(p.pts1) >= 20],
...                         s.device_pan, s.device_tilt, s.zoom, (640, 480), distortion=False, holdout=0)
>>> [round(float(f)) for f in res.fit.focal_px]
[500, 1000]
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .errors import DegenerateDataError, EstimationError, InputError, PtzcalError
from .geometry.rotation_fit import MIN_MATCHES
from .geometry.selfcal import (
    Observations,
    SelfcalFit,
    fit_selfcal,
    initial_guess,
    residuals_and_jacobian,
    trim_mask,
)

#: a pair is used when it keeps at least this many MAGSAC inliers
MIN_PAIR_INLIERS = 4 * MIN_MATCHES
#: default: frames within this many places of each other in the order given are matched
WINDOW = 8
#: default fraction of frames held out for the cross-validation
HOLDOUT = 0.2


# ------------------------------------------------------------------------------------ readings
def read_readings(path, units: str = "device") -> dict[str, tuple[float, float, float]]:
    """The readings table: one line per frame, ``file pan tilt zoom`` (whitespace or commas; ``#`` comments and
    one header line allowed). Returns ``{file: (pan, tilt, zoom)}``. InputError names the file and line."""
    from .io.text import read_text, source_name

    if units not in ("device", "deg"):
        raise InputError(f"units must be 'device' or 'deg', got {units!r}")
    text, src = read_text(path), source_name(path)
    out: dict[str, tuple[float, float, float]] = {}
    first = True
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].replace(",", " ").split()
        if not line:
            continue
        if len(line) != 4:
            raise InputError(f"expected 4 columns (file pan tilt zoom), got {len(line)}", source=src, line=n)
        header, first = first, False
        try:
            vals = tuple(float(v) for v in line[1:])
        except ValueError:
            if header:
                continue  # a header line
            raise InputError(f"pan, tilt and zoom must be numbers, got {' '.join(line[1:])!r}", source=src,
                             line=n) from None
        if not all(np.isfinite(vals)):
            raise InputError(f"pan, tilt and zoom must be finite, got {' '.join(line[1:])}", source=src, line=n)
        if line[0] in out:
            raise InputError(f"frame {line[0]!r} appears twice", source=src, line=n)
        out[line[0]] = vals
    if len(out) < 3:
        raise InputError(f"a sweep needs readings of at least 3 frames, got {len(out)}", source=src)
    return out


def readings_for(frames, readings: dict, source: str | None = None) -> np.ndarray:
    """(N, 3) readings of ``frames`` (paths), found by the path as given or its file name. InputError names the
    frames without readings."""
    rows, missing = [], []
    for f in frames:
        key = os.fspath(f)
        r = readings.get(key, readings.get(os.path.basename(key)))
        if r is None:
            missing.append(key)
        rows.append(r)
    if missing:
        more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        raise InputError(f"no readings for {', '.join(missing[:3])}{more}", source=source)
    return np.asarray(rows, dtype=np.float64)


# ------------------------------------------------------------------------------------ matching
def match_sweep(frames, window: int = WINDOW, features: str = "sift", max_features: int | None = 3000,
                fast: bool = False, ratio: float = 0.8, progress=None) -> tuple[list, list, tuple[int, int]]:
    """Inlier matches ``(i, j, pts_i, pts_j)`` of the overlapping pairs of a sweep, the rejected pairs
    ``(i, j, reason)`` and the image size. Every pair within ``window`` places is matched; a pair is kept when
    MAGSAC leaves at least ``MIN_PAIR_INLIERS`` inliers and it passes the parallax check."""
    from .zoom_pan import _load

    grays, names = _load(frames)
    return _match_grays(grays, names, window, features, max_features, fast, ratio, progress)


def _match_grays(grays, names, window, features, max_features, fast, ratio, progress):
    """:func:`match_sweep` on loaded gray frames."""
    from .features import detect, match
    from .geometry.zoom_pair import _zoom_homography

    w, h = grays[0].shape[1], grays[0].shape[0]
    feats = []
    for k, (g, n) in enumerate(zip(grays, names, strict=True)):  # one detection per frame
        feats.append(detect(g, features, max_features, fast, n))
        if progress:
            progress("features", k + 1, len(grays))
    cands = [(i, j) for i in range(len(grays)) for j in range(i + 1, min(len(grays), i + window + 1))]
    pairs, rejected = [], []
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    for k, (i, j) in enumerate(cands):  # one robust homography per candidate pair
        p1, p2 = match(feats[i], feats[j], ratio)
        if progress:
            progress("matches", k + 1, len(cands))
        if len(p1) < MIN_PAIR_INLIERS:
            continue  # no overlap: not a rejection
        try:
            _, mask = _zoom_homography(p1, p2, c, c, None)
        except PtzcalError as exc:
            rejected.append((i, j, exc.reason))
            continue
        if mask.sum() >= MIN_PAIR_INLIERS:
            pairs.append((i, j, p1[mask], p2[mask]))
    return pairs, rejected, (w, h)


# ------------------------------------------------------------------------------------ refinement
#: Lucas-Kanade window (px) of the refinement; a match moved further than REFINE_MAX_SHIFT_PX is dropped
REFINE_WINDOW = 21
REFINE_MAX_SHIFT_PX = 2.0


def refine_matches(grays, pairs, fit) -> tuple[list, dict]:
    """Every pair's matches re-measured against the model of a first fit (``fit``, a
    :class:`ptzcal.geometry.selfcal.SelfcalFit` of these frames).

    Why: a feature detector is not perspective-covariant: SIFT locates a blob where its scale space peaks, and
    between two frames that see the same texture through a different perspective or at a different zoom (blurred
    in one, sharp in the other) that peak moves; Lucas-Kanade between views brought into the same geometry does not
    have that error (docs/selfcal.md: 0.057 px from the truth against SIFT's 0.35 px on 12 rendered frames).

    How: for each pair the frame with the longer focal length is the template (the sharper view), the other frame
    is warped into its geometry by the first fit's model (``fit.transfer``: undistort, turn by both frames'
    readings, distort; ``cv2.remap`` bicubic over the matches' bounding box), and Lucas-Kanade (full resolution,
    ``REFINE_WINDOW``) finds each template feature in the warped frame; its match is the model's transfer of that
    position. Both views are then compared in the same geometry, so the detector's bias cancels, and the model
    only has to be right to a fraction of a pixel (its error enters the warp, not the measurement). Matches whose
    window leaves either frame, that Lucas-Kanade loses, or that move more than ``REFINE_MAX_SHIFT_PX`` (a wrong
    match, a moving object) are dropped; a pair left with fewer than ``MIN_PAIR_INLIERS`` keeps its detector matches.

    Not the default yet: the standard errors shrink 5x and the errors left reach 3 SE on the benchmark's quick
    sweep (SIFT's stay within 2.3 SE): ``--refine``.

    Returns the pairs and ``{"pairs_refined", "pairs", "matches_refined", "matches"}``."""
    out, refined, n_in, n_out = [], 0, 0, 0
    for i, j, p1, p2 in pairs:  # one warp and one Lucas-Kanade call per pair (vectorized over its matches)
        pair = _refined_pair(grays, i, j, p1, p2, fit)
        n_in += len(p1)
        if pair is None:
            out.append((i, j, p1, p2))
            continue
        out.append(pair)
        refined, n_out = refined + 1, n_out + len(pair[2])
    return out, {"pairs_refined": refined, "pairs": len(pairs), "matches_refined": n_out, "matches": n_in}


def _refined_pair(grays, i, j, p1, p2, fit):
    """One pair of :func:`refine_matches`: ``(i, j, pts_i, pts_j)`` or None when too few matches survive."""
    import cv2

    from .matching import lk_forward

    f = fit.focal_px[fit.obs.step]
    a, b, pa = (j, i, np.asarray(p2, np.float64)) if f[j] > f[i] else (i, j, np.asarray(p1, np.float64))
    h, w = grays[a].shape[:2]
    pad = REFINE_WINDOW // 2 + 4
    lo = np.maximum(np.floor(pa.min(axis=0)) - pad, 0).astype(int)
    hi = np.minimum(np.ceil(pa.max(axis=0)) + pad + 1, [w, h]).astype(int)
    uu, vv = np.meshgrid(np.arange(lo[0], hi[0], dtype=np.float64), np.arange(lo[1], hi[1], dtype=np.float64))
    m = fit.transfer(a, b, np.column_stack([uu.ravel(), vv.ravel()]))
    m = np.where(np.isfinite(m), m, -1e6).astype(np.float32).reshape(*uu.shape, 2)
    warped = cv2.remap(grays[b], m[..., 0], m[..., 1], cv2.INTER_CUBIC, borderMode=cv2.BORDER_CONSTANT)
    inside_b = cv2.remap(np.ones(grays[b].shape[:2], np.uint8), m[..., 0], m[..., 1], cv2.INTER_NEAREST,
                         borderMode=cv2.BORDER_CONSTANT)
    inside_b = cv2.erode(inside_b, np.ones((REFINE_WINDOW + 4, REFINE_WINDOW + 4), np.uint8),
                         borderType=cv2.BORDER_CONSTANT, borderValue=0)
    sub = np.ascontiguousarray(grays[a][lo[1]:hi[1], lo[0]:hi[0]])
    q, ok = lk_forward(sub, warped, pa - lo, window=REFINE_WINDOW, levels=0)
    ok &= np.all(np.isfinite(q), axis=1) & (np.hypot(*(q - (pa - lo)).T) < REFINE_MAX_SHIFT_PX)
    cell = np.clip(np.rint(np.where(np.isfinite(q), q, 0)).astype(int), 0, [uu.shape[1] - 1, uu.shape[0] - 1])
    ok &= inside_b[cell[:, 1], cell[:, 0]] > 0
    if ok.sum() < MIN_PAIR_INLIERS:
        return None
    pb = fit.transfer(a, b, q[ok] + lo)
    return (i, j, pa[ok], pb) if a == i else (i, j, pb, pa[ok])


# ------------------------------------------------------------------------------------ the result
@dataclass
class SelfcalResult:
    """A self-calibration: the joint fit, the cross-validation, the pairs used and rejected."""

    fit: SelfcalFit
    cross_validation: dict | None
    pairs_used: int
    pairs_rejected: list = field(default_factory=list)
    units: str = "device"
    refinement: dict | None = None

    def model(self, camera_name: str = "camera", provenance: dict | None = None):
        """The ptzcal model (:class:`ptzcal.model.PTZModel`): a zoom step per zoom reading, the unit mappings,
        the head's errors and the cross-validation under ``selfcal`` (informational)."""
        from .model import PTZModel, UnitMapping, ZoomStep

        fit = self.fit
        f, fse = fit.focal_px, fit.focal_se_px
        fy, fyse = fit.fy_px()
        pp, _, ppse, _ = fit.step_values()
        radial = distortion_by_zoom(fit)
        steps = []
        for s, z in enumerate(fit.obs.steps):
            se = {"fx": float(fse[s]), "fy": float(fyse[s]), "ox": float(ppse[s, 0]), "oy": float(ppse[s, 1])}
            dist = None
            if fit.layout.distortion:  # k2 = 0 unless the data support it; 0 where the images do not see it
                row = radial[s]
                dist = (row["k1"], row.get("k2", 0.0), 0.0, 0.0, 0.0)
                se["k1"] = row["k1_se"]
                if fit.layout.k2:
                    se["k2"] = row["k2_se"]
            steps.append(ZoomStep(float(z), float(f[s]), float(fy[s]), float(pp[s, 0]), float(pp[s, 1]),
                                  distortion_model="plumb_bob" if dist else None, distortion=dist,
                                  extra={"standard_errors": se}))
        pan = UnitMapping(scale_deg_per_unit=float(np.degrees(fit.pan_scale)), offset_deg=0.0,
                          direction=fit.directions[0],
                          standard_errors={"scale_deg_per_unit": float(np.degrees(fit.se("pan_scale")))})
        tilt = UnitMapping(scale_deg_per_unit=float(np.degrees(fit.tilt_scale)),
                           offset_deg=float(np.degrees(fit.tilt_offset)), direction=fit.directions[1],
                           standard_errors={"scale_deg_per_unit": float(np.degrees(fit.se("tilt_scale"))),
                                            "offset_deg": float(np.degrees(fit.se("tilt_offset")))})
        w, h = fit.obs.image_size
        return PTZModel(camera_name=camera_name, image_width=w, image_height=h, zoom_table=tuple(steps),
                        pan_units=pan, tilt_units=tilt, reprojection_rms_px=fit.rms_px, provenance=provenance,
                        extra={"selfcal": self.summary()})

    def summary(self) -> dict:
        """Head errors, gauge, fit statistics and cross-validation (degrees and pixels)."""
        fit = self.fit
        out = {"method": "joint robust fit of a sweep (docs/selfcal.md)",
               "readings_units": self.units,
               "pan_offset_gauge": "fixed at 0 deg: a common pan offset is not observable from images",
               "head_errors": {"tilt_axis_error_deg": float(np.degrees(fit.tilt_axis_error)),
                               "tilt_axis_error_deg_se": float(np.degrees(fit.se("tilt_axis_error"))),
                               "base_roll_deg": float(np.degrees(fit.base_roll)),
                               "base_roll_deg_se": float(np.degrees(fit.se("base_roll"))),
                               "note": "applied by center, predict and the world commands"},
               "frames": int(fit.obs.pan.size), "pairs": self.pairs_used, "pairs_rejected": len(self.pairs_rejected),
               "matches": fit.matches, "inliers": fit.inliers, "rms_px": fit.rms_px, "noise_px": fit.sigma_px,
               "distortion": _distortion_summary(fit), "distortion_by_zoom": distortion_by_zoom(fit),
               "pixels": _pixels_summary(fit),
               "standard_errors": _uncertainty_summary(fit)}
        if self.refinement is not None:
            out["refinement"] = {"method": "each match re-measured by Lucas-Kanade against the other frame warped by "
                                           "a first fit (docs/selfcal.md)", **self.refinement}
        if self.cross_validation is not None:
            out["cross_validation"] = self.cross_validation
        return out


#: k1 is seen at a zoom step when the fit tells it from 0 by this many standard errors
K1_SEEN_SE = 3.0


def distortion_by_zoom(fit) -> list[dict]:
    """Per zoom step: the radial distortion the model file carries, whether the images see it, and why.

    k1 (and k2) are polynomials in zoom fitted over every step, so at a narrow field of view, where a k1 of any
    plausible size moves the image corner by a fraction of a pixel, the fit's value is the polynomial's
    extrapolation. A step's distortion is *seen* when its k1 differs from 0 by ``K1_SEEN_SE`` standard errors or
    more (in pixels the same test: k1 and its SE both scale by ``r^3 f`` at the image corner). Where it is not
    seen, the model carries k1 = k2 = 0 with the fit's standard errors (``0 +- SE``: the images bound it, they
    do not measure it) and the row gives the fitted value and the largest pixel change setting it to 0 makes
    (at the image corner; < 3 SE of that pixel effect by construction). Holding the last measured k1 instead
    would have no physical basis: what a zoom lens keeps smooth is its distortion in percent of the field,
    ``k1 r_c^2``, and that k1 would grow as ``1 / r_c^2`` towards the telephoto end.

    Each row: ``zoom``, ``field_of_view_deg`` (diagonal), ``k1``, ``k1_se``, ``seen``, ``k2`` and ``k2_se`` when
    k2 is fitted, and where not seen ``fitted_k1``, ``corner_change_px`` and a ``note``."""
    if not fit.layout.distortion:
        return []
    _, k1, _, k1se = fit.step_values()
    k2, k2se = fit.k2_values()
    w, h = fit.obs.image_size
    rows = []
    for s, z in enumerate(fit.obs.steps):
        r_c = np.hypot(w, h) / 2 / fit.focal_px[s]  # normalized radius of the image corner
        seen = bool(abs(k1[s]) >= K1_SEEN_SE * k1se[s])
        row = {"zoom": float(z), "field_of_view_deg": float(np.degrees(2 * np.arctan(r_c))),
               "k1": float(k1[s]) if seen else 0.0, "k1_se": float(k1se[s]), "seen": seen}
        if fit.layout.k2:  # else k2 is not fitted: 0 by the distortion line's decision, no standard error
            row.update(k2=float(k2[s]) if seen else 0.0, k2_se=float(k2se[s]))
        if not seen:
            shift = (k1[s] + k2[s] * r_c ** 2) * r_c ** 3 * fit.focal_px[s]
            row.update(fitted_k1=float(k1[s]), corner_change_px=float(abs(shift)),
                       note=f"not seen: the images do not tell k1 = {k1[s]:.3g} +- {k1se[s]:.2g} from 0 "
                            f"({K1_SEEN_SE:g} SE); the model carries 0")
        rows.append(row)
    return rows


def _distortion_summary(fit) -> str:
    """What the model's distortion is: none, k1 only (and why k2 is 0), or k1 and k2."""
    if not fit.layout.distortion:
        return "none"
    t = fit.k2_test
    if fit.layout.k2:
        why = (f": the data support it (Wald F = {t['F']:.3g} on {t['dof']} dof, p = {t['p_value']:.2g})" if t
               else ": fitted as asked")
        return f"k1 and k2, polynomials in zoom{why}"
    if t is None:
        return "k1 (polynomial in zoom); k2 = 0 (not fitted, as asked)"
    if "reason" in t:
        return f"k1 (polynomial in zoom); k2 = 0: {t['reason']}"
    return (f"k1 (polynomial in zoom); k2 = 0: the data do not support it (Wald F = {t['F']:.3g} on {t['dof']} dof, "
            f"p = {t['p_value']:.2g} >= {t['threshold_p']:g})")


def _uncertainty_summary(fit) -> dict:
    """How the standard errors were made and how far the model error the residuals show widened them."""
    grow = fit.se_inflation()
    k = int(np.argmax(grow))
    return {"method": "pixel noise on the detections (shared between pairs) plus the model error the residuals "
                      "show, clustered by scene point (docs/selfcal.md)",
            "scene_points": fit.tracks, "largest_widening": float(grow[k]), "widest": fit.layout.names[k]}


def _pixels_summary(fit) -> str:
    if not fit.layout.aspect:
        return "square (fx = fy)"
    k = fit.layout.index("log_aspect")
    return f"fy / fx = {fit.aspect:.6f} +- {fit.aspect * np.sqrt(fit.covariance[k, k]):.2g} (one for every zoom step)"


# ------------------------------------------------------------------------------------ the calibration
def calibrate_matches(pairs, pan, tilt, zoom, image_size, *, distortion: bool = True, holdout: float = HOLDOUT,
                      rejected=(), units: str = "device", progress=None, k2="auto",
                      aspect: bool = False) -> SelfcalResult:
    """Self-calibrate from inlier matches ``(i, j, pts_i, pts_j)`` and the readings (N,) of every frame.

    ``units``: ``device`` or ``deg`` (the readings in degrees: the fitted scale is then a correction near 1).
    ``holdout``: the fraction of frames held out for the cross-validation (0: none). ``k2``: ``"auto"`` (when the
    data support it), True or False; ``aspect``: fit fy / fx (default square pixels)."""
    obs = Observations.from_pairs(pairs, pan, tilt, zoom, image_size)
    fit = fit_selfcal(obs, initial_guess(obs), distortion=distortion, progress=progress, k2=k2, aspect=aspect)
    cv = cross_validate(pairs, pan, tilt, zoom, image_size, distortion, holdout, k2=fit.layout.k2,
                        aspect=aspect) if holdout else None
    return SelfcalResult(fit, cv, len(pairs), list(rejected), units)


def cross_validate(pairs, pan, tilt, zoom, image_size, distortion: bool, holdout: float, k2: bool = False,
                   aspect: bool = False) -> dict:
    """Hold out every ``round(1 / holdout)``-th frame, fit on the pairs of the others, and predict the matches of
    each held-out frame from its readings: the aiming error (px, RMS of the transfer error into the held-out frame,
    and degrees, px / f) per zoom step. The measured matches carry the pixel noise of both frames: ``model_px``
    removes the noise the fit estimates, propagated through each match's transfer (``sqrt(max(rms^2 - E|noise|^2,
    0))``): an estimate of the model's own aiming error. Both over the held-out inliers: wrong matches (a pair
    matched on repeated structure, a moving car) are trimmed as in the fit (:func:`trim_mask`); each
    row says how many of its matches were kept."""
    n = np.asarray(pan).size
    every = max(2, int(round(1 / holdout)))
    held = np.zeros(n, bool)
    held[every // 2::every] = True
    train = [p for p in pairs if not (held[p[0]] or held[p[1]])]
    test = [p for p in pairs if held[p[0]] != held[p[1]]]
    if not train or not test:
        raise DegenerateDataError("the cross-validation has no training or no held-out pairs: use more frames, or "
                                  "--holdout 0")
    obs_train = Observations.from_pairs(train, pan, tilt, zoom, image_size)
    fit = fit_selfcal(obs_train, initial_guess(obs_train), distortion=distortion, k2=k2, aspect=aspect)
    obs_test = Observations.from_pairs(test, pan, tilt, zoom, image_size)
    r, _, G = residuals_and_jacobian(fit.layout, fit.x, obs_test, fit.directions)
    into_fj = held[obs_test.fj]
    into_held = np.where(into_fj[:, None], r[:, :2], r[:, 2:])      # the error in the held-out frame
    S = G @ np.swapaxes(G, 1, 2)                                    # residual covariance per match / sigma^2
    noise_sq = fit.sigma_px ** 2 * np.where(into_fj, S[:, 0, 0] + S[:, 1, 1], S[:, 2, 2] + S[:, 3, 3])
    frame = np.where(into_fj, obs_test.fj, obs_test.fi)
    f = fit.focal_px[obs_test.step[frame]]
    inlier = trim_mask(into_held)
    rows = []
    for s, z in enumerate(obs_test.steps):
        at_step = obs_test.step[frame] == s
        sel = at_step & inlier
        if not sel.any():
            continue
        e2 = float(np.mean(np.sum(into_held[sel] ** 2, axis=1)))
        model_px = float(np.sqrt(max(e2 - float(np.mean(noise_sq[sel])), 0.0)))
        rows.append({"zoom": float(z), "matches": int(at_step.sum()), "inliers": int(sel.sum()),
                     "rms_px": float(np.sqrt(e2)), "model_px": model_px,
                     "rms_deg": float(np.degrees(np.sqrt(e2) / np.mean(f[sel]))),
                     "model_deg": float(np.degrees(model_px / np.mean(f[sel])))})
    return {"held_out_frames": [int(k) for k in np.flatnonzero(held)], "training_pairs": len(train),
            "held_out_pairs": len(test), "per_zoom": rows}


def calibrate_sweep(frames, readings_file, *, units: str = "device", window: int = WINDOW, features: str = "sift",
                    max_features: int | None = 3000, fast: bool = False, ratio: float = 0.8,
                    distortion: bool = True, holdout: float = HOLDOUT, progress=None, k2="auto",
                    aspect: bool = False, refine: bool = False) -> SelfcalResult:
    """Self-calibrate from frames (paths) and their readings table (:func:`read_readings`); the options as
    :func:`calibrate_matches`. ``refine``: re-measure every match against a first fit (:func:`refine_matches`)
    and calibrate from those."""
    from .io.text import source_name
    from .zoom_pan import _load

    if len(frames) < 3:
        raise InputError(f"a sweep needs at least 3 frames, got {len(frames)}")
    rows = readings_for(frames, read_readings(readings_file, units), source_name(readings_file))
    grays, names = _load(frames)
    pairs, rejected, size = _match_grays(grays, names, window, features, max_features, fast, ratio, progress)
    if not pairs:
        raise EstimationError("no two frames overlap (no pair keeps enough inlier matches): a sweep needs "
                              "overlapping frames")
    refinement = None
    if refine:
        obs = Observations.from_pairs(pairs, rows[:, 0], rows[:, 1], rows[:, 2], size)
        first = fit_selfcal(obs, initial_guess(obs), distortion=distortion, k2=k2, aspect=aspect)
        pairs, refinement = refine_matches(grays, pairs, first)
        if progress:
            progress("refining", 1, 1)
    result = calibrate_matches(pairs, rows[:, 0], rows[:, 1], rows[:, 2], size, distortion=distortion,
                               holdout=holdout, rejected=rejected, units=units, k2=k2, aspect=aspect,
                               progress=progress)
    result.refinement = refinement
    return result


def plot_selfcal(result: SelfcalResult, path) -> None:
    """A PNG for a person, drawn with OpenCV (:mod:`ptzcal.drawing`): focal length against zoom with +-3 standard
    errors (each step labelled with its standard error in percent), k1 against zoom with +-3 SE, and the
    histogram of the forward transfer residuals."""
    from .drawing import render_error_bars, render_histogram
    from .io.atomic import write_png

    fit = result.fit
    z, f, fse = fit.obs.steps, fit.focal_px, fit.focal_se_px
    _, k1, _, k1se = fit.step_values()
    panels = [render_error_bars(z, f, 3 * fse, labels=[f"SE {100 * e / v:.2g} %" for e, v in zip(fse, f, strict=True)],
                                title="focal length (+-3 SE)", xlabel="zoom reading", ylabel="focal length (px)")]
    if fit.layout.distortion:
        panels.append(render_error_bars(z, k1, 3 * k1se, title="radial distortion k1 (+-3 SE)",
                                        xlabel="zoom reading", ylabel="k1", colour=(30, 120, 230)))
    r = np.hypot(fit.residuals[:, 0], fit.residuals[:, 1])
    panels.append(render_histogram(r, title=f"residuals: RMS {fit.rms_px:.2f} px, {fit.inliers} of {fit.matches}",
                                   xlabel="forward transfer residual (px)", ylabel="matches"))
    write_png(path, np.hstack(panels))
