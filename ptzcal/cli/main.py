"""The ``ptzcal`` command group: lazy command loading, ``--debug``, and error reporting.

Commands are imported only when run, so ``ptzcal --help`` does not import OpenCV or SciPy.
A :class:`ptzcal.errors.PtzcalError` becomes one line on stderr and exit code 1 (usage errors
are click's: exit 2); ``--debug`` shows the traceback instead. Every command runs inside an
:func:`ptzcal.io.atomic.output_session`: its output files appear only when it succeeds, and it never
overwrites a file it read.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import threading
import warnings

import click

from .. import __version__
from ..errors import PtzcalError, PtzcalWarning
from ..io.atomic import output_session

# name -> "module:attribute", relative to ptzcal.cli. A new command is one line here.
COMMANDS = {
    "estimate": "estimate:estimate",
    "decompose": "decompose:decompose",
    "synth": "synth:synth",
    "pan": "pan:pan",
    "center": "center:center",
    "predict": "predict:predict",
    "export": "export:export",
    "calibrate": "calibrate:calibrate",
    "model": "model:model",
}

HELP = {
    "estimate": "Estimate the 3x4 camera matrix from 3D points and their pixels (DLT).",
    "decompose": "Split a 3x4 camera matrix into intrinsics, rotation, translation and centre.",
    "synth": "Make reproducible synthetic data sets (rigs, rendered pairs, sweeps).",
    "pan": "Pan, tilt and focal length from images of a camera turning about its centre.",
    "center": "Pan/tilt that bring a pixel to the image centre, exact at any tilt; slew time and trajectory.",
    "predict": "Where pixels appear after a pan/tilt move, and whether they are still in view.",
    "export": "Write a camera file as OpenCV, ROS camera_info, ptzcal YAML or JSON (--zoom for PTZ models).",
    "calibrate": "Intrinsics and distortion from chessboard images or corner files; writes a model file.",
    "model": "Build and inspect PTZ model files: init, add-zoom, fit-units, show.",
}


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def __init__(self, *args, lazy: dict[str, str], lazy_help: dict[str, str], **kw):
        super().__init__(*args, **kw)
        self.lazy = lazy
        self.lazy_help = lazy_help

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(self.lazy))

    def get_command(self, ctx, name):
        if name in self.lazy:
            modname, attr = self.lazy[name].split(":")
            module = importlib.import_module(f"{__package__}.{modname}")
            return getattr(module, attr)
        return super().get_command(ctx, name)

    def format_commands(self, ctx, formatter):
        # list lazy commands with their one-line help without importing them
        rows = [(name, self.lazy_help.get(name, "")) for name in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx):
        debug = ctx.find_root().params.get("debug", False)
        failed = True  # until the command returns: a failure's stderr is its one error line, no warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", PtzcalWarning)
            try:
                with output_session() as session:  # outputs are renamed into place only when the command succeeds
                    session.warnings = caught  # so that results list the warnings given so far
                    result = super().invoke(ctx)
                failed = False
                return result
            except PtzcalError as exc:
                if debug:
                    raise
                click.echo(f"ptzcal: error: {exc}", err=True)
                ctx.exit(1)
            except KeyboardInterrupt:  # ^C: the staged outputs are already deleted
                if debug:
                    raise
                click.echo("ptzcal: interrupted; no output file written", err=True)
                ctx.exit(130)
            except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort):
                raise  # usage errors (exit 2), --help: click's own handling
            except BrokenPipeError:  # the reader went away (`... | head`): nothing more to say
                sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - so that the exit flush does not fail again
                ctx.exit(1)
            except Exception as exc:  # a bug: one line, not a traceback (the traceback with --debug)
                if debug:
                    raise
                click.echo(f"ptzcal: internal error: {type(exc).__name__}: {exc} (this is a bug in ptzcal; "
                           "--debug shows the traceback)", err=True)
                ctx.exit(1)
            finally:
                _report_warnings(caught, failed, debug)


def _report_warnings(caught, failed: bool, debug: bool) -> None:
    """ptzcal's warnings, one line each (each message once), after a successful command; other libraries'
    warnings (numpy, OpenCV) only with ``--debug``, where they may point at a bug."""
    said = set()
    for w in list(caught):  # (inside catch_warnings, showwarning would append to the list being read)
        if issubclass(w.category, PtzcalWarning):
            if not failed and str(w.message) not in said:  # once, however often a copy of the data repeats it
                said.add(str(w.message))
                click.echo(f"ptzcal: warning: {w.message}", err=True)
        elif debug:
            click.echo(warnings.formatwarning(w.message, w.category, w.filename, w.lineno).rstrip(), err=True)


@click.group(cls=LazyGroup, lazy=COMMANDS, lazy_help=HELP,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--debug", is_flag=True, help="Show the full traceback on errors.")
@click.version_option(__version__, prog_name="ptzcal")
def cli(debug):
    """ptzcal: calibrate pan-tilt-zoom cameras.

    Conventions (pixels, camera frame, pan/tilt signs) are in docs/conventions.md.
    """


def _terminate(signum, frame):
    # SIGTERM (kill, a supervisor stopping the job): unwind like ^C, so that staged outputs are deleted
    click.echo("ptzcal: terminated (SIGTERM); no output file written", err=True)
    raise SystemExit(128 + signal.SIGTERM)


def main(argv=None):
    """Console-script entry point (``ptzcal``, ``python -m ptzcal``); SIGTERM ends the run cleanly."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    return cli.main(args=argv, prog_name="ptzcal")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
