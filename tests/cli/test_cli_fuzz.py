"""Random files into every command that reads one (hypothesis, through click's CliRunner).

For each input slot of each command (the positional file, ``--intrinsics``, ``--matches``, ``--pixels``,
``--pairs``, ``--corners``, ``--commands``, images, standard input ...) the slot gets random bytes,
random text, a random numeric table or random YAML (with the keys ptzcal's readers look for), the other
inputs being valid. Whatever the content: exit code 0, 1 or 2; no traceback and no "internal error";
stderr is one ``ptzcal: error:`` line on exit 1; after a failed run the folder holds only the inputs,
unchanged. Bounded by the hypothesis profile (a third of its examples per slot: 20 in "ci").
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.cli import bad_inputs as b
from tests.cli.test_bad_inputs import _time_limit, snapshot


@dataclass(frozen=True)
class Slot:
    """``argv`` with ``{f}`` where the fuzzed file goes (``-`` for standard input), ``make`` for the other inputs."""

    name: str
    argv: tuple[str, ...]
    make: b.Make = b.files()
    suffix: str = ".txt"


CORNERS = ("--corners", "v1.txt", "--corners", "v2.txt", "--corners", "v3.txt")
SLOTS = [
    Slot("estimate POINTS", ("estimate", "{f}", "-o", "out.yaml")),
    Slot("estimate stdin", ("estimate", "-", "-o", "out.yaml")),
    Slot("estimate --world", ("estimate", "--world", "{f}", "--image", "image.txt", "-o", "out.yaml"),
         b.table("image.txt", b._rig().image)),
    Slot("decompose MATRIX", ("decompose", "{f}", "-o", "out.yaml")),
    Slot("decompose --points", ("decompose", "P.txt", "--points", "{f}", "-o", "out.yaml"),
         b.matrix_text("P.txt", b._rig().P)),
    Slot("pan --matches", ("pan", "--matches", "{f}", "--focal", "300", "--image-size", "200x200", "-o",
                           "out.yaml")),
    Slot("pan --intrinsics", ("pan", "--matches", "m.txt", "--intrinsics", "{f}", "-o", "out.yaml"), b.matches()),
    Slot("pan IMAGE", ("pan", "{f}", "b.png", "--focal", "300", "-o", "out.yaml"), b.image("b.png", b.texture),
         ".png"),
    Slot("center --intrinsics", ("center", "10", "20", "--intrinsics", "{f}", "-o", "out.yaml")),
    Slot("center --pixels", ("center", "--pixels", "{f}", "--intrinsics", "cam.yaml", "-o", "out.yaml"), b.cam()),
    Slot("predict --intrinsics", ("predict", "10", "20", "--intrinsics", "{f}", "--from", "0", "0", "--to", "5", "0",
                                  "-o", "out.yaml")),
    Slot("predict --pixels", ("predict", "--pixels", "{f}", "--intrinsics", "cam.yaml", "--from", "0", "0", "--to",
                              "5", "0", "-o", "out.yaml"), b.cam()),
    Slot("export CAMERA", ("export", "{f}", "--format", "ros", "-o", "out.yaml")),
    Slot("model init SOURCE", ("model", "init", "{f}", "-o", "out.yaml")),
    Slot("model add-zoom MODEL", ("model", "add-zoom", "{f}", "cam.yaml", "--zoom", "0.5", "-o", "out.yaml"), b.cam()),
    Slot("model add-zoom RESULT", ("model", "add-zoom", "model.yaml", "{f}", "--zoom", "0.5", "-o", "out.yaml"),
         b.model()),
    Slot("model fit-units MODEL", ("model", "fit-units", "{f}", "--axis", "pan", "--pairs", "pairs.txt", "-o",
                                   "out.yaml"), b.text("pairs.txt", "0.1 17\n0.2 34\n0.3 51.1\n")),
    Slot("model fit-units --pairs", ("model", "fit-units", "model.yaml", "--axis", "tilt", "--pairs", "{f}", "-o",
                                     "out.yaml"), b.model()),
    Slot("model fit-units --result", ("model", "fit-units", "model.yaml", "--axis", "pan", "--result", "{f}",
                                      "--device", "0.1", "--reference-device", "0", "-o", "out.yaml"), b.model()),
    Slot("model show", ("model", "show", "{f}")),
    Slot("calibrate --corners", ("calibrate", "--corners", "{f}", *CORNERS[2:], "--model-points", "target.txt",
                                 "--image-size", "200x200", "--dist-model", "k1k2", "-o", "out.yaml"), b.corners()),
    Slot("calibrate --model-points", ("calibrate", *CORNERS, "--model-points", "{f}", "--image-size", "200x200",
                                      "--dist-model", "k1k2", "-o", "out.yaml"), b.corners()),
    Slot("calibrate --model", ("calibrate", *CORNERS, "--model-points", "target.txt", "--image-size", "200x200",
                               "--dist-model", "k1k2", "--zoom", "0.5", "--model", "{f}", "-o", "out.yaml"),
         b.corners()),
    Slot("calibrate IMAGE", ("calibrate", "{f}", "c2.png", "--chessboard", "9x6", "-o", "out.yaml"),
         b.flat_png("c2.png"), ".png"),
    Slot("synth sweep --commands", ("synth", "sweep", "--commands", "{f}", "--points", "8", "-o", "out.yaml")),
    Slot("synth sweep --trajectory", ("synth", "sweep", "--trajectory", "{f}", "--frames", "3", "--points", "8",
                                      "-o", "out.yaml")),
    Slot("synth sweep --model", ("synth", "sweep", "--model", "{f}", "--frames", "3", "--points", "8", "-o",
                                 "out.yaml")),
    Slot("synth pair IMAGE", ("synth", "pair", "{f}", "--pan", "3", "--focal", "300", "-o", "v2.png"), suffix=".png"),
]

# ----- contents

KEYS = ["camera_matrix", "projection_matrix", "points_centroid", "world", "image", "intrinsics", "fx", "fy", "ox",
        "oy", "skew", "image_width", "image_height", "distortion", "model", "coefficients", "ptz", "pan", "tilt",
        "zoom", "scale_deg_per_unit", "offset_deg", "direction", "range", "ptzcal_model", "camera_name",
        "distortion_model", "distortion_coefficients", "rows", "cols", "data", "dt", "focal_px", "principal_point",
        "pan_deg", "tilt_deg", "standard_errors", "M1", "D1", "rectification_matrix"]
numbers = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, -1, 0.5, 300.0, 1e308, -1e-308, 2**63]))
scalars = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                      st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=6),
                                                                      inner, max_size=6)), max_leaves=40)
mapping = st.dictionaries(st.sampled_from(KEYS), values, min_size=1, max_size=8)


def _yaml(value, flow: bool) -> str:
    return yaml.safe_dump(value, allow_unicode=True, default_flow_style=flow)


def _table(rows) -> str:
    return "".join(" ".join(repr(v) for v in row) + "\n" for row in rows)


def _opencv(data, rows, cols) -> str:
    return ("%YAML:1.0\n---\nimage_width: 200\nimage_height: 200\ncamera_matrix: !!opencv-matrix\n"
            f"   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {', '.join(repr(v) for v in data)} ]\n")


contents = st.one_of(
    st.binary(max_size=3000),
    st.text(max_size=400).map(str.encode),
    st.lists(st.lists(numbers, min_size=1, max_size=6), min_size=1, max_size=40).map(_table).map(str.encode),
    st.builds(_yaml, mapping, st.booleans()).map(str.encode),
    st.builds(_yaml, values, st.booleans()).map(str.encode),
    st.builds(_opencv, st.lists(numbers, max_size=12), st.integers(-1, 4), st.integers(-1, 4)).map(str.encode),
)


@contextlib.contextmanager
def _chdir(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


@pytest.mark.parametrize("slot", SLOTS, ids=[s.name for s in SLOTS])
# A third of the profile's examples per slot (ci: 20, long: 666): with 28 slots the full count would be 1700
# CLI runs (35 s) in the ci profile. runner and cli are stateless, so sharing them between examples is fine.
@settings(deadline=None, max_examples=max(10, settings.default.max_examples // 3),
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=contents)
def test_random_file_never_crashes(slot: Slot, data: bytes, runner, cli):
    with tempfile.TemporaryDirectory(prefix="ptzcal-fuzz-") as tmp:
        folder = Path(tmp)
        slot.make(folder)
        name = "fuzz" + slot.suffix
        stdin = None
        if "-" in slot.argv:
            stdin = data
        else:
            (folder / name).write_bytes(data)
        argv = [name if a == "{f}" else a for a in slot.argv]
        before = snapshot(folder)
        with _chdir(folder), _time_limit(30):
            res = runner.invoke(cli, argv, input=stdin, prog_name="ptzcal")
        if res.exception is not None and not isinstance(res.exception, SystemExit):
            raise AssertionError(f"exception escaped the CLI: {res.exception!r}") from res.exception
        err = res.stderr
        assert res.exit_code in (0, 1, 2), (res.exit_code, err)
        assert "Traceback" not in err and "internal error" not in err, err
        after = snapshot(folder)
        assert {k: after.get(k) for k in before} == before, "an input was changed"
        if res.exit_code != 0:
            assert sorted(after) == sorted(before), f"a failed run left {sorted(set(after) - set(before))}"
        if res.exit_code == 1:  # one error line (warnings given before the error may follow it)
            lines = err.splitlines()
            assert sum(ln.startswith("ptzcal: error: ") for ln in lines) == 1, err
            assert all(ln.startswith(("ptzcal: error: ", "ptzcal: warning: ")) for ln in lines), err
