"""``ptzcal center``: the pan/tilt that brings a pixel to the image centre (the principal point).

Thin layer: parse, :func:`ptzcal.aiming.center`, write; usage in docs/aiming.md. The helpers here (``U V`` or
``--pixels``, the camera file with ``--zoom`` / ``--units``, one output row per pixel) are shared with
``ptzcal predict``.
"""

from __future__ import annotations

import warnings

import click
import numpy as np

from ..errors import InputError, PtzcalError, PtzcalWarning
from ..io.atomic import commit_staged
from ..io.text import source_name
from . import options
from .options import FINITE, FiniteFloat

#: negative pixel coordinates (``ptzcal center -20 35``) are values, not options
CONTEXT = {"ignore_unknown_options": True}


class AxisPair(click.ParamType):
    """``100`` (both axes) or ``100,60`` (pan, tilt): a positive number per axis."""

    name = "VALUE[,TILT]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = [p for p in str(value).replace(" ", "").split(",") if p]
        try:
            vals = tuple(float(p) for p in parts)
        except ValueError:
            vals = ()
        if len(vals) not in (1, 2) or not all(np.isfinite(vals)) or min(vals) <= 0:
            self.fail(f"expected one positive number or two as PAN,TILT, got {value!r}", param, ctx)
        return vals * 2 if len(vals) == 1 else vals


def ordered_range(ctx, param, value):
    """Callback of ``--tilt-range MIN MAX`` / ``--pan-range``: MIN <= MAX, as given (degrees)."""
    if value is not None and value[0] > value[1]:
        raise click.BadParameter(f"expected MIN <= MAX, got {value[0]:g} {value[1]:g}", ctx, param)
    return value


def camera_options(f):
    """``U V``, ``--pixels``, ``--intrinsics``, ``--zoom``, ``--extrapolate``, ``--units``."""
    f = click.option("--units", type=click.Choice(["deg", "device"]), default="deg", show_default=True,
                     help="Units of the pose options and extra *_device outputs: degrees, or the camera's own "
                          "units from the model file's ptz.pan / ptz.tilt mappings.")(f)
    f = options.extrapolate(f)
    f = options.zoom(f)
    f = options.intrinsics(f)
    f = click.option("--pixels", "pixels_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
                     help="Table of pixels, rows 'u v' ('-' reads standard input); one output row each.")(f)
    f = click.argument("v", type=float, required=False)(f)
    return click.argument("u", type=float, required=False)(f)


def read_pixels(u, v, pixels_file) -> tuple[np.ndarray, bool, str]:
    """(pixels (N, 2), single, source) from ``U V`` or ``--pixels``; exactly one of the two."""
    from ..geometry.validate import as_points
    from ..io.text import read_table

    if pixels_file is not None:
        if u is not None:
            raise click.UsageError("give either U V or --pixels, not both")
        source = source_name(pixels_file)
        try:
            return as_points(read_table(pixels_file, 2), 2, "pixels"), False, source
        except PtzcalError as exc:
            raise exc.with_source(source) from None
    if u is None or v is None:
        raise click.UsageError("give the pixel as U V, or a table with --pixels FILE")
    try:
        return as_points([[u, v]], 2, "pixels"), True, "U V"
    except PtzcalError as exc:
        raise exc.with_source("U V") from None


def load_head(intrinsics_file, zoom=None, extrapolate=False, units="deg"):
    """The camera file at ``--zoom`` as a :class:`ptzcal.model.Head`; ``--units device`` needs its unit mappings."""
    from ..io.camera_files import load_model

    if intrinsics_file is None:
        raise click.UsageError("--intrinsics FILE is required")
    head = load_model(intrinsics_file).head_at(zoom, extrapolate=extrapolate)
    if units == "device" and not head.has_device_units:
        raise InputError("--units device needs the pan and tilt unit mappings (ptz.pan, ptz.tilt) of a "
                         "PTZ model file", source=source_name(intrinsics_file))
    return head


def emit_rows(columns: dict, single: bool, output, fmt: str, extra: dict | None = None) -> None:
    """Emit named columns (arrays (N,)) as one mapping (single pixel) or a list of N rows; ``extra``
    (scalars) is added to every row."""
    from ..io.output import emit_text, iter_columns

    emit_text(iter_columns(columns, fmt, extra, single), output)  # written a chunk of rows at a time


@click.command(context_settings=CONTEXT)
@camera_options
@click.option("--pan", "pan_value", type=FINITE, default=0.0, show_default=True,
              help="Current pan (degrees, or device units with --units device).")
@click.option("--tilt", "tilt_value", type=FINITE, default=0.0, show_default=True,
              help="Current tilt (degrees, or device units with --units device).")
@click.option("--max-rate", type=AxisPair(), default=None,
              help="Rate limit in deg/s: one value for both axes or PAN,TILT (e.g. 100 or 100,60).")
