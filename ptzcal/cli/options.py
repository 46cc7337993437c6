"""Options shared by every command, defined once (in the spirit of rasterio's ``rio/options.py``).

Usage in a command module::

    @click.command()
    @options.output
    @options.fmt()
    def mycommand(output, fmt): ...
        options.emit(result, output, fmt)
"""

from __future__ import annotations

import math
import re

import click

from ..io.output import emit  # noqa: F401 - commands write results with options.emit(result, output, fmt)


def usage_check(option: str | None, check, *args):
    """``check(*args)`` (a library rule), its InputError as a usage error (exit 2) naming ``option`` (None inside a
    click callback: the option being parsed)."""
    from ..errors import InputError

    try:
        return check(*args)
    except InputError as exc:
        raise click.BadParameter(exc.reason, param_hint=option) from None


def check_output(ctx, param, value):
    """Click callback for output-file options: a missing folder (or a folder given as the file) is an
    error before the command computes anything (exit 1, naming the file)."""
    if value not in (None, "-"):
        from ..io.atomic import check_writable

        check_writable(value, inputs=False)  # inputs are not read yet: the writer checks those
    return value


#: ``-o FILE``: write the result there (atomically) instead of standard output.
output = click.option("-o", "--output", type=click.Path(dir_okay=False, allow_dash=True), default=None,
                      callback=check_output,
                      help="Write the result to FILE (atomically) instead of standard output.")


def fmt(choices=("yaml", "json"), default="yaml"):
    """``--format``: the output format."""
    return click.option("--format", "fmt", type=click.Choice(list(choices)), default=default,
                        show_default=True, help="Output format.")


#: ``--intrinsics FILE``: any camera file ptzcal reads (ptzcal, decompose output, OpenCV, ROS).
intrinsics = click.option(
    "--intrinsics", "intrinsics_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
    help="Camera file with the intrinsics: ptzcal model, decompose output, OpenCV or ROS YAML.")

#: ``--seed N`` for reproducible synthetic data.
seed = click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Random seed.")


def input_file(name="input", required=True):
    """A positional input path; ``-`` reads standard input."""
    return click.argument(name, type=click.Path(dir_okay=False, allow_dash=True), required=required)


class ImageSize(click.ParamType):
    """``WxH`` (also ``W,H``): the image size in pixels as (width, height), both positive integers
    (at least ``minimum``)."""

    name = "WxH"

    def __init__(self, minimum: int = 1):
        self.minimum = minimum

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        m = re.fullmatch(r"\s*(\d+)\s*[xX,]\s*(\d+)\s*", str(value))
        if not m or min(int(m.group(1)), int(m.group(2))) < self.minimum:
            least = f" of at least {self.minimum}x{self.minimum}" if self.minimum > 1 else ""
            self.fail(f"expected WIDTHxHEIGHT in pixels{least}, e.g. 1280x960, got {value!r}", param, ctx)
        return int(m.group(1)), int(m.group(2))


def image_size(help: str, default: str | None = None, minimum: int = 1):  # noqa: A002 - click's name
    """``--image-size WxH`` (alias ``--size``), parsed to (width, height); one spelling for every command."""
    return click.option("--image-size", "--size", "image_size", type=ImageSize(minimum), default=default, metavar="WxH",
                        show_default=default is not None, help=help)


#: ``--zoom Z``: pick the intrinsics at this zoom value from a PTZ model file's zoom table.
zoom = click.option("--zoom", type=float, default=None,
                    help="Zoom value: intrinsics interpolated from the model file's zoom table.")

#: ``--extrapolate``: allow a zoom value outside the table.
extrapolate = click.option("--extrapolate", is_flag=True, help="Allow a zoom value outside the zoom table.")


