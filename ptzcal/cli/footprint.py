"""``ptzcal footprint``: the ground the image covers, as GeoJSON, and a top-view PNG.

Thin layer over :func:`ptzcal.world.footprint_of` / :func:`~ptzcal.world.footprint_geojson`; docs/world.md.
"""

from __future__ import annotations

import click
import numpy as np

from ..errors import PtzcalError
from . import options
from .locate import mounted_pose, pose_options
from .options import FiniteFloat


@click.command()
@pose_options
@click.option("--max-range", "max_range", type=FiniteFloat(minimum=0.0), default=1000.0, show_default=True,
              help="Clip the footprint at this ground distance from the camera's foot (metres): rays near or above "
                   "the horizon end there.")
@click.option("--samples", type=click.IntRange(4, 100000), default=64, show_default=True,
              help="Pixels sampled along each image edge (a distorted border is curved).")
@click.option("--targets", "targets_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="World points to mark in or out of view (rows 'X Y [Z]', metres; Z defaults to --ground-z).")
@click.option("--world-frame", is_flag=True,
              help="Write world metres even when the mount has a geographic origin (default: longitude/latitude).")
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None,
              help="Write a top-view PNG: the footprint, the camera and the targets (green in view, hollow when "
                   "beyond --max-range; red out of view).")
@options.output
@options.fmt(("json", "yaml"), default="json")
def footprint(intrinsics_file, pan_value, tilt_value, units, zoom, extrapolate, ground_z, max_range, samples,
              targets_file, world_frame, plot_file, output, fmt):
    """The polygon of the ground plane z = --ground-z that the image covers at --pan/--tilt, as GeoJSON.

    The image border is sampled densely and taken to the ground; where it passes beyond --max-range or above
    the horizon the polygon follows the circle of that radius. Coordinates are longitude/latitude when the
    mount has a geographic origin (register --origin; needs pyproj: pip install 'ptzcal[geo]'), else world
    metres (x east, y north). The polygon's properties hold the area, whether it was clipped and the pose.

    \b
    Example:
      ptzcal footprint --intrinsics mounted.yaml --pan 30 --tilt -20 --plot footprint.png -o footprint.geojson
    """
    from ..world import footprint_geojson, footprint_of

    model, pan, tilt = mounted_pose(intrinsics_file, pan_value, tilt_value, units)
    targets = _read_targets(targets_file, ground_z)
    fp = footprint_of(model, pan, tilt, zoom=zoom, ground_z=ground_z, max_range=max_range, samples_per_edge=samples,
                      extrapolate=extrapolate)
    try:
        gj = footprint_geojson(fp, model, pan, tilt, zoom=zoom, targets=targets, world_frame=world_frame)
    except PtzcalError as exc:
        raise exc.with_source(targets_file) if targets_file else exc from None
    if plot_file is not None:
        _plot(plot_file, fp, model, pan, tilt, zoom, targets, pan_value, tilt_value)
    options.emit(gj, output, fmt)


def _read_targets(path, ground_z):
    if path is None:
        return None
    from ..io.text import read_table, source_name

    t = read_table(path, (2, 3), finite=True)
    if len(t) == 0:
        raise click.BadParameter(f"{source_name(path)} holds no targets", param_hint="--targets")
    return t if t.shape[1] == 3 else np.column_stack([t, np.full(len(t), ground_z)])


def _plot(path, fp, model, pan, tilt, zoom, targets, pan_value, tilt_value):
    from ..drawing import plot_footprint_png
    from ..world import targets_in_view

    seen = None if targets is None else targets_in_view(model, targets, pan, tilt, zoom=zoom)[0]
    title = f"{model.camera_name}: pan {pan_value:g}, tilt {tilt_value:g}, area {fp.area_m2:.4g} m^2" + \
        (" (clipped)" if fp.clipped else "")
    plot_footprint_png(path, fp.vertices, model.mount.position, targets, seen, title=title, max_range=fp.max_range_m)
