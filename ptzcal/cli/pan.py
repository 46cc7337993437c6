"""``ptzcal pan``: pan, tilt (roll) and focal length from images of a camera turning about its centre."""

from __future__ import annotations

import click
import numpy as np

from . import options
from .options import FiniteFloat


@click.command()
@click.argument("images", nargs=-1, type=click.Path(dir_okay=False))
@options.intrinsics
@click.option("--zoom", "zoom", default=None, metavar="Z[,Z2,...]",
              help="Zoom value(s): intrinsics interpolated from the model file's zoom table; one value per image "
                   "for images taken at different zooms (the focal lengths are then known, or with --zoom-changed "
                   "estimated from there).")
@options.extrapolate
@click.option("--zoom-changed", is_flag=True,
              help="The zoom differs between the images: estimate a focal length per image (docs/pan.md).")
@click.option("--focal", "focal_px", type=FiniteFloat(minimum=0.0), default=None,
              help="Focal length in pixels (square pixels, principal point at the image centre).")
@click.option("--motion", "--model", "model", type=click.Choice(["pan", "pan-tilt", "full"]), default="pan-tilt",
              show_default=True, help="The head motion fitted: pan (1 dof), pan-tilt (2 dof), full (pan, tilt and "
                                      "roll). --model is its old spelling.")
@click.option("--tilt", "tilt_value", type=FiniteFloat(), default=None,
              help="Absolute tilt of the first image in degrees, or device units with --units device (the relative "
                   "rotation depends on it; without it 0 deg, level). With it a model file's selfcal.head_errors are "
                   "applied: the angles are the head's readings.")
@click.option("--units", type=click.Choice(["deg", "device"]), default="deg", show_default=True,
              help="Units of --tilt: degrees, or the head's device units through the model file's ptz.tilt mapping "
                   "(--intrinsics MODEL; its standard errors go into the head's readings'); needs --tilt.")
@click.option("--estimate-center", is_flag=True,
              help="Also estimate the principal point (3+ images turning about two axes).")
@click.option("--features", type=click.Choice(["lk", "sift", "orb", "akaze"]), default=None,
              help="lk (default): ORB at 640 px for a homography, then Lucas-Kanade on corners at full resolution "
                   "(falls back to SIFT when that finds too little); sift, orb, akaze: detect at full resolution.")
@click.option("--max-features", type=click.IntRange(min=10), default=None,
              help="Keypoints per image (default 8000 SIFT, 5000 ORB/AKAZE; 2000 with --fast).")
@click.option("--ratio", type=click.FloatRange(0.1, 1.0), default=0.8, show_default=True,
              help="Lowe's ratio test threshold.")
@click.option("--fast", is_flag=True, help="With sift/orb/akaze (alone: sift): detect on images downscaled to 800 px "
              "(at most 2000 keypoints).")
@click.option("--matches", "matches_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Skip detection: matched pixels, rows 'u1 v1 u2 v2'.")
@options.image_size("Image size for --matches without images (for the principal point), e.g. 1280x960.")
@click.option("--draw", "draw_file", type=click.Path(dir_okay=False), default=None,
              help="Write a PNG of the two images, inlier matches and magnified residuals.")
