"""``ptzcal locate``: where a pixel is on the ground (world coordinates, range, 1-sigma ellipse).

Thin layer over :func:`ptzcal.world.locate`; docs/world.md.
"""

from __future__ import annotations

import click
import numpy as np

from ..errors import PtzcalError
from . import options
from .center import CONTEXT, read_pixels
from .options import FINITE, FiniteFloat


def pose_options(f):
    """``--pan``, ``--tilt`` (required), ``--units``, ``--zoom``, ``--extrapolate``, ``--ground-z`` of the world
    commands."""
    f = click.option("--ground-z", "ground_z", type=FINITE, default=0.0, show_default=True,
                     help="Height of the ground plane z = H in world metres.")(f)
    f = options.extrapolate(f)
    f = options.zoom(f)
    f = click.option("--units", type=click.Choice(["deg", "device"]), default="deg", show_default=True,
                     help="Units of --pan/--tilt: degrees or the head's device units (ptz.pan / ptz.tilt).")(f)
    f = click.option("--tilt", "tilt_value", type=FINITE, required=True, help="Head tilt (degrees or device).")(f)
    f = click.option("--pan", "pan_value", type=FINITE, required=True, help="Head pan (degrees or device).")(f)
    return options.intrinsics(f)


def mounted_pose(intrinsics_file, pan_value, tilt_value, units):
    """(model with a mount, pan, tilt radians) from the options."""
    from ..errors import InputError
    from ..io.camera_files import load_model
    from ..world import mounted

    if intrinsics_file is None:
        raise click.UsageError("--intrinsics FILE (a camera file with a mount, from ptzcal register) is required")
    model = mounted(load_model(intrinsics_file))
    if units == "device":
        if model.pan_units is None or model.tilt_units is None:
            raise InputError("--units device needs the pan and tilt unit mappings (ptz.pan, ptz.tilt)",
                             source=model.source)
        pan_deg, tilt_deg = model.pan_units.deg_from_device(pan_value), model.tilt_units.deg_from_device(tilt_value)
    else:
        pan_deg, tilt_deg = pan_value, tilt_value
    return model, float(np.radians(pan_deg)), float(np.radians(tilt_deg))


@click.command(context_settings=CONTEXT)
@click.argument("u", type=float, required=False)
@click.argument("v", type=float, required=False)
@click.option("--pixels", "pixels_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Table of pixels, rows 'u v' ('-' reads standard input); one output row each.")
@pose_options
@click.option("--pixel-sigma", "pixel_sigma", type=FiniteFloat(minimum=0.0), default=1.0, show_default=True,
              help="Pixel noise (1 sigma, pixels) of the clicked pixel, for the uncertainty ellipse.")
@options.output
@options.fmt(("yaml", "json", "csv"))
def locate(u, v, pixels_file, intrinsics_file, pan_value, tilt_value, units, zoom, extrapolate, ground_z,
           pixel_sigma, output, fmt):
    """Where pixel U V, seen at --pan/--tilt, meets the ground plane z = --ground-z.

    Output: world [x, y, z] (metres), range_m (from the camera centre), ground_range_m (from its foot) and
    the 1-sigma uncertainty ellipse (semi_major_m, semi_minor_m, major_azimuth_deg: compass bearing of the
    major axis) from --pixel-sigma and the mount's covariance; with --pixels one row per pixel (world_x_m,
    world_y_m, world_z_m, ...). A pixel whose ray does not reach the ground
    (at or above the horizon) is refused with the ray's elevation.

    \b
    Example:
      ptzcal locate 960 700 --intrinsics mounted.yaml --pan 30 --tilt -20
    """
    from ..world import locate as run
    from .center import emit_rows

    px, single, source = read_pixels(u, v, pixels_file)
    model, pan, tilt = mounted_pose(intrinsics_file, pan_value, tilt_value, units)
    try:
        r = run(model, px, pan, tilt, zoom=zoom, ground_z=ground_z, pixel_sigma_px=pixel_sigma, extrapolate=extrapolate)
    except PtzcalError as exc:
        raise exc.with_source(source) if not single else exc from None
    cols = {"u": px[:, 0], "v": px[:, 1], "world_x_m": r.world[:, 0], "world_y_m": r.world[:, 1],
            "world_z_m": r.world[:, 2], "range_m": r.range_m, "ground_range_m": r.ground_range_m,
            "semi_major_m": r.semi_major_m, "semi_minor_m": r.semi_minor_m, "major_azimuth_deg": r.major_azimuth_deg}
    extra = {"pixel_sigma_px": pixel_sigma, "mount_covariance": model.mount.covariance is not None}
    if single and fmt != "csv":
        options.emit({"pixel": px[0].tolist(), "world": r.world[0].tolist(), "range_m": float(r.range_m[0]),
                      "ground_range_m": float(r.ground_range_m[0]),
                      "uncertainty": {"semi_major_m": float(r.semi_major_m[0]),
                                      "semi_minor_m": float(r.semi_minor_m[0]),
                                      "major_azimuth_deg": float(r.major_azimuth_deg[0]), **extra}}, output, fmt)
        return
    emit_rows(cols, single, output, fmt, extra)
