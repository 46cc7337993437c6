"""``ptzcal synth pair``: render view 2 of a real photograph after a known pan and tilt, plus a truth file."""

from __future__ import annotations

import os

import click
import numpy as np

from . import options


@click.command()
@click.argument("image", type=click.Path(dir_okay=False))
@click.option("--pan", "pan_deg", type=float, required=True, help="Pan change in degrees (positive: turn right).")
@click.option("--tilt", "tilt_deg", type=float, default=0.0, show_default=True,
              help="Tilt change in degrees (positive: turn up).")
@click.option("--focal", "focal_px", type=float, required=True, help="Focal length of view 1 in pixels.")
@click.option("--first-tilt", "first_tilt_deg", type=float, default=0.0, show_default=True,
              help="Absolute tilt of view 1 in degrees.")
@options.image_size("Centre-crop and resize the photograph to WxH first (view 1 is then written too).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="View 2 (PNG).")
@click.option("--first", "first_out", type=click.Path(dir_okay=False), default=None,
              help="Where to write view 1 (default with --image-size: OUT with suffix _view1.png).")
@click.option("--truth", "truth_out", type=click.Path(dir_okay=False), default=None,
              help="Truth file (YAML; default: OUT with suffix .truth.yaml).")
def pair(image, pan_deg, tilt_deg, focal_px, first_tilt_deg, image_size, output, first_out, truth_out):
    """Render the second view of IMAGE for a camera turned by --pan/--tilt (exact K R12 K^-1).

    View 1 is IMAGE itself (or its --image-size crop), with square pixels and the principal point at the
    image centre. Pixels with no source are black. The truth file holds pan_deg, tilt_deg,
    first_tilt_deg, focal_px, the intrinsics, R12 and the homography.
    """
    from ..io.atomic import write_png
    from ..io.images import read_image
    from ..synth.pair import crop_resize, render_pair

    img = read_image(image, gray=False)
    stem = os.path.splitext(output)[0]
    if image_size is not None:
        img = crop_resize(img, image_size[0], image_size[1])
        first_out = first_out or f"{stem}_view1.png"
    view2, truth = render_pair(img, np.radians(pan_deg), np.radians(tilt_deg), focal_px, np.radians(first_tilt_deg))
    truth["view1"] = first_out or image
    truth["view2"] = output
    if first_out:
        write_png(first_out, img)
    write_png(output, view2)
    options.emit(truth, truth_out or f"{stem}.truth.yaml", "yaml")
