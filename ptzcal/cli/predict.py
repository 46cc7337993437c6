"""``ptzcal predict``: where pixels appear after a pan/tilt move (the pure-rotation homography).

Thin layer over :func:`ptzcal.geometry.aim.predict`; usage in docs/aiming.md.
"""

from __future__ import annotations

import warnings

import click
import numpy as np

from ..errors import PtzcalError, PtzcalWarning
from . import options
from .center import CONTEXT, Head, camera_options, emit_rows, read_pixels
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
    from ..geometry.aim import predict as predict_pixels

    px, single, source = read_pixels(u, v, pixels_file)
    head = Head(intrinsics_file, zoom, extrapolate, units)
    p1, p2 = (np.radians(head.deg_from_units(*pose, options=(name, name)))
              for pose, name in ((from_pose, "--from"), (to_pose, "--to")))
    try:
        r = predict_pixels(head.cam, px, tuple(p1), tuple(p2))
    except PtzcalError as exc:
        raise exc.with_source(source) from None
    if r.in_view is None:
        warnings.warn(f"{head.source}: no image size (image_width, image_height), so in_view is null",
                      PtzcalWarning, stacklevel=1)
    in_view = r.in_view if r.in_view is not None else np.full(len(px), None, dtype=object)
    cols = {"u_from": px[:, 0], "v_from": px[:, 1], "u_to": r.pixels[:, 0], "v_to": r.pixels[:, 1],
            "in_front": r.in_front, "in_view": in_view}
    emit_rows(cols, single, output, fmt)
