"""``ptzcal export``: write a camera file in another format (OpenCV, ROS, ptzcal YAML or JSON)."""

from __future__ import annotations

import click

from . import options

FORMATS = ("opencv", "ros", "ptzcal", "json")


@click.command(name="export")
@options.input_file("camera_file")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="ptzcal", show_default=True,
              help="opencv: FileStorage YAML; ros: camera_info YAML; ptzcal: model YAML; json: the model as JSON.")
@options.zoom
@options.extrapolate
@options.output
def export(camera_file, fmt, zoom, extrapolate, output):
    """Convert CAMERA_FILE (a ptzcal model, decompose/calibrate output, OpenCV or ROS YAML) to --format.

    OpenCV and ROS files hold one camera: for a model with a zoom table give --zoom Z (the
    intrinsics are interpolated at Z; outside the table only with --extrapolate). With --zoom, the
    ptzcal and json outputs also hold the camera at Z (no zoom table).

    \b
    Example:
      ptzcal export samples/ptz_model.yaml --format ros --zoom 0.5 -o camera_info.yaml
    """
    from ..io.camera_files import dumps_opencv, dumps_ptzcal, dumps_ros, load_model, provenance
    from ..io.output import emit_text

    model = load_model(camera_file)
    if fmt in ("opencv", "ros") and zoom is None and model.zoom_table:
        import warnings

        from ..errors import PtzcalWarning

        lo, hi = model.zoom_range
        warnings.warn(f"{model.source}: the {fmt} file holds one camera: the model's reference intrinsics are "
                      f"written, not its zoom table ({len(model.zoom_table)} steps, zoom {lo:g}..{hi:g}); give "
                      "--zoom Z for the camera at Z", PtzcalWarning, stacklevel=1)
    if fmt == "opencv":
        text = dumps_opencv(model, zoom, extrapolate)
    elif fmt == "ros":
        text = dumps_ros(model, zoom, extrapolate)
    else:
        if not model.provenance:
            model = model.replace(provenance=provenance("ptzcal export", [camera_file]))
        text = dumps_ptzcal(model, zoom, extrapolate, fmt="json" if fmt == "json" else "yaml")
    emit_text(text, output)
