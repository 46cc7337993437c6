"""``ptzcal predict``: where pixels appear after a pan/tilt move (the pure-rotation homography).

Thin layer: parse, :func:`ptzcal.aiming.predict_view`, write; usage in docs/aiming.md. Distortion in the camera
file is honoured (pixels undistorted before the rotation, predictions distorted after).
"""

from __future__ import annotations

import warnings

import click

from ..errors import PtzcalWarning
from . import options
from .center import CONTEXT, camera_options, emit_rows, load_head, read_pixels
from .options import FINITE


@click.command(context_settings=CONTEXT)
@camera_options
@click.option("--from", "from_pose", nargs=2, type=FINITE, required=True, metavar="PAN TILT",
              help="Pose the pixels were seen from (degrees, or device units with --units device).")
@click.option("--to", "to_pose", nargs=2, type=FINITE, required=True, metavar="PAN TILT",
              help="Pose after the move (degrees, or device units with --units device).")
@options.output
@options.fmt(("yaml", "json", "csv"))
def predict(u, v, pixels_file, intrinsics_file, zoom, extrapolate, units, from_pose, to_pose, output, fmt):
    """Where pixel U V (seen at --from PAN TILT) appears after moving to --to PAN TILT.

    x2 ~ K R12 K^-1 x1 with R12 = B(to)^T B(from), B(pan, tilt) = Ry(pan) Rx(tilt). Output: u_from,
    v_from, u_to, v_to (null when the point is behind the camera), in_front, in_view (inside the
    image, -0.5 <= u <= width - 0.5 and the same for v; null when the camera file has no image size).
    """
    from ..aiming import predict_view

    px, single, source = read_pixels(u, v, pixels_file)
    head = load_head(intrinsics_file, zoom, extrapolate, units)
    r = predict_view(head, px, from_pose, to_pose, units=units, names=(("--from", "--from"), ("--to", "--to")),
                     pixels_source=source)
    if r.result.in_view is None:
        warnings.warn(f"{head.source}: no image size (image_width, image_height), so in_view is null",
                      PtzcalWarning, stacklevel=1)
    emit_rows(r.columns(), single, output, fmt)
