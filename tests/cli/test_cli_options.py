"""Shared CLI behaviour defined once in ptzcal/cli/options.py: a repeated single-value option is a usage error."""

from __future__ import annotations

import click
import pytest

from ptzcal.cli.main import cli as group


def _leaves(command: click.Command, path: tuple[str, ...] = ()):
    ctx = click.Context(command)
    if isinstance(command, click.Group):
        for name in command.list_commands(ctx):
            yield from _leaves(command.get_command(ctx, name), (*path, name))
    else:
        yield path, command


LEAVES = list(_leaves(group))


def _single_value_options(command: click.Command) -> list[click.Option]:
    return [p for p in command.params if isinstance(p, click.Option)
            and not (p.multiple or p.count or p.is_eager)]


def _value(option: click.Option) -> list[str]:
    if option.is_flag:
        return []
    if isinstance(option.type, click.Choice):
        return [str(option.type.choices[0])] * max(option.nargs, 1)
    return ["1"] * max(option.nargs, 1)


def test_every_command_is_checked():
    names = {" ".join(p) for p, _ in LEAVES}
    assert {"estimate", "decompose", "calibrate", "model add-zoom", "synth rig"} <= names
    assert all(_single_value_options(c) for _, c in LEAVES)


@pytest.mark.parametrize(("path", "command"), LEAVES, ids=[" ".join(p) for p, _ in LEAVES])
def test_each_single_value_option_given_twice_is_a_usage_error(runner, path, command):
    for option in _single_value_options(command):
        spelling = option.opts[-1]
        argv = [*path, spelling, *_value(option), spelling, *_value(option)]
        res = runner.invoke(group, argv)
        assert res.exit_code == 2, (argv, res.output)
        assert "given more than once" in res.stderr and option.opts[0] in res.stderr, (argv, res.stderr)


def test_the_message_names_the_option_and_both_spellings_of_a_flag(runner):
    res = runner.invoke(group, ["estimate", "--world", "w.txt", "--image", "A", "--image", "B"])
    assert res.exit_code == 2 and "option --image given more than once" in res.stderr
    res = runner.invoke(group, ["estimate", "rig.txt", "--refine", "--no-refine"])
    assert res.exit_code == 2 and "--refine/--no-refine given more than once" in res.stderr
    res = runner.invoke(group, ["estimate", "rig.txt", "--image-size", "1x1"])  # not an option of estimate
    assert res.exit_code == 2 and "No such option" in res.stderr


def test_repeatable_options_may_repeat(runner, tmp_path):
    # --corners is multiple=True: two given, both used (the error is about the missing files, exit 1)
    res = runner.invoke(group, ["calibrate", "--corners", str(tmp_path / "a.txt"), "--corners",
                                str(tmp_path / "b.txt"), "--model-points", str(tmp_path / "m.txt"),
                                "--image-size", "20x20"])
    assert res.exit_code == 1 and "not found" in res.stderr, res.stderr