class FiniteFloat(click.ParamType):
    """A finite number (click's float takes ``nan`` and ``inf``), greater than ``minimum`` when given."""

    name = "FLOAT"

    def __init__(self, minimum: float | None = None):
        self.minimum = minimum

    def convert(self, value, param, ctx):
        if isinstance(value, float) and math.isfinite(value) and (self.minimum is None or value > self.minimum):
            return value
        try:
            x = float(value)
        except (TypeError, ValueError):
            x = float("nan")
        if not math.isfinite(x) or (self.minimum is not None and x <= self.minimum):
            above = "" if self.minimum is None else f" above {self.minimum:g}"
            self.fail(f"expected a finite number{above}, got {value!r}", param, ctx)
        return x


#: a finite number of degrees (or device units): poses and ranges
FINITE = FiniteFloat()


#: ``--progress/--no-progress``: a progress bar on stderr (default: when stderr is a terminal).
progress = click.option("--progress/--no-progress", default=None,
                        help="Progress bar on stderr (default: when stderr is a terminal).")


def float_list(n: int | None = None):
    """A click callback: ``"A,B,..."`` as a tuple of finite floats (``n`` of them when given), None when absent.

    >>> float_list(2)(None, None, "1400,4200")
    (1400.0, 4200.0)
    """
    def parse(ctx, param, value):
        if value is None:
            return None
        try:
            vals = tuple(float(v) for v in value.split(","))
        except ValueError:
            raise click.BadParameter(f"expected comma-separated numbers, got {value!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise click.BadParameter(f"expected finite numbers, got {value!r}")
        if n is not None and len(vals) != n:
            raise click.BadParameter(f"expected {n} comma-separated numbers, got {value!r}")
        return vals

    return parse


def progress_bar(length: int, label: str, show: bool | None = None):
    """A click progress bar on stderr for ``length`` steps, drawn when ``show`` (default: stderr is a terminal);
    ``bar.update(1, item)`` after each step."""
    import sys

    tty = sys.stderr.isatty()
    return click.progressbar(length=max(int(length), 0), label=label, file=sys.stderr,
                             hidden=not (tty if show is None else show and tty),
                             item_show_func=lambda item: None if item is None else str(item))


def refuse_repeated(ctx: click.Context, command: click.Command, args: list[str], name: str) -> None:
    """Usage error (exit 2) when ``args`` give a single-value option of ``command`` more than once.

    Click keeps the last of ``--image A --image B`` without a word; ptzcal refuses it, and a flag pair given
    both ways (``--refine --no-refine``) too. Options declared ``multiple=True`` (``--corners``) or as counts
    may repeat. Subcommands of a group (``model add-zoom``) are checked the same way. Other usage errors are
    left to click's own parse, which reports them with the same message as without this check.
    """
    sub = click.Context(command, info_name=name, parent=ctx, resilient_parsing=True)
    try:
        _, rest, order = command.make_parser(sub).parse_args(args=list(args))
    except click.UsageError:
        return
    seen: dict[str, int] = {}
    for param in order:
        if isinstance(param, click.Option) and not (param.multiple or param.count or param.is_eager):
            seen[param.name] = seen.get(param.name, 0) + 1
            if seen[param.name] == 2:
                spellings = "/".join(param.opts + param.secondary_opts)
                raise click.UsageError(f"option {spellings} given more than once; it takes one value (the last "
                                       "would silently win)", ctx=click.Context(command, info_name=name, parent=ctx))
    if isinstance(command, click.Group) and rest:
        sub_name, sub_command, sub_args = command.resolve_command(sub, rest)
        if sub_command is not None:
            refuse_repeated(sub, sub_command, sub_args, sub_name)


def head_errors_deg(head_errors) -> dict:
    """The head errors (tilt-axis error, base roll) radians as the output key ``head_errors_applied`` (degrees, the
    model file's names) of the commands that applied them (pan, track)."""
    import numpy as np

    delta, rho = np.degrees(head_errors)
    return {"tilt_axis_error_deg": float(delta), "base_roll_deg": float(rho)}