@click.option("--max-accel", type=AxisPair(), default=None,
              help="Acceleration limit in deg/s^2 (b1, b2 of the head model): one value or PAN,TILT.")
@click.option("--tilt-range", nargs=2, type=FINITE, default=None, metavar="MIN MAX", callback=ordered_range,
              help="The head's tilt range (degrees; default: the model file's tilt range, if any). "
                   "Out-of-range targets are 'reachable: false' and exit 1.")
@click.option("--pan-range", nargs=2, type=FINITE, default=None, metavar="MIN MAX", callback=ordered_range,
              help="The head's pan travel (degrees, e.g. -170 170; default: the model file's, if any): "
                   "the move never crosses the gap outside it.")
@click.option("--clamp", is_flag=True, help="Return the nearest reachable pose for out-of-range targets.")
@click.option("--trajectory", "trajectory_file", type=click.Path(dir_okay=False), default=None,
              help="Write the move sampled every --dt s (CSV; needs --max-rate, --max-accel and one pixel).")
@click.option("--dt", type=FiniteFloat(minimum=0.0), default=0.02, show_default=True,
              help="Trajectory time step (seconds).")
@click.option("--world", "world_xyz", nargs=3, type=FINITE, default=None, metavar="X Y Z",
              help="Instead of U V: a world point (metres) to centre, through the camera file's mount (ptzcal "
                   "register); adds world_x/y/z_m and range_m.")
@click.option("--field-width", type=FiniteFloat(minimum=0.0), default=None, metavar="W",
              help="With --world: pick the zoom from the zoom table at which the image is W metres across at the "
                   "point (adds zoom, field_width_m).")
@options.output
@options.fmt(("yaml", "json", "csv"))
def center(u, v, pixels_file, intrinsics_file, zoom, extrapolate, units, pan_value, tilt_value, max_rate,
           max_accel, tilt_range, pan_range, clamp, trajectory_file, dt, world_xyz, field_width, output, fmt):
    """Pan/tilt that bring pixel U V (or the world point --world X Y Z) to the image centre, exact at any tilt.

    "Centre" is the principal point (ox, oy) of the intrinsics. Output (degrees): pan_deg, tilt_deg
    (the target pose), delta_pan_deg (wrapped to (-180, 180]: the shorter way round, unless the pan
    range forbids it), delta_tilt_deg; with --max-rate and --max-accel also slew_time_s, pan_time_s,
    tilt_time_s; with --units device also pan_device, tilt_device, delta_pan_device, delta_tilt_device.
    Positive pan turns right, positive tilt up (docs/conventions.md).
    """
    from ..aiming import center as run
    from ..aiming import travel_deg
    from ..io.trajectory import write_trajectory_csv

    if world_xyz is not None or field_width is not None:  # docs/world.md
        from .center_world import center_world

        return center_world(u, v, pixels_file, intrinsics_file, zoom, extrapolate, units, pan_value, tilt_value,
                            max_rate, max_accel, tilt_range, pan_range, clamp, trajectory_file, dt, world_xyz,
                            field_width, output, fmt)
    px, single, source = read_pixels(u, v, pixels_file)
    if (max_rate is None) != (max_accel is None):
        raise click.UsageError("--max-rate and --max-accel go together (the slew time needs both)")
    if trajectory_file is not None and (max_rate is None or not single):
        raise click.UsageError("--trajectory needs --max-rate, --max-accel and a single pixel U V")
    head = load_head(intrinsics_file, zoom, extrapolate, units)
    if clamp and travel_deg(head, pan_range, tilt_range) == (None, None):
        raise click.UsageError("--clamp needs --tilt-range or --pan-range (or a model file with ranges)")
    r = run(head, px, pan_value, tilt_value, units=units, tilt_range_deg=tilt_range, pan_range_deg=pan_range,
            clamp=clamp, max_rate_deg=max_rate, max_accel_deg=max_accel,
            trajectory_dt=dt if trajectory_file is not None else None, names=("--pan", "--tilt"),
            pixels_source=source)
    extra = None
    if r.trajectory is not None:
        write_trajectory_csv(trajectory_file, r.trajectory, r.track_px)
        extra = {"trajectory": str(trajectory_file), "trajectory_steps": len(r.trajectory.t) - 1}
    msg = r.unreachable_message(single)
    if msg is not None and clamp:  # before the output is written, so that its warnings list holds it too
        warnings.warn(f"{msg}: clamped to the nearest reachable pose", PtzcalWarning, stacklevel=1)
    emit_rows(r.columns(), single, output, fmt, extra)
    if msg is not None and not clamp:
        commit_staged()  # the table is complete (reachable: false rows): keep the output file, then exit 1
        raise InputError(f"{msg} (reachable: false; --clamp gives the nearest reachable pose)",
                         source=None if single else source)
