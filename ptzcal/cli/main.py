"""The ``ptzcal`` command group: lazy command loading, ``--debug``, and error reporting.

Commands are imported only when run, so ``ptzcal --help`` does not import OpenCV or SciPy.
A :class:`ptzcal.errors.PtzcalError` becomes one line on stderr and exit code 1 (usage errors
are click's: exit 2); ``--debug`` shows the traceback instead. Every command runs inside an
:func:`ptzcal.io.atomic.output_session`: its output files appear only when it succeeds, and it never
overwrites a file it read.
"""

from __future__ import annotations

import errno
import importlib
import io
import os
import signal
import sys
import warnings

import click

from .. import __version__
from ..errors import InputError, PtzcalError, PtzcalWarning
from ..io.atomic import output_session, set_force
from . import signals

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
    "fleet": "fleet:fleet",
    "register": "register:register",
    "locate": "locate:locate",
    "footprint": "footprint:footprint",
    "follow": "follow:follow",
    "selfcal": "selfcal:selfcal",
    "track": "track:track",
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
    "fleet": "Drift checks of many cameras on a process pool or a Dask cluster: check, summary.",
    "register": "The camera's mount (position, orientation in the world) from surveyed points at known poses.",
    "locate": "Where a pixel is on the ground: world point, range and 1-sigma ellipse (needs a mount).",
    "footprint": "The ground the image covers at a pose, as GeoJSON, with a top-view PNG (needs a mount).",
    "follow": "Head commands that keep a moving ground target centred under rate/accel limits (needs a mount).",
    "selfcal": "Calibrate the whole zoom range without a target, from a sweep of frames and head readings.",
    "track": "Pan, tilt, roll and focal length in every frame of a video (keyframes, relocalization).",
}


def _force_option(ctx, param, value):
    if value:
        set_force(True)
    return value


#: ``--force`` on every command: replace a write-protected output file (as ``cp -f``)
FORCE = click.Option(["--force"], is_flag=True, expose_value=False, is_eager=True, callback=_force_option,
                     help="Replace write-protected output files.")


def _harden(command: click.Command) -> click.Command:
    """Give ``command`` (and each subcommand of a group) the shared ``--force`` option, and let ptzcal's
    readers, not click, report an input file it may not read: exit 1 with the one error line, as for a
    missing file (click's check would be a usage error, exit 2)."""
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _harden(sub)
        return command
    if not any(p.name == "force" for p in command.params):
        command.params.append(FORCE)
    for param in command.params:
        if isinstance(param.type, click.Path):
            param.type.readable = False
    return command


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
            return _harden(getattr(module, attr))
        return super().get_command(ctx, name)

    def resolve_command(self, ctx, args):
        name, command, rest = super().resolve_command(ctx, args)
        if command is not None and ctx.parent is None:  # once, from the root: it walks into subgroups itself
            from .options import refuse_repeated

            refuse_repeated(ctx, command, rest, name)
        return name, command, rest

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
            held = None
            try:
                signals.set_phase("running")
                with output_session() as session:  # outputs are renamed into place only when the command succeeds
                    session.warnings = caught  # so that results list the warnings given so far
                    result = super().invoke(ctx)
                    _flush_stdout()
                    held = signals.hold()  # a signal now waits until the outputs are in place
                signals.set_phase("done")
                failed = False
                return result
            except PtzcalError as exc:
                signals.set_phase("stopping")  # exit 1 follows: a signal held during a failed rename adds nothing
                if debug:
                    raise
                _error(ctx, str(exc))
            except (KeyboardInterrupt, signals.Interrupted) as exc:  # the staged outputs are already deleted
                signals.set_phase("stopping")
                if debug:
                    raise
                code = exc.exit_code if isinstance(exc, signals.Interrupted) else 128 + signal.SIGINT
                what = exc.what if isinstance(exc, signals.Interrupted) else "interrupted"
                click.echo(f"ptzcal: {what}; no output file written", err=True)
                signals.exit_now_if_threads_linger(code)
                ctx.exit(code)
            except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort):
                raise  # usage errors (exit 2), --help: click's own handling
            except BrokenPipeError:  # the reader went away (`... | head`): nothing more to say
                _silence_stdout()
                ctx.exit(1)
            except OSError as exc:  # the file system said no (a full disk, a name too long, a closed stream...)
                if debug:
                    raise
                _error(ctx, _os_error_line(exc))
            except Exception as exc:  # a bug: one line, not a traceback (the traceback with --debug)
                if debug:
                    raise
                click.echo(f"ptzcal: internal error: {type(exc).__name__}: {exc} (this is a bug in ptzcal; "
                           "--debug shows the traceback)", err=True)
                ctx.exit(1)
            finally:
                if signals.phase != "stopping":
                    signals.set_phase("done")
                signals.release(held)
                _report_warnings(caught, failed, debug)


def _flush_stdout() -> None:
    """Flush standard output inside the command, so that a full disk or a closed stream is its error (and
    its staged files are not renamed into place), not a message of the interpreter's exit."""
    if sys.stdout is None:
        return
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except (OSError, ValueError) as exc:
        _silence_stdout()
        raise InputError(f"cannot write to standard output: {getattr(exc, 'strerror', None) or exc}") from None


def _silence_stdout() -> None:
    """Point sys.stdout at /dev/null, so that the interpreter's exit flush does not fail a second time."""
    sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - lives until the process exits


def _os_error_line(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


def _error(ctx, line: str) -> None:
    try:
        click.echo(f"ptzcal: error: {line}", err=True)
    except (OSError, ValueError, AttributeError):  # stderr closed: the exit code says it
        pass
    if sys.stdout is not None:
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            _silence_stdout()
    ctx.exit(1)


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


def main(argv=None):
    """Console-script entry point (``ptzcal``, ``python -m ptzcal``): ^C and SIGTERM end the run cleanly
    (:mod:`ptzcal.cli.signals`), closed standard streams are the one error line."""
    signals.install()
    _closed_streams()
    return cli.main(args=argv, prog_name="ptzcal")


def _closed_streams() -> None:
    """``ptzcal ... >&-`` or ``<&-``: Python sets sys.stdout / sys.stdin to None; give them a stream that
    fails with a clear reason when used (and only then: a command that writes to -o does not need stdout)."""
    if sys.stdin is None:
        sys.stdin = _Closed("standard input")
    if sys.stdout is None:
        sys.stdout = _Closed("standard output")


class _Closed(io.TextIOBase):
    """A closed standard stream: reading or writing it raises OSError (EBADF) saying it is closed."""

    def __init__(self, name: str):
        super().__init__()
        self.stream_name = name

    def _fail(self, *args, **kw):
        raise OSError(errno.EBADF, "it is closed")

    read = readline = write = fileno = _fail

    def flush(self):
        pass

    def isatty(self):
        return False


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
