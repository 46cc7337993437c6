"""``ptzcal fleet``: drift checks of many cameras (``check``) and what they found (``summary``)."""

from __future__ import annotations

import click

from . import options
from .options import FiniteFloat


@click.group()
def fleet():
    """Drift checks of a fleet of cameras: tonight's frame of every preset against its reference."""


@fleet.command()
@options.input_file("manifest")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), callback=options.check_output,
              help="The report (CSV), written row by row as jobs finish.")
@click.option("--threshold", "threshold_deg", type=FiniteFloat(minimum=0.0), default=0.1, show_default=True,
              help="Drift (degrees between the two optical axes) beyond which a preset has drifted.")
@click.option("--focal", "focal_px", type=FiniteFloat(minimum=0.0), default=None,
              help="Focal length in pixels for jobs without a model (square pixels, centred principal point).")
@click.option("--zoom-threshold", "zoom_threshold_percent", type=FiniteFloat(minimum=0.0), default=0.5,
              show_default=True, help="Change of the focal length (per cent of the reference's) beyond which a "
              "preset has drifted too.")
@click.option("--features", type=click.Choice(["lk", "sift", "orb", "akaze"]), default="sift", show_default=True,
              help="As for ptzcal pan; SIFT at full resolution by default here, whose standard errors held on every "
              "scene measured (lk, pan's default, is 3 to 4 times faster: docs/fleet.md).")
@click.option("--fast", is_flag=True, help="Detect on images downscaled to 800 px (with sift, orb or akaze).")
@click.option("--engine", type=click.Choice(["auto", "inprocess", "pool", "dask"]), default="auto",
              show_default=True,
              help="auto: dask with --scheduler, in-process for one job, else a local process pool.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the pool or of a local Dask cluster (default: the CPU count).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="A Dask scheduler, e.g. tcp://10.0.0.5:8786 (pip install 'ptzcal[fleet]').")
@click.option("--resume", is_flag=True, help="Continue an existing report: skip the jobs already in it.")
@options.progress
@options.fmt()
def check(manifest, output, threshold_deg, zoom_threshold_percent, focal_px, features, fast, engine, workers,
          scheduler, resume, progress, fmt):
    """Compare each preset's current frame with its reference (MANIFEST: CSV or YAML of jobs).

    Each job's row (status ok, drifted or failed with the reason) is appended to the report as soon as it
    finishes, so an interrupted run loses nothing finished; --resume continues it. A summary of the run
    goes to standard output.
    """
    from ..fleet import CheckSettings, check_fleet
    from ..io.fleet_files import ReportWriter, read_manifest, read_report

    if scheduler is not None and engine not in ("auto", "dask"):
        raise click.UsageError(f"--scheduler goes with --engine dask, not {engine}")
    jobs = read_manifest(manifest)
    _check_focal_is_used(focal_px, jobs, manifest)
    if fast and features == "lk":
        raise click.UsageError("--fast goes with --features sift, orb or akaze (lk already detects at reduced "
                               "resolution)")
    settings = CheckSettings(threshold_deg=threshold_deg, focal_px=focal_px, features=features, fast=fast,
                             zoom_threshold_percent=zoom_threshold_percent)
    done = _done_keys(output, jobs, read_report, settings) if resume else set()
    todo = sum(j.key not in done for j in jobs)
    with ReportWriter(output, resume=resume) as writer, options.progress_bar(todo, "checking", progress) as bar:
        counts = check_fleet(jobs, settings, writer=writer, skip=done, engine=engine, workers=workers,
                             scheduler=scheduler, progress=lambda row: bar.update(1, f"{row['camera']}"))
    if counts["failed"]:
        import warnings

        from ..errors import PtzcalWarning

        warnings.warn(f"{counts['failed']} of {todo} jobs failed: their reasons are in the report's message column",
                      PtzcalWarning, stacklevel=1)
    options.emit({"jobs": len(jobs), **counts, "report": output}, None, fmt)


def _check_focal_is_used(focal_px, jobs, manifest) -> None:
    """--focal is for jobs without a model: refused when every job has one (it would change nothing)."""
    if focal_px is not None and all(j.model for j in jobs):
        from ..errors import InputError

        raise InputError("--focal is given but every job has a model (the manifest's model column), whose focal "
                         "length is used: remove --focal", source=manifest)


def _done_keys(output, jobs, read_report, settings) -> set:
    import os

    if not os.path.exists(output):
        return set()
    from ..io.fleet_files import check_report_threshold

    known = {j.key for j in jobs}
    rows = read_report(output)
    check_report_threshold(rows, settings.threshold_deg, output, settings.zoom_threshold_percent)
    done = {(r["camera"], r["preset"]) for r in rows}
    stray = done - known
    if stray:
        camera, preset = sorted(stray)[0]
        from ..errors import InputError

        raise InputError(f"the report has camera {camera!r} preset {preset!r}, which the manifest does not list: "
                         "is it the report of another manifest?", source=output)
    return done


@fleet.command()
@click.argument("reports", nargs=-1, required=True, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--threshold", "threshold_deg", type=FiniteFloat(minimum=0.0), default=None,
              help="Judge drift against this threshold instead of the one each report was made with.")
@click.option("--plot", "plot_file", type=click.Path(dir_okay=False), default=None, callback=options.check_output,
              help="A PNG of the largest drift per camera (one bar per report, oldest first).")
@options.output
@options.fmt(("yaml", "json", "csv"))
def summary(reports, threshold_deg, plot_file, output, fmt):
    """Drift per camera from one report, or per camera and night from several (given oldest first)."""
    from ..fleet import summarize
    from ..io.fleet_files import read_report

    table = summarize([read_report(r) for r in reports], threshold_deg)
    if plot_file:
        from ..drawing import plot_drift_png

        plot_drift_png(plot_file, table, threshold_deg)
    if fmt == "csv":
        from ..io.output import dumps, emit_text

        emit_text(dumps(table, "csv"), output)
        return
    options.emit({"cameras": table}, output, fmt)
