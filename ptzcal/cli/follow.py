"""``ptzcal follow``: head commands that keep a moving ground target centred, under rate and acceleration limits.

Thin layer over :func:`ptzcal.world.follow_track`; docs/world.md.
"""

from __future__ import annotations

import click
import numpy as np

from ..errors import PtzcalError
from . import options
from .center import AxisPair, ordered_range
from .options import FINITE, FiniteFloat

COLUMNS = ("t_s,pan_deg,tilt_deg,pan_rate_deg_s,tilt_rate_deg_s,input_pan,input_tilt,target_x_m,target_y_m,"
           "target_z_m,u,v,du_dt_px_s,dv_dt_px_s,in_view,error_px")


@click.command()
@options.input_file("track")
@options.intrinsics
@click.option("--max-rate", type=AxisPair(), required=True, help="Rate limit in deg/s: one value or PAN,TILT.")
@click.option("--max-accel", type=AxisPair(), required=True, help="Acceleration limit in deg/s^2: one or PAN,TILT.")
@click.option("--dt", type=FiniteFloat(minimum=0.0), default=0.02, show_default=True, help="Time step (seconds).")
@click.option("--pan", "pan_value", type=FINITE, default=0.0, show_default=True, help="Start pan (degrees), at rest.")
@click.option("--tilt", "tilt_value", type=FINITE, default=0.0, show_default=True, help="Start tilt (degrees).")
@options.zoom
@options.extrapolate
@click.option("--ground-z", type=FINITE, default=0.0, show_default=True,
              help="Z of a track with rows 't X Y' (metres).")
@click.option("--tilt-range", nargs=2, type=FINITE, default=None, metavar="MIN MAX", callback=ordered_range,
              help="The head's tilt range (degrees; default: the model file's, if any).")
@click.option("--tolerance", "tolerance_px", type=FiniteFloat(minimum=0.0), default=1.0, show_default=True,
              help="'Centred' means within this many pixels of the principal point.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              callback=options.check_output, help="The CSV of head commands and the target's pixel over time.")
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None,
              help="Write a PNG: pan/tilt (commanded and centring), the pixel error and the rates over time.")
@click.option("--summary", "summary_file", type=click.Path(dir_okay=False), default=None,
              help="Write the summary there instead of standard output.")
@options.fmt()
def follow(track, intrinsics_file, max_rate, max_accel, dt, pan_value, tilt_value, zoom, extrapolate, ground_z,
           tilt_range, tolerance_px, output, plot_file, summary_file, fmt):
    """Follow the target moving along TRACK (rows 't X Y [Z]': seconds, world metres) with the mounted camera.

    The head is ptzcal's state-space model (rate and acceleration limits, |input| <= 1) and aims each step at
    the pose that centres the target (exact, through the mount). The CSV (-o) has, per step, the commanded pose,
    rates and inputs, the target's pixel u v, its pixel velocity (image Jacobian: target velocity and head
    rates), whether it is in view and its distance from the principal point. The summary says when the target
    is first centred and how well it stays there.

    \b
    Example:
      ptzcal follow car.txt --intrinsics mounted.yaml --max-rate 60 --max-accel 80 -o follow.csv --plot follow.png
    """
    from ..io.camera_files import load_model
    from ..io.output import emit, emit_text
    from ..io.text import read_table, source_name
    from ..world import follow_summary, follow_track

    if intrinsics_file is None:
        raise click.UsageError("--intrinsics FILE (a camera file with a mount, from ptzcal register) is required")
    if output == "-" and summary_file in (None, "-"):
        raise click.UsageError("-o - writes the CSV to standard output: give --summary FILE for the summary")
    model = load_model(intrinsics_file)
    tilt_range = tilt_range or (model.tilt_units.range_deg if model.tilt_units is not None else None)
    source = source_name(track)
    table = read_table(track, (3, 4), finite=True)
    try:
        r = follow_track(model, table, np.radians(max_rate), np.radians(max_accel), dt=dt,
                         start=(np.radians(pan_value), np.radians(tilt_value)), zoom=zoom, ground_z=ground_z,
                         tilt_range=None if tilt_range is None else np.radians(tilt_range), extrapolate=extrapolate)
    except PtzcalError as exc:
        raise exc.with_source(source) from None
    emit_text(_csv(r), output)
    if plot_file is not None:
        _plot(plot_file, r, tolerance_px)
    summary = follow_summary(r, tolerance_px)
    summary["output"] = str(output)
    emit(summary, summary_file, fmt)


def _csv(r) -> str:
    import io

    from ..geometry.rotations import wrap_deg

    table = np.column_stack([r.t, wrap_deg(np.degrees(r.pan)), np.degrees(r.tilt), np.degrees(r.pan_rate),
                             np.degrees(r.tilt_rate), r.inputs, r.target, r.pixels, r.pixel_velocity,
                             r.in_view.astype(int), np.where(np.isfinite(r.error_px), r.error_px, np.nan)])
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", fmt="%.10g", comments="", header=COLUMNS)
    return buf.getvalue().replace("nan", "")


def _plot(path, r, tolerance_px) -> None:
    from ..drawing import plot_series_png
    from ..geometry.rotations import wrap_deg

    blue, red, green, grey = (200, 90, 20), (40, 40, 220), (40, 160, 40), (150, 150, 150)
    err = np.where(r.in_view, r.error_px, np.nan)
    panels = [("pan and tilt (deg): commanded, centring pose",
               [("pan", wrap_deg(np.degrees(r.pan)), blue), ("pan to centre", np.degrees(r.desired_pan), grey),
                ("tilt", np.degrees(r.tilt), red), ("tilt to centre", np.degrees(r.desired_tilt), green)]),
              (f"distance from the principal point (px, log10; in view only; tolerance {tolerance_px:g} px)",
               [("log10 error px", np.log10(np.maximum(err, 1e-6)), blue),
                ("tolerance", np.full(len(r.t), np.log10(tolerance_px)), grey)]),
              ("rates (deg/s)", [("pan rate", np.degrees(r.pan_rate), blue), ("tilt rate", np.degrees(r.tilt_rate),
                                                                                 red)])]
    plot_series_png(path, r.t, panels)