@options.output
@options.fmt()
def pan(images, intrinsics_file, zoom, extrapolate, zoom_changed, focal_px, model, tilt_value, units, estimate_center,
        features, max_features, ratio, fast, matches_file, image_size, draw_file, output, fmt):
    """How far the camera turned between IMAGE1 and IMAGE2 [IMAGE3 ...].

    pan_deg > 0: the camera turned right; tilt_deg > 0: it turned up; roll_deg (--motion full) > 0:
    the image x axis turned towards the image y axis (clockwise seen from behind the camera). All
    relative to the first image, whose absolute tilt is --tilt. With --intrinsics MODEL holding
    selfcal.head_errors and --tilt, they are the head's readings (docs/pan.md). With neither --intrinsics nor
    --focal the focal length is estimated with the rotation (square pixels, principal point at the
    image centre). Exit 1 when the rotation model does not explain the matches (the camera moved).
    With --zoom-changed (or one --zoom value per image) every image has its own focal length: the
    `images:` list holds focal_px per image with its standard error.
    """
    from ..errors import PtzcalError
    from ..features import estimate_rotation
    from ..geometry.rotation_fit import IntrinsicsSizeError
    from ..io.text import source_name

    zooms = _zoom_values(zoom)
    if zoom_changed or (zooms is not None and len(zooms) > 1):
        return _zoom_pan(images, intrinsics_file, zooms, extrapolate, zoom_changed, focal_px, model, tilt_value,
                         units, estimate_center, features, max_features, ratio, fast, matches_file, image_size,
                         draw_file, output, fmt)
    zoom = zooms[0] if zooms else None

    if intrinsics_file and focal_px is not None:
        raise click.UsageError("give --intrinsics or --focal, not both")
    if matches_file is None and len(images) < 2:
        raise click.UsageError(f"need at least two images (or --matches FILE), got {len(images)}")
    if matches_file is not None and len(images) > 2:
        raise click.UsageError("--matches describes one pair: give at most two images with it")
    if draw_file and (len(images) < 2 and matches_file is None or not images):
        raise click.UsageError("--draw needs the two images")
    intr, (tilt_deg, tilt_se), head = _camera(intrinsics_file, zoom, extrapolate, units, tilt_value)
    if head and estimate_center:  # the full motion is fitted: refuse what the asked one cannot estimate
        from ..geometry.rotation_fit import check_center_estimable

        check_center_estimable(2 if matches_file else len(images), model)
    pts1 = pts2 = None
    if matches_file:
        from ..io.images import read_matches

        pts1, pts2 = read_matches(matches_file)
    source = matches_file or (images[0] if len(images) == 2 else None)
    try:
        fit = estimate_rotation(*images, pts1=pts1, pts2=pts2, intrinsics=intr, focal_px=focal_px,
                                motion="full" if head else model, tilt1=np.radians(tilt_deg),
                                estimate_center=estimate_center, features=features, fast=fast,
                                max_features=max_features, ratio=ratio, image_size=image_size)
    except IntrinsicsSizeError as exc:
        raise exc.with_source(source_name(intrinsics_file)) from None
    except PtzcalError as exc:
        if exc.source is None and source is not None:
            exc.with_source(source)
        _add_zoom_hint(exc, images, pts1, pts2, image_size, intr, focal_px, features, ratio)
        raise
    fit = _on_head(fit, head, model, tilt_se)
    result = _with_head(fit.as_dict(), head)
    if draw_file:
        _draw(fit, images, draw_file)
    options.emit(result, output, fmt)


def _head_errors(model, tilt_given: bool, tilt_se_deg: float = 0.0):
    """The model's head errors, their standard errors and a list for the held readings' report
    (:func:`ptzcal.geometry.head.fit_in_head_readings`) when --tilt gives the first image's tilt reading, else None
    (with a warning when they matter). For the ideal head a device tilt's standard error (``tilt_se_deg``, from
    the tilt mapping) is not carried into the angles' (only the head's readings are fitted with it): warned."""
    head = model.head_errors_to_apply(tilt_given, "pan without --tilt",
                                      "--tilt, the head's tilt reading at the first image,")
    head = None if head is None else (*head, [])                     # and the held readings' report
    if head is None and tilt_se_deg > 0:
        import warnings

        from ..errors import PtzcalWarning

        warnings.warn(f"{model.source or 'the model'}: the tilt mapping's standard error ({tilt_se_deg:.2g} deg at "
                      "--tilt, ptz.tilt.standard_errors) is not in the angles' standard errors: they take the first "
                      "image's tilt as exact", PtzcalWarning, stacklevel=3)
    return head


def _on_head(fit, head, motion, tilt_se_deg: float = 0.0):
    """The fit (of the full motion when ``head``) in the head's readings for ``motion``
    (:func:`ptzcal.geometry.head.fit_in_head_readings`, with the first tilt's standard error ``tilt_se_deg``), or
    as it is without head errors to apply."""
    if head is None:
        return fit
    from ..geometry.head import fit_in_head_readings

    return fit_in_head_readings(fit, *head[:2], motion=motion, tilt1_se=float(np.radians(tilt_se_deg)),
                                held_report=head[2])


