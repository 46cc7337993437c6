"""``ptzcal center --world X Y Z [--field-width W]``: ``center`` for a world point instead of a pixel.

The pose comes from the camera file's mount (:func:`ptzcal.world.center_on_world`, exact); the output has the
world point and its range instead of u, v, then ``center``'s columns. docs/world.md.
"""

from __future__ import annotations

import warnings

import click
import numpy as np

from ..errors import InputError, PtzcalError, PtzcalWarning
from ..io.atomic import commit_staged


def center_world(u, v, pixels_file, intrinsics_file, zoom, extrapolate, units, pan_value, tilt_value, max_rate,
                 max_accel, tilt_range, pan_range, clamp, trajectory_file, dt, world_xyz, field_width, output, fmt):
    from ..io.camera_files import load_model
    from ..io.trajectory import write_trajectory_csv
    from ..world import center_on_world
    from .center import emit_rows

    if world_xyz is None:
        raise click.UsageError("--field-width goes with --world (metres across the image at the world point)")
    if u is not None or pixels_file is not None:
        raise click.UsageError("give U V, --pixels or --world, not more than one")
    if field_width is not None and zoom is not None:
        raise click.UsageError("give --zoom or --field-width, not both")
    if (max_rate is None) != (max_accel is None):
        raise click.UsageError("--max-rate and --max-accel go together (the slew time needs both)")
    if trajectory_file is not None and max_rate is None:
        raise click.UsageError("--trajectory needs --max-rate and --max-accel")
    if intrinsics_file is None:
        raise click.UsageError("--intrinsics FILE (a camera file with a mount, from ptzcal register) is required")
    model = load_model(intrinsics_file)
    try:
        r = center_on_world(model, np.array([world_xyz], dtype=np.float64), pan_value, tilt_value, zoom=zoom,
                            extrapolate=extrapolate, units=units, tilt_range_deg=tilt_range, pan_range_deg=pan_range,
                            clamp=clamp, max_rate_deg=max_rate, max_accel_deg=max_accel,
                            trajectory_dt=dt if trajectory_file is not None else None, field_width_m=field_width,
                            names=("--pan", "--tilt"))
    except PtzcalError as exc:
        raise exc.with_source(model.source) if exc.key else exc from None
    extra = None
    if r.trajectory is not None:
        write_trajectory_csv(trajectory_file, r.trajectory, r.track_px)
        extra = {"trajectory": str(trajectory_file), "trajectory_steps": len(r.trajectory.t) - 1}
    msg = r.unreachable_message(True)
    if msg is not None and clamp:
        warnings.warn(f"{msg}: clamped to the nearest reachable pose", PtzcalWarning, stacklevel=1)
    emit_rows(r.columns(), True, output, fmt, extra)
    if msg is not None and not clamp:
        commit_staged()  # the row is complete (reachable: false): keep the output file, then exit 1
        raise InputError(f"{msg} (reachable: false; --clamp gives the nearest reachable pose)")
