"""One spelling across commands: -o/--output, --format, --image-size WxH (alias --size), --zoom."""

from __future__ import annotations

import click
import pytest

from ptzcal.cli.main import cli as group
from ptzcal.cli.options import ImageSize

_PAN = {"pan", "synth pair"}  # the pan command's options are its own engineer's


def _commands():
    ctx = click.Context(group)
    out = []
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            out += [(f"{name} {sub}", cmd.get_command(ctx, sub)) for sub in cmd.list_commands(ctx)]
        else:
            out.append((name, cmd))
    return [(n, c) for n, c in out if n not in _PAN]


COMMANDS = _commands()


@pytest.mark.parametrize("name, cmd", COMMANDS, ids=[n for n, _ in COMMANDS])
def test_shared_option_spellings(name, cmd):
    by_dest = {p.name: p for p in cmd.params}
    if "output" in by_dest:
        assert by_dest["output"].opts == ["-o", "--output"]
    if "image_size" in by_dest:
        assert by_dest["image_size"].opts == ["--image-size", "--size"]
        assert isinstance(by_dest["image_size"].type, ImageSize)
    for p in cmd.params:  # an image size is never spelled otherwise
        assert not {"--width", "--height", "--image_size"} & set(p.opts), (name, p.opts)
    if "fmt" in by_dest:
        assert by_dest["fmt"].opts == ["--format"]


def test_every_writing_command_has_output():
    no_output = sorted(n for n, c in COMMANDS if "output" not in {p.name for p in c.params})
    assert no_output == ["model show"]  # prints a summary; --plot names its own file


@pytest.mark.parametrize("text, size", [("1280x960", (1280, 960)), (" 640 X 480 ", (640, 480)), ("16,16", (16, 16))])
def test_image_size_parses(text, size):
    assert ImageSize(16).convert(text, None, None) == size


@pytest.mark.parametrize("text", ["big", "1280", "0x5", "15x100", "-640x480", "640x480x3"])
def test_image_size_refuses(text):
    with pytest.raises(click.BadParameter, match="expected WIDTHxHEIGHT"):
        ImageSize(16).convert(text, None, None)
