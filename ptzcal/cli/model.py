"""``ptzcal model``: build and inspect PTZ model files (init, add-zoom, fit-units, show).

The file format is documented in docs/model-file.md. Commands that change a model write it
atomically, in place unless ``-o`` names another file.
"""

from __future__ import annotations

import click

from . import options


def _write_model(model, path, fmt: str = "yaml", edits=None) -> None:
    """Write ``model`` to ``path`` (stdout for None / ``-``); ``edits`` is the model file edited in place."""
    from ..io.camera_files import dumps_ptzcal
    from ..io.output import emit_text

    emit_text(dumps_ptzcal(model, fmt=fmt), path, edits=edits)


@click.group(name="model")
def model():
    """Build and inspect PTZ model files (docs/model-file.md)."""


@model.command(name="init")
@click.argument("source", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--fx", type=float, default=None, help="Focal length in x (px).")
@click.option("--fy", type=float, default=None, help="Focal length in y (px); default fx.")
@click.option("--ox", type=float, default=None, help="Principal point u (px); default the image centre.")
@click.option("--oy", type=float, default=None, help="Principal point v (px); default the image centre.")
@click.option("--skew", type=float, default=None, help="Skew (px); default 0.")
@options.image_size("Image size WIDTHxHEIGHT in pixels.")
@click.option("--name", "camera_name", default=None, help="camera_name (default: the source's, or 'camera').")
@click.option("--zoom", type=float, default=None, help="Also store these intrinsics as zoom step Z.")
@options.output
@options.fmt()
def init(source, fx, fy, ox, oy, skew, image_size, camera_name, zoom, output, fmt):
    """Start a model from SOURCE (decompose/calibrate output or any camera file) or from given values.

    Values given as options override the source's.

    \b
    Examples:
      ptzcal model init cam.yaml --name dome-1 -o model.yaml
      ptzcal model init --fx 1436 --image-size 1280x720 -o model.yaml
    """
    from ..errors import InputError, PtzcalError
    from ..geometry.camera import Intrinsics
    from ..io.camera_files import load_model, provenance
    from ..io.text import source_name
    from ..model import PTZModel, ZoomStep

    src = load_model(source) if source else None
    base = src.intrinsics_at(None) if src is not None else None
    w, h = image_size or ((base.image_width, base.image_height) if base else (None, None))
    if base is None and fx is None:
        raise click.UsageError("give a SOURCE file or at least --fx")
    vals = base.as_dict() if base is not None else {"fx": fx, "fy": fy if fy is not None else fx, "ox": ox,
                                                    "oy": oy, "skew": 0.0}
    for k, v in (("fx", fx), ("fy", fy), ("ox", ox), ("oy", oy), ("skew", skew)):
        if v is not None:
            vals[k] = v
    if fx is not None and fy is None and base is None:
        vals["fy"] = fx
    for k, c in (("ox", w), ("oy", h)):
        if vals[k] is None:
            if c is None:
                raise InputError(f"--{k} not given and the image size is unknown: give --{k} or --image-size WxH")
            vals[k] = (c - 1) / 2.0
    try:
        intr = Intrinsics(image_width=w, image_height=h,
                          distortion_model=base.distortion_model if base else "none",
                          distortion=base.distortion if base else (), **vals)
    except PtzcalError as exc:  # a bad --fx (0, nan) or image size: name where the values came from
        given = [k for k, v in (("fx", fx), ("fy", fy), ("ox", ox), ("oy", oy), ("skew", skew)) if v is not None]
        if exc.key in given:  # Intrinsics names the value: the option that gave it
            raise InputError(exc.reason, source=f"--{exc.key}") from None
        where = " ".join(f"--{k}" for k in given) if given or source is None else source_name(source)
        raise exc.with_source(where) from None
    name = camera_name or (src.camera_name if src else "camera")
    steps = (ZoomStep.from_intrinsics(zoom, intr),) if zoom is not None else ()
    new = PTZModel(camera_name=name, image_width=w, image_height=h, intrinsics=intr, zoom_table=steps,
                   standard_errors=src.standard_errors if src and base is not None and vals == base.as_dict() else None,
                   reprojection_rms_px=src.reprojection_rms_px if src else None,
                   pan_units=src.pan_units if src else None, tilt_units=src.tilt_units if src else None,
                   provenance=provenance("ptzcal model init", [source] if source else []))
    _write_model(new, output, fmt)


@model.command(name="add-zoom")
@click.argument("model_file", type=click.Path(dir_okay=False))
@click.argument("result", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--zoom", type=float, required=True, help="The zoom value RESULT was measured at.")
@click.option("--replace", is_flag=True, help="Replace an existing step at the same zoom value.")
@options.output
@options.fmt()
def add_zoom(model_file, result, zoom, replace, output, fmt):
    """Add a zoom step to MODEL_FILE from RESULT: calibrate, decompose or pan output (or a camera file).

    A pan result gives fx = fy = focal_px and its principal_point (else the model's). The model is
    rewritten in place atomically unless -o is given.

    \b
    Example:
      ptzcal model add-zoom model.yaml pan_z3.yaml --zoom 3
    """
    from ..errors import InputError
    from ..io.camera_files import load_model, zoom_step_from_result
    from ..io.text import read_mapping, source_name
    from ..model import check_zoom_value

    try:
        check_zoom_value(zoom)
    except InputError as exc:
        raise InputError(f"--zoom: {exc.reason}") from None
    base = load_model(model_file)
    step = zoom_step_from_result(read_mapping(result), source_name(result), zoom, base)
    try:
        new = base.with_zoom_step(step, replace_existing=replace)
    except InputError as exc:
        if exc.key != "zoom":
            raise
        raise InputError(f"--zoom: {exc.reason}") from None
    _write_model(new, output or model_file, fmt, edits=model_file)


@model.command(name="fit-units")
@click.argument("model_file", type=click.Path(dir_okay=False))
@click.option("--axis", type=click.Choice(["pan", "tilt"]), required=True, help="Which mapping to fit.")
@click.option("--pairs", "pairs_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Table of rows 'device deg' (commanded device value, measured angle in degrees).")
@click.option("--result", "result_files", multiple=True, type=click.Path(dir_okay=False),
              help="A pan result file (its pan_deg or tilt_deg); repeat, with one --device each.")
@click.option("--device", "devices", multiple=True, type=float, help="Device value of each --result.")
@click.option("--reference-device", type=float, default=None,
              help="Device value of the results' first image (angle 0); adds that pair.")
@click.option("--range", "device_range", type=float, nargs=2, default=None, metavar="MIN MAX",
              help="Device range MIN MAX the head accepts (default: keep the model's).")
@click.option("--dry-run", is_flag=True, help="Print the fit, do not write the model.")
@options.output
@options.fmt()
def fit_units(model_file, axis, pairs_file, result_files, devices, reference_device, device_range, dry_run, output,
              fmt):
    """Fit deg = offset_deg + direction * scale_deg_per_unit * device for --axis by least squares.

    Prints the scale, direction, offset, their standard errors and the residuals, and writes the
    ptz.<axis> mapping into MODEL_FILE (in place atomically, or -o). Angles from pan results are
    relative to each result's first image, so the offset is the angle of device value 0 relative
    to that view.

    \b
    Examples:
      ptzcal model fit-units model.yaml --axis pan --pairs pan_pairs.txt
      ptzcal model fit-units model.yaml --axis pan --result p1.yaml --device 0.1 --result p2.yaml --device 0.2
    """
    import numpy as np

    from ..errors import PtzcalError
    from ..geometry.fit_units import fit_units as run
    from ..io.camera_files import angle_from_result, load_model
    from ..io.output import dumps
    from ..io.text import read_mapping, read_table, source_name
    from ..model import UnitMapping

    base = load_model(model_file)
    if bool(pairs_file) == bool(result_files):
        raise click.UsageError("give --pairs FILE or --result FILE ... --device X ... (one of them)")
    if pairs_file:
        table = read_table(pairs_file, 2)
        x, a = table[:, 0], table[:, 1]
    else:
        if len(devices) != len(result_files):
            raise click.UsageError(f"give one --device per --result: got {len(result_files)} results and "
                                   f"{len(devices)} device values")
        key = f"{axis}_deg"
        angles = []
        for f in result_files:
            angles.append(angle_from_result(read_mapping(f), key, source_name(f)))
        x, a = np.asarray(devices, dtype=np.float64), np.asarray(angles)
    if reference_device is not None:
        x, a = np.append(x, reference_device), np.append(a, 0.0)
    old = getattr(base, f"{axis}_units")
    rng = tuple(device_range) if device_range else (old.range if old is not None else None)
    try:
        fit = run(x, a)
        mapping = UnitMapping.from_fit(fit, range=rng, continuous=old.continuous if old is not None else False)
    except PtzcalError as exc:  # bad values or too few / all-equal device values: name the file
        raise exc.with_source(source_name(pairs_file) if pairs_file else str(result_files[0])) from None
    click.echo(dumps({"axis": axis, **fit.as_dict(), "range": list(rng) if rng else None}, fmt), nl=False)
    if not dry_run:
        _write_model(base.with_units(axis, mapping), output or model_file, edits=model_file)


def _summary(m) -> str:
    import numpy as np

    lines = [f"camera: {m.camera_name}" + (f" ({m.image_width}x{m.image_height} px)" if m.image_width else "")]
    if m.intrinsics is not None:
        i = m.intrinsics
        lines.append(f"intrinsics: fx {i.fx:.2f}  fy {i.fy:.2f}  ox {i.ox:.2f}  oy {i.oy:.2f}  skew {i.skew:.3g} px")
        lines.append(f"distortion: {i.distortion_model}"
                     + (f" [{', '.join(f'{c:.5g}' for c in i.distortion)}]" if i.distortion else ""))
    if m.standard_errors:
        lines.append("standard errors: " + ", ".join(f"{k} {v:.3g}" for k, v in m.standard_errors.items()
                                                    if v is not None))
    if m.reprojection_rms_px is not None:
        lines.append(f"reprojection RMS: {m.reprojection_rms_px:.3f} px")
    for axis in ("pan", "tilt"):
        u = getattr(m, f"{axis}_units")
        if u is None:
            lines.append(f"{axis}: no device-unit mapping")
            continue
        s = f"{axis}: deg = {u.offset_deg:+.4g} {'+' if u.direction > 0 else '-'} {u.scale_deg_per_unit:.6g} * device"
        if u.continuous:
            s += ", continuous (device values wrap modulo one turn" + (
                f" into {u.range[0]:g}..{u.range[1]:g})" if u.range is not None else ")")
        elif u.range is not None:
            lo, hi = u.range_deg
            s += f", device {u.range[0]:g}..{u.range[1]:g} = {lo:.4g}..{hi:.4g} deg"
        if u.standard_errors:
            se = u.standard_errors
            offset = f"{se['offset_deg']:.3g} deg" if se.get("offset_deg") is not None else \
                (m.extra.get("selfcal") or {}).get(f"{axis}_offset_gauge", "not estimated")
            s += f" (se scale {se.get('scale_deg_per_unit', float('nan')):.3g}, offset {offset})"
        lines.append(s)
    if m.zoom_table:
        lo, hi = m.zoom_range
        fx = np.array([s.fx for s in m.zoom_table])
        line = f"zoom table: {len(m.zoom_table)} steps, zoom {lo:g}..{hi:g}, fx {fx.min():.1f}..{fx.max():.1f} px"
        if m.image_width:
            fov = np.degrees(2 * np.arctan(m.image_width / (2 * fx)))
            line += f", horizontal field of view {fov.max():.2f}..{fov.min():.2f} deg"
        lines.append(line)
        lines.append(f"  {'zoom':>10} {'fx':>10} {'fy':>10} {'ox':>9} {'oy':>9}  distortion")
        for s in m.zoom_table:
            d = s.distortion_model if s.distortion is not None else "(model's)"
            lines.append(f"  {s.zoom:>10g} {s.fx:>10.2f} {s.fy:>10.2f} {s.ox:>9.2f} {s.oy:>9.2f}  {d}")
    else:
        lines.append("zoom table: none (one fixed camera)")
    if m.provenance:
        p = m.provenance
        lines.append(f"made by: {p.get('command', '?')} at {p.get('created', '?')}"
                     + (f" from {', '.join(map(str, p.get('inputs') or []))}" if p.get("inputs") else ""))
    return "\n".join(lines) + "\n"


@model.command(name="show")
@click.argument("model_file", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None,
              help="Write focal length against zoom as a PNG (drawn with OpenCV).")
@click.option("--format", "fmt", type=click.Choice(["text", "yaml", "json"]), default="text", show_default=True,
              help="text: a readable summary; yaml/json: the validated model file.")
def show(model_file, plot_file, fmt):
    """Print a readable summary of MODEL_FILE (any camera file ptzcal reads); --plot FILE.png.

    \b
    Example:
      ptzcal model show samples/ptz_model.yaml --plot focal.png
    """
    import numpy as np

    from ..errors import InputError
    from ..io.camera_files import dumps_ptzcal, load_model

    m = load_model(model_file)
    if plot_file:
        if len(m.zoom_table) < 1:
            raise InputError("has no zoom table (ptz.zoom) to plot", source=m.source, key="ptz.zoom")
        from ..drawing import plot_curve_png

        lo, hi = m.zoom_range
        z = np.linspace(lo, hi, 400) if hi > lo else np.array([lo])
        v = m.evaluate(z)
        plot_curve_png(plot_file, z, v["fx"], [s.zoom for s in m.zoom_table], [s.fx for s in m.zoom_table],
                       title=f"{m.camera_name}: focal length fx against zoom (PCHIP between steps)",
                       xlabel="zoom", ylabel="fx (px)")
    if fmt == "text":
        click.echo(_summary(m), nl=False)
    else:
        click.echo(dumps_ptzcal(m, fmt=fmt), nl=False)