def _with_head(result: dict, head) -> dict:
    """The result with ``head_errors_applied`` (degrees) when its angles are the head's readings, and
    ``held_readings`` (what the held-reading check can and cannot see, docs/pan.md) when the motion held some."""
    if head is None:
        return result
    held = {"held_readings": head[2]} if head[2] else {}
    return {**result, "head_errors_applied": options.head_errors_deg(head[0]), **held}


def _first_tilt(tilt_value, units, model, intrinsics_file) -> tuple[float, float]:
    """The first image's tilt in degrees and its standard error: ``--tilt`` in degrees (exact), or in device units
    through the model file's ptz.tilt mapping (:meth:`ptzcal.model.UnitMapping.deg_from_device`, its standard
    errors); 0 deg (level) without ``--tilt``, whatever ``--units`` (which then has nothing to convert: refused).
    The one home of that rule for both pan paths."""
    if units == "device" and not intrinsics_file:
        raise click.UsageError("--units device needs --intrinsics MODEL (a PTZ model file with a ptz.tilt mapping)")
    if units == "device" and tilt_value is None:
        raise click.UsageError("--units device gives the units of --tilt: give --tilt (without it the first image "
                               "is level, 0 deg)")
    if tilt_value is None:
        return 0.0, 0.0
    if units == "deg":
        return float(tilt_value), 0.0
    from ..errors import InputError
    from ..io.text import source_name

    src, tilt_units = source_name(intrinsics_file), model.tilt_units
    if tilt_units is None:
        raise InputError("--units device needs the tilt unit mapping (ptz.tilt) of a PTZ model file", source=src)
    if not tilt_units.in_range(tilt_value):
        lo, hi = tilt_units.range
        raise InputError(f"--tilt: device tilt {tilt_value:g} is outside the head's device range {lo:g}..{hi:g}",
                         source=src, key="ptz.tilt.range")
    return float(tilt_units.deg_from_device(tilt_value)), float(tilt_units.deg_se_from_device(tilt_value))


def _camera(intrinsics_file, zoom, extrapolate, units, tilt_value):
    """The known intrinsics (or None), the first image's tilt and its standard error in degrees (:func:`_first_tilt`)
    and the head errors to apply (:func:`_head_errors`)."""
    if not intrinsics_file:
        return None, _first_tilt(tilt_value, units, None, None), None
    from ..io.camera_files import load_model

    model = load_model(intrinsics_file)
    tilt = _first_tilt(tilt_value, units, model, intrinsics_file)
    head = _head_errors(model, tilt_value is not None, tilt[1])
    return model.intrinsics_at(zoom, extrapolate=extrapolate), tilt, head


def _draw(fit, images, draw_file):
    from ..drawing import draw_matches
    from ..features import residual_vectors
    from ..io.atomic import write_png
    from ..io.images import read_image

    p1, p2, res = residual_vectors(fit, 0)
    # residual = prediction - measurement, drawn from the measured point in image 2
    d = fit.as_dict()
    ang = d if len(fit.images) == 2 else d["images"][0]   # image 2's angles: top level for a pair, else its row
    title = f"pan {ang['pan_deg']:+.4f} deg, tilt {ang['tilt_deg']:+.4f} deg"
    title += f", roll {ang['roll_deg']:+.4f} deg" if "roll_deg" in ang else ""
    title += f", f {d['focal_px']:.1f} px{' (estimated)' if d['focal_estimated'] else ''}"
    title += f", {d['inliers']} of {d['matches']} matches inliers, RMS {d['rms_px']:.2f} px"
    if len(images) > 2:
        title += f" (images 1-2 of {len(images)})"
    picture = draw_matches(read_image(images[0], gray=False), read_image(images[1], gray=False), p1, p2, res,
                           title=title)
    write_png(draw_file, picture)


def _zoom_values(zoom):
    """``--zoom Z[,Z2,...]`` as a tuple of floats (None when absent); a usage error for anything else."""
    if zoom is None:
        return None
    try:
        vals = tuple(float(v) for v in str(zoom).split(","))
    except ValueError:
        raise click.BadParameter(f"expected a zoom value or comma-separated values, got {zoom!r}",
                                 param_hint="--zoom") from None
    if not all(np.isfinite(vals)):
        raise click.BadParameter(f"zoom values must be finite, got {zoom!r}", param_hint="--zoom")
    return vals


