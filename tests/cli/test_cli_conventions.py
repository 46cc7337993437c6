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


def test_every_command_with_a_choice_of_format_spells_it_format():
    # synth rig writes a points table and synth sweep a truth file with matches/tables next to it: one format each
    no_format = sorted(n for n, c in COMMANDS if "fmt" not in {p.name for p in c.params})
    assert no_format == ["synth rig", "synth sweep"]


def test_model_init_and_add_zoom_write_json_on_request(runner, cli, tmp_path):
    import json

    out = tmp_path / "m.json"
    r = runner.invoke(cli, ["model", "init", "--fx", "1000", "--image-size", "640x480", "--format", "json",
                            "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    assert json.loads(out.read_text())["intrinsics"]["ox"] == 319.5
    r = runner.invoke(cli, ["model", "add-zoom", str(out), str(out), "--zoom", "2", "--format", "json"])
    assert r.exit_code == 0, r.stderr
    assert [s["zoom"] for s in json.loads(out.read_text())["ptz"]["zoom"]] == [2.0]
