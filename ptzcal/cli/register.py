"""``ptzcal register``: the camera's mount (position and orientation in the world) from surveyed points.

Thin layer over :func:`ptzcal.world.register` / :func:`~ptzcal.world.register_from_camera_matrix`; docs/world.md.
"""

from __future__ import annotations

import click
import numpy as np

from ..errors import PtzcalError
from . import options
from .options import FINITE, FiniteFloat


@click.command()
@click.argument("observations", type=click.Path(dir_okay=False, allow_dash=True), required=False)
@options.intrinsics
@click.option("--units", type=click.Choice(["deg", "device"]), default="deg", show_default=True,
              help="Units of the pan and tilt columns (and of --pan/--tilt): degrees, or the head's device units "
                   "through the model file's ptz.pan / ptz.tilt mappings.")
@options.zoom
@options.extrapolate
@click.option("--camera-matrix", "camera_matrix", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Instead of OBSERVATIONS: a 3x4 camera matrix (e.g. ptzcal estimate output) taken at --pan/--tilt.")
@click.option("--pan", "pan_value", type=FINITE, default=None, help="Head pan of --camera-matrix.")
@click.option("--tilt", "tilt_value", type=FINITE, default=None, help="Head tilt of --camera-matrix.")
@click.option("--threshold", "threshold_px", type=FiniteFloat(minimum=0.0), default=3.0, show_default=True,
              help="Inlier threshold in pixels: observations farther off are mis-clicks (RANSAC, then re-classified).")
@click.option("--sigma", "sigma_px", type=FiniteFloat(minimum=0.0), default=None,
              help="Pixel noise in pixels for the standard errors (default: estimated from the inliers' residuals).")
@click.option("--origin", nargs=3, type=FINITE, default=None, metavar="LAT LON HEIGHT",
              help="Geographic origin of the world frame (WGS 84 degrees, metres): the world is east-north-up there "
                   "(footprint GeoJSON in longitude/latitude).")
@click.option("--residuals", "residuals_file", type=click.Path(dir_okay=False), default=None,
              help="Write every observation's residual (CSV: row, du_px, dv_px, norm_px, inlier).")
@options.seed
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              callback=options.check_output, help="The camera/model file with its mount (ptzcal YAML).")
@click.option("--report", "report_file", type=click.Path(dir_okay=False), default=None,
              help="Write the summary there instead of standard output.")
@options.fmt()
def register(observations, intrinsics_file, units, zoom, extrapolate, camera_matrix, pan_value, tilt_value,
             threshold_px, sigma_px, origin, residuals_file, seed, output, report_file, fmt):
    """The mount of the camera in --intrinsics from OBSERVATIONS: rows 'pan tilt u v X Y Z [zoom]'.

    Each row is a surveyed world point X Y Z (metres; x east, y north, z up) seen at pixel u v with the head at
    pan, tilt (degrees, or --units device); an 8th column gives the zoom (the model's zoom table). Writes -o OUT:
    the camera file plus 'mount: {position, orientation, standard_errors, covariance, rms_px}', which locate,
    footprint, follow and center --world read. The summary (standard output) has the mount, its standard
    errors, the RMS and the outlier rows.

    \b
    Example:
      ptzcal register obs.txt --intrinsics camera.yaml -o mounted.yaml
      ptzcal register --camera-matrix est.yaml --pan 10 --tilt -5 --intrinsics camera.yaml -o mounted.yaml
    """
    from ..io.camera_files import dumps_ptzcal, load_model
    from ..io.output import emit, emit_text
    from ..io.text import source_name
    from ..world import register as run

    if intrinsics_file is None:
        raise click.UsageError("--intrinsics FILE is required")
    if (observations is None) == (camera_matrix is None):
        raise click.UsageError("give OBSERVATIONS or --camera-matrix (one of them)")
    if output == "-" and report_file in (None, "-"):
        raise click.UsageError("-o - writes the mounted camera file to standard output: give --report FILE for the "
                               "summary")
    model = load_model(intrinsics_file)
    if camera_matrix is not None:
        reg = _from_matrix(camera_matrix, model, units, pan_value, tilt_value, origin)
    else:
        if pan_value is not None or tilt_value is not None:
            raise click.UsageError("--pan/--tilt go with --camera-matrix (OBSERVATIONS carry their own poses)")
        reg = run(observations, model, units=units, zoom=zoom, threshold_px=threshold_px, sigma_px=sigma_px,
                  origin=origin, seed=seed, source=source_name(observations))
    if residuals_file is not None and reg.fit is not None:
        _write_residuals(residuals_file, reg.fit)
    report = reg.report()
    report["output"] = str(output)
    emit_text(dumps_ptzcal(reg.model), output)
    emit(report, report_file, fmt)


def _from_matrix(camera_matrix, model, units, pan_value, tilt_value, origin):
    from ..io.matrices import read_camera_matrix
    from ..world import register_from_camera_matrix

    if pan_value is None or tilt_value is None:
        raise click.UsageError("--camera-matrix needs the head pose it was taken at: --pan P --tilt T")
    if units == "device":
        pan_deg, tilt_deg = _device_pose(model, pan_value, tilt_value)
    else:
        pan_deg, tilt_deg = pan_value, tilt_value
    cam = read_camera_matrix(camera_matrix)
    try:
        return register_from_camera_matrix(cam.matrix, model, np.radians(pan_deg), np.radians(tilt_deg),
                                           points=cam.points, origin=origin, source=cam.source)
    except PtzcalError as exc:
        raise exc.with_source(cam.source) from None


def _device_pose(model, pan_value, tilt_value):
    from ..errors import InputError

    if model.pan_units is None or model.tilt_units is None:
        raise InputError("--units device needs the pan and tilt unit mappings (ptz.pan, ptz.tilt) of a PTZ model "
                         "file", source=model.source)
    return float(model.pan_units.deg_from_device(pan_value)), float(model.tilt_units.deg_from_device(tilt_value))


def _write_residuals(path, fit) -> None:
    import io

    from ..io.atomic import write_text

    r = fit.residuals_px
    table = np.column_stack([np.arange(1, len(r) + 1), r, np.hypot(r[:, 0], r[:, 1]), fit.inliers.astype(int)])
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", fmt=["%d", "%.6f", "%.6f", "%.6f", "%d"], comments="",
               header="row,du_px,dv_px,norm_px,inlier")
    write_text(path, buf.getvalue())
