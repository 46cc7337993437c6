"""``ptzcal track``: pan, tilt, roll and focal length of a PTZ camera in every frame of a video."""

from __future__ import annotations

import os
import sys

import click

from . import options
from .options import FiniteFloat


def _start_tilt(ctx, param, value):
    """--start-tilt within +-90 deg, exclusive (:func:`ptzcal.tracking.check_start_tilt`): a usage error otherwise."""
    from ..tracking import check_start_tilt

    return None if value is None else options.usage_check(None, check_start_tilt, value, "the start tilt")


#: the suffixes each file output of track may have (none: any name without a suffix): the format written
_OUTPUT_SUFFIXES = {"output": (".csv", ".txt"), "plot_out": (".png",)}


def _output_of_its_format(ctx, param, value):
    """options.check_output, and a usage error for ``-`` (the summary has standard output) or a suffix that names
    another format than the one written (``-o a.json`` would be CSV, ``--plot p.jpg`` PNG)."""
    value = options.check_output(ctx, param, value)
    if value is None:
        return value
    wanted = _OUTPUT_SUFFIXES[param.name]
    suffix = os.path.splitext(value)[1].lower()
    if value == "-":
        raise click.BadParameter("the file to write, not - (standard output has the summary)", ctx, param)
    if suffix and suffix not in wanted:
        raise click.BadParameter(f"{value} names another format than the {wanted[0][1:].upper()} written there: "
                                 f"name it {' or '.join(wanted)}", ctx, param)
    return value


#: the summary's format a --summary file's suffix names
_SUFFIX_FORMATS = {".json": "json", ".yaml": "yaml", ".yml": "yaml"}


def _summary_format(summary_out, fmt: str) -> str:
    """The summary's format: --format when given, else the one --summary's suffix names (.json, .yaml, .yml), else
    YAML; a --format the suffix contradicts is a usage error naming both."""
    named = _SUFFIX_FORMATS.get(os.path.splitext(summary_out or "")[1].lower())
    ctx = click.get_current_context()
    given = ctx.get_parameter_source("fmt") not in (click.core.ParameterSource.DEFAULT, None)
    if named is None or named == fmt:
        return fmt
    if given:
        raise click.UsageError(f"--format {fmt} contradicts --summary {summary_out} (a {named.upper()} file name): "
                               "give one, or a file name of that format")
    return named


@click.command()
@click.argument("video", nargs=-1, required=True, type=click.Path(dir_okay=True))
@options.intrinsics
@options.zoom
@options.extrapolate
@click.option("--focal", "focal_px", type=FiniteFloat(minimum=0.0), default=None,
              help="Focal length of the first frame in pixels (square pixels, principal point at the image centre).")
@click.option("--start-pan", "start_pan_deg", type=FiniteFloat(), default=None,
              help="The head's pan reading at the first frame (degrees); pan is relative to the first frame without "
                   "it. Needs --start-tilt: pan is about the base's vertical axis, so how far a camera that started "
                   "tilted panned depends on its tilt.")
@click.option("--start-tilt", "start_tilt_deg", type=FiniteFloat(), default=None, callback=_start_tilt,
              help="The head's tilt reading at the first frame (degrees, positive up; without it the first frame is "
                   "taken as level). With it a model file's selfcal.head_errors are applied.")
@click.option("--fps", type=FiniteFloat(minimum=0.0), default=None,
              help="Frame rate for time_s (default: the video's; 30 for image files).")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False, allow_dash=True), required=True,
              callback=_output_of_its_format, help="The per-frame CSV.")
@click.option("--summary", "summary_out", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              callback=options.check_output, help="Write the summary there instead of standard output.")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None, callback=_output_of_its_format,
              help="PNG of pan, tilt and focal length against time.")
@click.option("--draw", "draw_out", type=click.Path(dir_okay=False), default=None, callback=options.check_output,
              help="Overlay video (MPEG-4: .mp4, .m4v or .mov): tracked points and the pan/tilt grid of the estimated "
                   "pose.")
@click.option("--quiet", is_flag=True, help="No progress bar (it is off anyway when stderr is not a terminal).")
@options.fmt()
def track(video, intrinsics_file, zoom, extrapolate, focal_px, start_pan_deg, start_tilt_deg, fps, output,
          summary_out, plot_out, draw_out, quiet, fmt):
    """Pan, tilt, roll and focal length in every frame of VIDEO.

    VIDEO: a video file OpenCV reads, a folder or a glob of frames, or several frame files. The first frame's
    focal length comes from --intrinsics (at --zoom for a PTZ model) or --focal; without either it is
    self-calibrated from the camera's rotation in the first frames (at most 150; an error when it did not turn
    enough). Angles are relative to the first frame unless --start-pan/--start-tilt give the head's pose there;
    pan_deg > 0 turned right, tilt_deg > 0 up. With --intrinsics MODEL holding selfcal.head_errors and
    --start-tilt, pan_deg and tilt_deg are the head's readings (of the real head's rotation, docs/conventions.md)
    and roll_deg what is left. Each CSV row: frame, time_s, pan_deg, tilt_deg, roll_deg, focal_px, their
    standard errors, inliers, rms_px and status (tracked, keyframe, lost: no estimate, relocalized). The summary
    (YAML or JSON) counts the statuses and gives the speed.
    """
    from ..tracking import TrackOutputs, run_track

    if intrinsics_file is None and (zoom is not None or extrapolate):
        raise click.UsageError(f"{'--zoom' if zoom is not None else '--extrapolate'} needs --intrinsics MODEL (a model "
                               "file with a zoom table)")
    fmt = _summary_format(summary_out, fmt)
    if intrinsics_file is not None and focal_px is not None:
        raise click.UsageError("give the first frame's focal length once: --intrinsics FILE or --focal PX, not both")
    if start_pan_deg is not None and start_tilt_deg is None:
        # a frame's pan reading is about the base's vertical axis: without the start tilt the first frame would be
        # taken as level and every pan after it off (4.6 deg after a 40-frame pan at 30 deg of tilt), read as absolute
        raise click.UsageError("--start-pan needs --start-tilt: the pan readings after the first frame depend on its "
                               "tilt (without both, angles are relative to a first frame taken as level)")
    intr, head, model = None, {}, None
    if intrinsics_file:
        from ..io.camera_files import load_model

        model = load_model(intrinsics_file)
        intr = model.intrinsics_at(zoom, extrapolate=extrapolate)
        # the pan reading only adds to every pan: the tilt reading is what the head errors need
        found = model.head_errors_to_apply(start_tilt_deg is not None, "track without --start-tilt",
                                           "--start-tilt (and --start-pan), the head's readings at the first frame,")
        head = {} if found is None else {"head_errors": found[0], "head_error_se": found[1]}
    source = video[0] if len(video) == 1 else list(video)
    show = not quiet and sys.stderr.isatty()
    summary = run_track(source, focal_px=focal_px, intrinsics=intr, start_pan_deg=start_pan_deg or 0.0,
                        start_tilt_deg=start_tilt_deg or 0.0, fps=fps, progress=show, model=model,
                        outputs=TrackOutputs(csv=output, plot=plot_out, draw=draw_out), **head)
    if head:
        summary["head_errors_applied"] = options.head_errors_deg(head["head_errors"])
    options.emit(summary, summary_out, fmt)

