"""The comparison itself: it must catch a moved number, a missing key, a changed string, a changed length."""

from __future__ import annotations

from .harness import compare, diff_table, flatten, parse_stdout, tolerance_for

TOL = {"default": {"abs": 1e-9, "rel": 1e-6},
       "ignore": ["*.created"],
       "cases": {"c": {"default": {"rel": 1e-3}, "keys": {"se.*": {"abs": 0.5, "rel": 0}}}}}


def test_flatten_keys_and_lengths():
    flat = flatten({"a": {"b": [1.0, 2.0]}, "s": "x"})
    assert flat == {"a.b[#]": 2, "a.b[0]": 1.0, "a.b[1]": 2.0, "s": "x"}


def test_tolerance_lookup_order():
    assert tolerance_for("other", "k", TOL) == {"abs": 1e-9, "rel": 1e-6}
    assert tolerance_for("c", "k", TOL) == {"abs": 1e-9, "rel": 1e-3}
    assert tolerance_for("c", "se.fx", TOL) == {"abs": 0.5, "rel": 0}
    assert tolerance_for("c", "p.created", TOL) == {"ignore": True}


def test_compare_catches_each_kind_of_change():
    golden = {"fx": 1000.0, "m": [[1.0, 2.0]], "name": "dlt", "ok": True, "se": {"fx": 1.0}, "p": {"created": "t1"}}
    same = {"fx": 1000.0 + 1e-7, "m": [[1.0, 2.0]], "name": "dlt", "ok": True, "se": {"fx": 1.4},
            "p": {"created": "t2"}, "new_key": 3}
    assert compare("c", golden, same, tolerances=TOL) == []
    moved = dict(same, fx=1002.0, m=[[1.0, 2.0, 3.0]], name="pinv", ok=False, se={"fx": 1.6})
    del moved["p"]
    bad = {m.key: m for m in compare("c", golden, moved, tolerances=TOL)}
    assert set(bad) == {"fx", "m[0][#]", "name", "ok", "se.fx"}
    assert abs(bad["fx"].diff - 2.0) < 1e-12 and abs(bad["fx"].tol - 1.0) < 1e-12
    text = diff_table("c", list(bad.values()))
    assert "fx" in text and "1002" in text and "|diff|" in text


def test_compare_reports_missing_key():
    bad = compare("other", {"a": 1.0, "b": 2.0}, {"a": 1.0}, tolerances=TOL)
    assert [(m.key, m.got) for m in bad] == [("b", "<missing>")]


def test_text_output_is_compared_token_by_token():
    g = parse_stdout("focal 1000.0 px\nzoom 2\n")
    n = parse_stdout("focal 1000.5 px\nzoom 2\n")
    bad = compare("other", g, n, tolerances=TOL)
    assert [m.key for m in bad] == ["text[0][1]"]


def test_every_command_has_a_regression_case():
    """A command added to the CLI without a golden is caught here (add a Case, then regenerate)."""
    import click

    from ptzcal.cli.main import COMMANDS, cli

    from .cases import CASES

    ctx = click.Context(cli)
    covered = {tuple(c.argv[:2]) for c in CASES} | {(c.argv[0],) for c in CASES}
    missing = []
    for name in COMMANDS:
        cmd = cli.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            sub = cmd.list_commands(click.Context(cmd))
            missing += [f"{name} {s}" for s in sub if (name, s) not in covered]
        elif (name,) not in covered:
            missing.append(name)
    assert not missing, f"commands without a regression case in tests/regression/cases.py: {missing}"