def _zoom_pan(images, intrinsics_file, zooms, extrapolate, zoom_changed, focal_px, model, tilt_value, units,
              estimate_center, features, max_features, ratio, fast, matches_file, image_size, draw_file, output, fmt):
    """``pan --zoom-changed`` / ``pan --zoom Z1,Z2,...``: a focal length per image (ptzcal.zoom_pan)."""
    from ..zoom_pan import estimate_zoom_rotation

    # lk (the default): SIFT for each pair's homography, then Lucas-Kanade on the warped pair (ptzcal.zoom_pan)
    n = 2 if matches_file else len(images)
    if focal_px is not None:
        raise click.UsageError("--focal gives one focal length for every image: it contradicts --zoom-changed and "
                               "one --zoom value per image")
    if estimate_center:
        raise click.UsageError("--estimate-center is not available with a focal length per image (the principal "
                               "points come from the image centre, --intrinsics or the model's zoom table)")
    if draw_file:
        raise click.UsageError("--draw is not available with a focal length per image")
    if matches_file is None and n < 2:
        raise click.UsageError(f"need at least two images (or --matches FILE), got {n}")
    if zooms is not None and (intrinsics_file is None or len(zooms) != n):
        raise click.UsageError(f"--zoom with a focal length per image needs --intrinsics MODEL and one zoom value per "
                               f"image ({n}), got {len(zooms)}" if intrinsics_file else
                               "--zoom needs --intrinsics MODEL (a model file with a zoom table)")
    cam = ptz = head = loaded = None
    if intrinsics_file:
        from ..io.camera_files import load_model

        loaded = load_model(intrinsics_file)
    tilt_deg, tilt_se = _first_tilt(tilt_value, units, loaded, intrinsics_file)
    if intrinsics_file:
        head = _head_errors(loaded, tilt_value is not None, tilt_se)
        if zooms is not None:
            ptz = loaded
        else:
            cam = loaded.intrinsics_at(None, extrapolate=extrapolate)
    pts1 = pts2 = None
    if matches_file:
        from ..io.images import read_matches

        pts1, pts2 = read_matches(matches_file)
        if image_size is None and not intrinsics_file:
            raise click.UsageError("--matches without images needs --image-size WxH (or --intrinsics)")
        if image_size is None:
            image_size = (ptz or loaded).image_width, (ptz or loaded).image_height
    source = matches_file or (images[0] if len(images) == 2 else None)
    try:
        fit = estimate_zoom_rotation(*([] if matches_file else images), pts1=pts1, pts2=pts2, intrinsics=cam,
                                     model=ptz, zooms=zooms, zoom_changed=zoom_changed,
                                     motion="full" if head else model,
                                     tilt1=np.radians(tilt_deg), features=features, fast=fast,
                                     max_features=max_features, ratio=ratio, image_size=image_size,
                                     extrapolate=extrapolate)
    except Exception as exc:
        from ..errors import PtzcalError

        if isinstance(exc, PtzcalError) and exc.source is None and source is not None:
            exc.with_source(source)
        raise
    options.emit(_with_head(_on_head(fit, head, model, tilt_se).as_dict(), head), output, fmt)


def _add_zoom_hint(exc, images, pts1, pts2, image_size, intr, focal_px, features, ratio) -> None:
    """A single-focal pair that the rotation model refused, but that fits with a focal length per image: say so
    in the refusal (the focal length was free: with --focal or --intrinsics the user fixed it)."""
    from ..errors import EstimationError

    if not isinstance(exc, EstimationError) or "rotation model leaves" not in exc.reason or intr is not None \
            or focal_px is not None:
        return
    from ..zoom_pan import _load, match_all, zoom_hint

    if pts1 is None:
        if len(images) != 2:
            return
        grays, names = _load(images)
        det = features if features in ("sift", "orb", "akaze") else "sift"  # lk assumes one focal length
        _, _, pts1, pts2 = match_all(grays, names, det, ratio=ratio)[0]
        image_size = (grays[0].shape[1], grays[0].shape[0])
    if image_size is None:
        return
    hint = zoom_hint(pts1, pts2, image_size)
    if hint:
        exc.reason = f"{exc.reason}; {hint}"
        exc.args = (str(exc),)
