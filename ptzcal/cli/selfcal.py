"""``ptzcal selfcal``: target-free calibration of a PTZ camera from a sweep of its frames and head readings."""

from __future__ import annotations

import click

from . import options


@click.command()
@click.argument("frames", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--readings", "readings_file", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              help="Table of the head's readings, one line per frame: `file pan tilt zoom`.")
@click.option("--units", type=click.Choice(["device", "deg"]), default="device", show_default=True,
              help="Pan and tilt readings in device units, or in degrees (the fit then corrects their scale).")
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              callback=options.check_output, help="The ptzcal model file to write.")
@click.option("--report", "report_out", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Write the fit summary (head errors, cross-validation; --format) here (default: standard output).")
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None,
              help="PNG: focal length against zoom with its standard-error band, k1 against zoom, residuals.")
@click.option("--no-distortion", is_flag=True, help="Fit a pinhole camera (no radial distortion).")
@click.option("--k2", "k2_mode", type=click.Choice(["auto", "on", "off"]), default="auto", show_default=True,
              help="Radial k2: fitted when the data support it (a Wald test, docs/selfcal.md), always, or never.")
@click.option("--free-aspect", is_flag=True,
              help="Fit fy != fx (one pixel aspect ratio for every zoom step); default: square pixels.")
@click.option("--refine", is_flag=True,
              help="Re-measure every match by Lucas-Kanade against the other frame warped by a first fit: 6x less "
                   "noisy matches, 5x smaller standard errors, errors within 3 of them (docs/selfcal.md).")
@click.option("--holdout", type=click.FloatRange(0.0, 0.5), default=0.2, show_default=True,
              help="Fraction of frames held out for the cross-validation (0: none).")
@click.option("--window", type=click.IntRange(min=1), default=8, show_default=True,
              help="Match every pair of frames at most this many places apart in the order given.")
@click.option("--features", type=click.Choice(["sift", "orb", "akaze"]), default="sift", show_default=True)
@click.option("--max-features", type=click.IntRange(min=10), default=3000, show_default=True,
              help="Keypoints per frame.")
@click.option("--camera-name", default="camera", show_default=True, help="camera_name of the model file.")
@click.option("--progress/--no-progress", default=None, help="Progress on stderr (default: when a terminal).")
@options.fmt()
def selfcal(frames, readings_file, units, output, report_out, plot_file, no_distortion, k2_mode, free_aspect, refine,
            holdout, window, features, max_features, camera_name, progress, fmt):
    """Calibrate the whole camera from FRAMES (a sweep: pan, tilt and zoom moving) and their readings.

    One joint robust fit over every overlapping pair: focal length, principal point and k1 per zoom step,
    the pan and tilt unit mappings (the pan offset is a gauge, fixed at 0), the head's tilt-axis error and
    base roll, with standard errors and a cross-validation on held-out frames (docs/selfcal.md). Writes a
    model file that center, predict, export and model show read.
    """
    import sys

    from ..io.camera_files import provenance, write_model
    from ..selfcal import calibrate_sweep, plot_selfcal

    if len(frames) < 3:
        raise click.UsageError(f"a sweep needs at least 3 frames, got {len(frames)}")
    if no_distortion and k2_mode == "on":
        raise click.UsageError("--k2 on fits a distortion term: not with --no-distortion")
    show = progress if progress is not None else sys.stderr.isatty()
    result = calibrate_sweep(list(frames), readings_file, units=units, window=window, features=features,
                             max_features=max_features, distortion=not no_distortion, holdout=holdout,
                             k2={"auto": "auto", "on": True, "off": False}[k2_mode], aspect=free_aspect, refine=refine,
                             progress=_reporter() if show else None)
    model = result.model(camera_name, provenance("ptzcal selfcal", [*frames, readings_file]))
    write_model(output, model)
    if plot_file:
        plot_selfcal(result, plot_file)
    options.emit(result.summary(), report_out, fmt)  # --format: of the report (the model file is ptzcal YAML)


def _reporter():
    """``progress(stage, done, total)`` writing one updating line on stderr."""
    def report(stage, done, total):
        if done == total or done % max(1, total // 20) == 0:  # about 20 updates per stage
            click.echo(f"\r{stage}: {done}/{total}   ", err=True, nl=done == total)
    return report
