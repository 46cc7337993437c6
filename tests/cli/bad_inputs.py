"""Every bad input named in issues 2..7, one record each: how to make it, the command line, what the user gets.

:mod:`tests.cli.test_bad_inputs` runs each record through click's CliRunner and as a subprocess
(``python -m ptzcal``) and checks the exit code, the one stderr line, that no output file is left
behind and that the inputs are unchanged. ``python -m tests.cli.bad_inputs`` prints the table as
Markdown: docs/errors.md holds exactly that text between the ``bad-inputs`` markers (a test checks
it; the issue numbers stay here, the page does not show them).

Each record's ``make`` writes its input files into a folder (the command runs with that folder as
its working directory, so ``argv`` names files relative to it). Inputs are small and synthetic
(:mod:`ptzcal.synth`, 200x200 numpy textures) so that the whole table runs in seconds.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from tests.camera_texts import ros_camera_info

Make = Callable[[Path], None]


@dataclass(frozen=True)
class Case:
    """One bad input: ``argv`` (without ``ptzcal``) run in a folder made by ``make``.

    ``exit_code`` 1: stderr is exactly one line ``ptzcal: error: ...`` matching the regex ``stderr``;
    2: click's usage message whose ``Error:`` line matches it; 0: the run succeeds and every stderr
    line is a ``ptzcal: warning:`` line, one of them matching ``stderr`` (empty: no stderr at all).
    ``outputs``: files a successful run writes; ``rewrites``: inputs it may rewrite (a model edited in
    place). ``warnings_key``: the warning is also in the output file's ``warnings`` list.
    ``patch`` sets ``module:attribute`` to a value in the ptzcal process before the command runs;
    ``env`` adds environment variables; ``stdin`` is fed to standard input. ``xfail``: the reason the
    case is known to fail (a bug reported, not fixed here).
    """

    name: str
    issue: int
    make: Make
    argv: tuple[str, ...]
    exit_code: int
    stderr: str
    gets: str
    outputs: tuple[str, ...] = ()
    rewrites: tuple[str, ...] = ()
    warnings_key: bool = False
    patch: dict = field(default_factory=dict)
    env: dict = field(default_factory=dict)
    stdin: bytes | None = None
    xfail: str | None = None

    @property
    def command(self) -> str:
        """The command line as a user types it (for the table)."""
        env = [f"{k}={_quote(v)}" for k, v in self.env.items()]
        return " ".join([*env, "ptzcal", *(_quote(a) for a in self.argv)])


def _quote(arg: str) -> str:
    long = re.fullmatch(r"(\w)\1{59,}([\w.]*)", arg)  # a run of one letter (a name at a length limit)
    if long:
        return f"$(printf '{long.group(1)}%.0s' {{1..{len(arg) - len(long.group(2))}}}){long.group(2)}"
    return arg if re.fullmatch(r"[\w./:,=+-]+", arg) else f"'{arg}'"


# --------------------------------------------------------------------------------------------------
# input writers: each returns a function of the folder; files(...) runs several


def files(*writers: Make) -> Make:
    def make(folder: Path) -> None:
        for w in writers:
            w(folder)
    return make


def text(name: str, content: str) -> Make:
    def make(folder: Path) -> None:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(content, encoding="utf-8")
    return make


def raw(name: str, content: bytes) -> Make:
    def make(folder: Path) -> None:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(content)
    return make


def directory(name: str) -> Make:
    def make(folder: Path) -> None:
        (folder / name).mkdir(parents=True, exist_ok=True)
    return make


def random_bytes(name: str, n: int = 4096, seed: int = 7) -> Make:
    """Bytes that are neither UTF-8 text nor an image (a deterministic draw)."""
    return raw(name, np.random.default_rng(seed).bytes(n))


def table(name: str, rows, header: str | None = None) -> Make:
    rows = np.asarray(rows, dtype=np.float64)
    lines = ([header] if header else []) + [" ".join(f"{v:.10g}" for v in r) for r in rows]
    return text(name, "\n".join(lines) + "\n")


@cache
def _rig(n_points: int = 20, a34_zero: bool = False):
    from ptzcal.synth.rig import make_rig

    return make_rig(2024, n_points=n_points, noise_px=0.3, a34_zero=a34_zero)


def _project(P, world):
    x = np.c_[world, np.ones(len(world))] @ P.T
    return x[:, :2] / x[:, 2:]


def rig(name: str = "rig.txt", n_points: int = 20, edit: Callable | None = None, a34_zero: bool = False) -> Make:
    """A synthetic rig (``X Y Z u v`` rows, header); ``edit(world, image)`` returns the rows to write instead."""
    r = _rig(n_points, a34_zero)
    world, image = r.world.copy(), r.image.copy()
    if edit is not None:
        world, image = edit(world, image)
    return table(name, np.c_[world, image], header="X Y Z u v")


def _coplanar(world, image):
    w = world.copy()
    w[:, 2] = 0.0
    return w, _project(_rig().P, w)


def _collinear(world, image):
    t = np.linspace(0.0, 1.0, len(world))
    w = np.c_[t, 0.5 * t, 0.25 * t]
    return w, _project(_rig().P, w)


def _with(row, col, value):
    def edit(world, image):
        m = np.c_[world, image]
        m[row, col] = value
        return m[:, :3], m[:, 3:]
    return edit


def _duplicates(world, image):
    w, i = world.copy(), image.copy()
    w[10:] = w[0]
    i[10:] = i[0]
    return w, i


@cache
def _skewed_P():
    from ptzcal.synth.rig import make_rig

    return make_rig(2024, n_points=20, noise_px=0.3, skew=40.0).P


def matrix_text(name: str, M) -> Make:
    return table(name, np.asarray(M, dtype=np.float64))


CAM_YAML = "image_width: 200\nimage_height: 200\nintrinsics: {{fx: {fx}, fy: {fy}, ox: 99.5, oy: 99.5, skew: 0.0}}\n"


def cam(name: str = "cam.yaml", fx="300.0", fy=None) -> Make:
    """A camera file like decompose's output: a 200x200 camera with fx = fy = 300 unless given."""
    return text(name, CAM_YAML.format(fx=fx, fy=fx if fy is None else fy))


OPENCV_YAML = """%YAML:1.0
---
image_width: 200
image_height: 200
camera_matrix: !!opencv-matrix
   rows: {rows}
   cols: 3
   dt: d
   data: [ {data} ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
"""


def opencv(name: str = "cv.yaml", rows: int = 3, data: str = "300., 0., 99.5, 0., 300., 99.5, 0., 0., 1.",
           tag: str | None = None) -> Make:
    body = OPENCV_YAML.format(rows=rows, data=data)
    if tag is not None:
        body = body.replace("!!opencv-matrix", tag, 1)
    return text(name, body)




def ros(name: str = "ros.yaml", data: str = "300, 0, 99.5, 0, 300, 99.5, 0, 0, 1") -> Make:
    return text(name, ros_camera_info(200, 200, "cam", data, "0, 0, 0, 0, 0",
                                      "300, 0, 99.5, 0, 0, 300, 99.5, 0, 0, 0, 1, 0"))


MODEL_YAML = """ptzcal_model: 1
camera_name: bad-inputs
image_width: 200
image_height: 200
intrinsics: {{fx: {fx}, fy: 300.0, ox: 99.5, oy: 99.5, skew: 0.0}}
ptz:
  pan: {{scale_deg_per_unit: 170.0, offset_deg: 0.0, direction: 1, range: [-1.0, 1.0]}}
  tilt: {{scale_deg_per_unit: 45.0, offset_deg: -45.0, direction: 1, range: [-1.0, 1.0]}}
  zoom:
  - {{zoom: 0.0, fx: {fx}, fy: 300.0, ox: 99.5, oy: 99.5, skew: 0.0}}
  - {{zoom: 1.0, fx: 900.0, fy: 900.0, ox: 99.5, oy: 99.5, skew: 0.0}}
"""


def model(name: str = "model.yaml", fx="300.0", replace: tuple[str, str] | None = None) -> Make:
    """A PTZ model file: 200x200, pan/tilt device mappings, a zoom table 0..1; ``replace`` edits its text."""
    body = MODEL_YAML.format(fx=fx)
    if replace is not None:
        assert replace[0] in body, replace
        body = body.replace(*replace)
    return text(name, body)


# ----- images


@cache
def texture(size: int = 200, seed: int = 1) -> np.ndarray:
    """A blurred-noise gray texture, size x size uint8: plenty of SIFT features."""
    import cv2

    img = np.random.default_rng(seed).uniform(0, 255, (size, size)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 2.0)
    return cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def image(name: str, array_fn: Callable[[], np.ndarray]) -> Make:
    def make(folder: Path) -> None:
        import cv2

        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        assert cv2.imwrite(str(folder / name), array_fn()), name
    return make


def _view2(pan_deg: float = 3.0, tilt_deg: float = 0.0):
    from ptzcal.synth.pair import render_pair

    def fn():
        return render_pair(texture(), np.radians(pan_deg), np.radians(tilt_deg), 300.0)[0]
    return fn


def pair(a: str = "a.png", b: str = "b.png", pan_deg: float = 3.0, tilt_deg: float = 0.0) -> Make:
    """View 1 (the texture) and view 2 after the head panned ``pan_deg`` (f = 300 px)."""
    return files(image(a, texture), image(b, _view2(pan_deg, tilt_deg)))


def _gray16():
    return texture().astype(np.uint16) * 200 + 1000


def _colour():
    t = texture()
    return np.dstack([t, 255 - t, t // 2])


def _rgba():
    return np.dstack([_colour(), np.full(texture().shape, 255, np.uint8)])


def truncated_png(name: str) -> Make:
    def make(folder: Path) -> None:
        import cv2

        ok, buf = cv2.imencode(".png", texture())
        assert ok
        (folder / name).write_bytes(buf.tobytes()[: len(buf) // 3])
    return make


def flat_png(name: str, value: int = 128) -> Make:
    return image(name, lambda: np.full((200, 200), value, np.uint8))


def _corner_views():
    """A 7x5 planar target (unit squares) seen in 3 views by a 200x200, f = 300 camera: (model (35, 2), views)."""
    import cv2

    model = np.c_[np.arange(35) % 7, np.arange(35) // 7].astype(np.float64)
    K = np.array([[300.0, 0, 99.5], [0, 300.0, 99.5], [0, 0, 1]])
    views = []
    for rvec in ([0.3, 0.1, 0.05], [-0.2, 0.35, -0.1], [0.1, -0.3, 0.2]):
        x, _ = cv2.projectPoints(np.c_[model - [3, 2], np.zeros(35)], np.array(rvec), np.array([0.0, 0.0, 15.0]),
                                 K, None)
        views.append(x.reshape(-1, 2) + np.random.default_rng(len(views)).normal(0, 0.05, (35, 2)))
    return model, views


def corners() -> Make:
    """``target.txt`` (rows x y) and ``v1.txt`` .. ``v3.txt`` (rows u v): a corner-file calibration set."""
    model, views = _corner_views()
    return files(table("target.txt", model), *(table(f"v{k}.txt", v) for k, v in enumerate(views, start=1)))


CORNER_ARGS = ("calibrate", "--corners", "v1.txt", "--corners", "v2.txt", "--corners", "v3.txt", "--model-points",
               "target.txt", "--image-size", "200x200", "--dist-model", "k1k2")


# ----- matches (rows u1 v1 u2 v2)


def _rotation_matches(pan_deg=3.0, n=60, seed=3, pts1=None):
    from ptzcal.geometry.camera import Intrinsics
    from ptzcal.geometry.homography import rotation_homography, transfer
    from ptzcal.geometry.rotations import relative_rotation

    K = Intrinsics(fx=300.0, fy=300.0, ox=99.5, oy=99.5).K
    rng = np.random.default_rng(seed)
    x1 = rng.uniform(10, 190, (n, 2)) if pts1 is None else pts1
    x2 = transfer(rotation_homography(K, relative_rotation(0, 0, np.radians(pan_deg), 0.0)), x1)
    return x1, x2 + rng.normal(0, 0.1, x2.shape)


def matches(name: str = "m.txt", kind: str = "rotation", n: int = 60) -> Make:
    """Matched pixels of a 200x200, f = 300 camera: ``rotation`` (3 deg pan), ``translation`` (the camera moved
    1 m sideways before a scene 2..6 m away), ``close`` (a head pivoting 0.3 m behind its optical centre with
    the scene 0.2..2 m away), ``line`` (all matches on one image line), ``still`` (no rotation at all)."""
    rng = np.random.default_rng(5)
    if kind == "rotation":
        x1, x2 = _rotation_matches(n=n)
    elif kind == "line":
        u = np.linspace(10, 190, n)
        x1, x2 = _rotation_matches(pts1=np.c_[u, 0.3 * u + 40])
    elif kind == "still":
        x1 = rng.uniform(10, 190, (n, 2))
        x2 = x1 + rng.normal(0, 0.1, x1.shape)
    else:
        far = kind == "translation"
        depth = rng.uniform(2, 6, n) if far else rng.uniform(0.2, 2.0, n)
        x1 = rng.uniform(10, 190, (n, 2))
        X = np.c_[(x1 - 99.5) / 300.0 * depth[:, None], depth]
        if far:
            X2 = X - [1.0, 0.0, 0.0]
        else:  # pan 10 deg about a pivot 0.3 m behind the optical centre
            a = np.radians(10.0)
            R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])
            pivot = np.array([0.0, 0.0, -0.3])
            X2 = (X - pivot) @ R.T + pivot
        x2 = 300.0 * X2[:, :2] / X2[:, 2:] + 99.5
    return table(name, np.c_[x1, x2], header="u1 v1 u2 v2")


# ----- YAML attacks


PYTHON_TAG = "camera_matrix: !!python/object/apply:os.system ['echo pwned > pwned.txt']\n"


def alias_bomb(levels: int = 9, fanout: int = 9) -> str:
    """The billion-laughs document: ``levels`` levels of ``fanout`` aliases each (9^9 = 387 million leaves)."""
    lines = ['a0: &a0 ["lol"]']
    for k in range(1, levels + 1):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * fanout) + "]")
    lines.append(f"camera_matrix: *a{levels}")
    return "\n".join(lines) + "\n"


def big_yaml(n_rows: int = 400) -> str:
    """A valid estimate input of a few tens of kB (bigger than the cap the test patches in)."""
    r = _rig()
    world = np.tile(r.world, (n_rows // len(r.world) + 1, 1))[:n_rows]
    image = np.tile(r.image, (n_rows // len(r.image) + 1, 1))[:n_rows]
    return "world:\n" + "".join(f"- [{a!r}, {b!r}, {c!r}]\n" for a, b, c in world) + "image:\n" + "".join(
        f"- [{a!r}, {b!r}]\n" for a, b in image)


# --------------------------------------------------------------------------------------------------
# the table

E = 1  # exit code: the data cannot give an answer
U = 2  # exit code: usage error (click)
OK = 0

RIG = rig()
CAM = cam()
MODEL = model()
MATCH = matches()
PAIR = pair()


def _cases() -> list[Case]:
    c: list[Case] = []
    add = c.append

    # ---------------- estimate (issue 2)
    add(Case("fewer than 6 points", 2, rig(n_points=20, edit=lambda w, i: (w[:5], i[:5])),
             ("estimate", "rig.txt", "-o", "out.yaml"), E, r"rig\.txt: .*N >= 6, got \(5, ",
             "names the file and says at least 6 points are needed, got 5"))
    add(Case("coplanar points", 2, rig(edit=_coplanar), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt: .*coplanar", "refused as coplanar (a plane does not determine the 3x4 matrix)"))
    add(Case("collinear points", 2, rig(edit=_collinear), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt: .*collinear", "refused as collinear"))
    add(Case("NaN in a point file", 2, rig(edit=_with(3, 1, np.nan)), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt:5: .*non-finite value .nan.", "names the file and the point with the NaN"))
    add(Case("inf in a point file", 2, rig(edit=_with(4, 3, np.inf)), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt:6: .*non-finite value .inf.", "names the file and the point with the inf"))
    add(Case("stray NaN in a YAML point list", 7,
             text("pts.yaml", "world: [[0,0,1],[1,0,0],[0,1,0],[1,1,0],[0,1,1],[1,0,1],[.5,.5,0]]\n"
                              "image: [[1,2],[3,4],[5,6],[7,8],[9,.nan],[11,12],[13,14]]\n"),
             ("estimate", "pts.yaml", "-o", "out.yaml"), E, r"pts\.yaml: .*(NaN|non-finite|not finite)",
             "names the file and the key with the NaN"))
    add(Case("mismatched point counts", 2,
             files(table("world.txt", _rig().world), table("image.txt", _rig().image[:-1])),
             ("estimate", "--world", "world.txt", "--image", "image.txt", "-o", "out.yaml"), E,
             r"20.*19|19.*20", "says the two files hold 20 and 19 points"))
    add(Case("duplicate points", 2, rig(edit=_duplicates), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt: .*duplicate", "refused: the same point given more than once"))
    add(Case("non-numeric cell", 2, text("rig.txt", "X Y Z u v\n0 0 1 10 20\n0 1 abc 30 40\n"),
             ("estimate", "rig.txt", "-o", "out.yaml"), E, r"rig\.txt:3: not a number: 'abc'",
             "names the file, line 3 and the cell"))
    add(Case("ragged rows", 2, text("rig.txt", "0 0 1 10 20\n0 1 1 30\n"), ("estimate", "rig.txt", "-o", "out.yaml"),
             E, r"rig\.txt:2: expected 5 columns", "names the file and line 2: 5 columns expected"))
    add(Case("empty point file", 2, text("rig.txt", ""), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt: no numeric rows", "says the file holds no numeric rows"))
    add(Case("missing point file", 2, files(), ("estimate", "nothere.txt", "-o", "out.yaml"), E,
             r"nothere\.txt: file not found", "says the file was not found"))
    add(Case("a folder as point file", 2, directory("rig.txt"), ("estimate", "rig.txt", "-o", "out.yaml"), U,
             r"'rig\.txt' is a directory", "usage error: the file is a directory"))
    add(Case("random bytes as point file", 7, random_bytes("rig.txt"), ("estimate", "rig.txt", "-o", "out.yaml"), E,
             r"rig\.txt: not a text file", "says the file is not text"))
    add(Case("random bytes on stdin", 7, files(), ("estimate", "-", "-o", "out.yaml"), E,
             r"<stdin>: not a text file", "says standard input is not text",
             stdin=np.random.default_rng(1).bytes(2048)))
    add(Case("YAML with a Python tag", 7, text("pts.yaml", PYTHON_TAG), ("estimate", "pts.yaml", "-o", "out.yaml"),
             E, r"pts\.yaml:1: cannot parse YAML", "refused by the safe loader (nothing is executed)"))
    add(Case("YAML alias bomb", 7, text("pts.yaml", alias_bomb()), ("estimate", "pts.yaml", "-o", "out.yaml"), E,
             r"pts\.yaml: .*alias", "refused at once: too many aliases (no memory blow-up)"))
    add(Case("YAML document above the size cap", 7, text("pts.yaml", big_yaml()),
             ("estimate", "pts.yaml", "-o", "out.yaml"), E, r"pts\.yaml: .*larger than",
             "refused before parsing: larger than the cap (ptzcal.io.text.MAX_YAML_BYTES, 64 MiB; patched to 4 kB "
             "here)",
             patch={"ptzcal.io.text:MAX_YAML_BYTES": 4096}))
    add(Case("-o into a missing folder", 7, RIG, ("estimate", "rig.txt", "-o", "missing/out.yaml"), E,
             r"cannot write missing/out\.yaml: folder missing does not exist", "says the output folder does not exist"))
    add(Case("-o into a missing folder, bad input too", 7, rig(edit=_coplanar),
             ("estimate", "rig.txt", "-o", "missing/out.yaml"), E, r"folder missing does not exist",
             "the missing folder is reported first: it is checked before any input is read"))
    add(Case("-o naming the input file", 7, RIG, ("estimate", "rig.txt", "-o", "rig.txt"), E,
             r"overwrite.*rig\.txt|rig\.txt.*overwrite", "refuses to overwrite its input; the input is unchanged"))
    add(Case("no input given", 2, files(), ("estimate",), U, r"no input",
             "usage error: give POINTS or --world/--image"))
    add(Case("pinv with the world origin on the principal plane", 2, rig(a34_zero=True),
             ("estimate", "rig.txt", "--method", "pinv", "-o", "out.yaml"), OK, r"pinv fixes a34 = 1.*--method dlt",
             "succeeds; a warning line on stderr and in the output's warnings list says pinv is unreliable here",
             outputs=("out.yaml",), warnings_key=True))

    # ---------------- decompose (issue 2)
    good_M = _rig().P
    add(Case("matrix of the wrong shape", 2, matrix_text("P.txt", good_M[:, :3]),
             ("decompose", "P.txt", "-o", "out.yaml"), E, r"P\.txt:1: expected 4 columns, got 3",
             "names the file and line: 4 columns expected, got 3"))
    add(Case("matrix of rank 2", 2, matrix_text("P.txt", np.r_[good_M[:2], [good_M[0] + good_M[1]]]),
             ("decompose", "P.txt", "-o", "out.yaml"), E, r"P\.txt: .*(rank|singular|degenerate)",
             "refused: the matrix has rank < 3 (no camera)"))
    add(Case("all-zero matrix", 2, matrix_text("P.txt", np.zeros((3, 4))), ("decompose", "P.txt", "-o", "out.yaml"),
             E, r"P\.txt: .*(zero|rank|singular)", "refused: not a camera matrix"))
    add(Case("NaN in a matrix", 2, matrix_text("P.txt", np.where(np.eye(3, 4) > 0, np.nan, good_M)),
             ("decompose", "P.txt", "-o", "out.yaml"), E, r"P\.txt(:1)?: .*non-finite",
             "names the file and the NaN"))
    add(Case("YAML without camera_matrix", 2, text("est.yaml", "method: dlt\nrms_px: 0.3\n"),
             ("decompose", "est.yaml", "-o", "out.yaml"), E, r"est\.yaml: .*camera_matrix",
             "names the file and the missing key camera_matrix"))
    add(Case("non-numeric camera_matrix", 5,
             text("est.yaml", "camera_matrix: [[1, 0, 0, 0], [0, 1, 0, x], [0, 0, 1, 5]]\n"),
             ("decompose", "est.yaml", "-o", "out.yaml"), E, r"est\.yaml: key 'camera_matrix': .*number",
             "names the file and the key: numbers only"))
    add(Case("random bytes as matrix file", 7, random_bytes("P.txt"), ("decompose", "P.txt", "-o", "out.yaml"), E,
             r"P\.txt: not a text file", "says the file is not text"))
    add(Case("decompose -o naming the input file", 7, matrix_text("P.txt", good_M),
             ("decompose", "P.txt", "-o", "P.txt"), E, r"overwrite.*P\.txt|P\.txt.*overwrite",
             "refuses to overwrite its input"))
    add(Case("origin on the principal plane, no points", 2, matrix_text("P.txt", _rig(a34_zero=True).P),
             ("decompose", "P.txt", "-o", "out.yaml"), OK, r"principal plane and no points were given",
             "succeeds; a warning (stderr and the output's warnings list) says the sign was chosen by handedness "
             "and to pass the points", outputs=("out.yaml",), warnings_key=True))
    add(Case("skewed matrix through the Trucco steps", 2, matrix_text("P.txt", _skewed_P()),
             ("decompose", "P.txt", "-o", "out.yaml"), OK, r"from orthonormal.*use method 'rq'",
             "succeeds; a warning (stderr and the output's warnings list) says the matrix has skew: use --method rq",
             outputs=("out.yaml",), warnings_key=True))
    add(Case("--points of the wrong width", 2, files(matrix_text("P.txt", good_M), text("pts.txt", "1 2\n3 4\n")),
             ("decompose", "P.txt", "--points", "pts.txt", "-o", "out.yaml"), E, r"pts\.txt.*3",
             "names the points file: rows X Y Z expected"))

    # ---------------- pan (issue 3, 7)
    add(Case("a translating camera", 3, matches(kind="translation"),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt: rotation model leaves .* px RMS .*: the camera moved, or the scene is too close",
             "refused: the rotation model leaves N px RMS, the camera moved or the scene is too close"))
    add(Case("a scene too close to the pivot", 3, matches(kind="close"),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt: .*rotation model leaves .*too close", "refused like a moving camera (no wrong angle)"))
    add(Case("too few matches in a file", 3, matches(n=5),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt: need at least 8 matches.*got 5", "says at least 8 matches are needed, got 5"))
    add(Case("images with nothing in common", 3,
             files(image("a.png", texture), image("b.png", lambda: texture(seed=9))),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"a\.png: .*(match|inlier)",
             "refused: too few matches / inliers between the images"))
    add(Case("featureless images", 3, files(flat_png("a.png"), flat_png("b.png")),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E,
             r"a\.png: .*(feature|keypoint|match)", "says no features were found"))
    add(Case("identical images with a known focal", 3, image("a.png", texture),
             ("pan", "a.png", "a.png", "--focal", "300", "-o", "out.yaml"), OK, r"^$",
             "the right zero answer: pan 0, tilt 0", outputs=("out.yaml",)))
    add(Case("zero rotation for self-calibration", 7, image("a.png", texture),
             ("pan", "a.png", "a.png", "-o", "out.yaml"), E, r"too small.*--focal",
             "refused: the focal length is not observable without rotation; give --focal"))
    add(Case("zero rotation in a match file", 7, matches(kind="still"),
             ("pan", "--matches", "m.txt", "--image-size", "200x200", "-o", "out.yaml"), E, r"too small.*--focal",
             "refused like identical images: give --focal"))
    add(Case("all matches on a line", 7, matches(kind="line"),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt: .*(line|collinear|degenerate)", "refused: matches on one line do not determine the homography"))
    add(Case("NaN in a match file", 7, text("m.txt", "1 2 3 4\n" * 7 + "1 2 nan 4\n" + "5 6 7 8\n" * 4),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt(:8)?: .*non-finite", "names the file and the bad match"))
    add(Case("random bytes as match file", 7, random_bytes("m.txt"),
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"m\.txt: not a text file", "says the file is not text"))
    add(Case("unreadable image (random bytes)", 3, files(random_bytes("a.png"), image("b.png", texture)),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"a\.png: cannot read as an image",
             "names the file: cannot read as an image"))
    add(Case("empty image file", 7, files(raw("a.png", b""), image("b.png", texture)),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"a\.png: cannot read as an image",
             "names the file: cannot read as an image"))
    add(Case("a text file named .png", 7, files(text("a.png", "not an image\n"), image("b.png", texture)),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"a\.png: cannot read as an image",
             "names the file: cannot read as an image"))
    add(Case("truncated PNG", 7, files(truncated_png("a.png"), image("b.png", texture)),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"a\.png: cannot read as an image",
             "names the file: cannot read as an image"))
    add(Case("missing image", 3, image("b.png", texture), ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"),
             E, r"a\.png: .*not found", "names the file: not found"))
    add(Case("differently sized images", 3, files(image("a.png", texture), image("b.png", lambda: texture()[:150])),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), E, r"same size.*200x150",
             "says the images must all have the same size, names both sizes"))
    add(Case("16-bit PNG", 7, files(image("a.png", _gray16), image("b.png", _view2())),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), OK, r"^$",
             "accepted (scaled to 8 bits by its range)", outputs=("out.yaml",)))
    add(Case("colour and RGBA PNGs", 7, files(image("a.png", _colour), image("b.png", _rgba)),
             ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"), OK, r"^$",
             "accepted (converted to gray; identical content gives pan 0)", outputs=("out.yaml",)))
    add(Case("image above the pixel limit", 7, PAIR, ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"),
             E, r"a\.png: .*pixels.*limit",
             "refused before decoding: more pixels than the limit (ptzcal.io.images.MAX_IMAGE_PIXELS, 100 "
             "megapixels; PTZCAL_MAX_IMAGE_PIXELS overrides it, 10000 here)", env={"PTZCAL_MAX_IMAGE_PIXELS": "10000"}))
    add(Case("bad PTZCAL_MAX_IMAGE_PIXELS", 7, PAIR, ("pan", "a.png", "b.png", "--focal", "300", "-o", "out.yaml"),
             E, r"PTZCAL_MAX_IMAGE_PIXELS must be a positive integer", "names the environment variable",
             env={"PTZCAL_MAX_IMAGE_PIXELS": "lots"}))
    add(Case("NaN first tilt", 3, MATCH,
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "--tilt", "nan"), U,
             r"'--tilt': expected a finite number", "usage error naming --tilt"))
    add(Case("negative focal length", 3, MATCH,
             ("pan", "--matches", "m.txt", "--focal", "-300", "--image-size", "200x200"), U,
             r"'--focal': expected a finite number above 0", "usage error naming --focal"))
    add(Case("principal point from a pair", 3, PAIR,
             ("pan", "a.png", "b.png", "--estimate-center", "-o", "out.yaml"), E, r"one rotation axis",
             "refused: a pair has only one rotation axis"))
    add(Case("principal point from a single-axis pan", 3,
             files(image("a.png", texture), image("b.png", _view2(2.0)), image("c.png", _view2(4.0))),
             ("pan", "a.png", "b.png", "c.png", "--estimate-center", "-o", "out.yaml"), E, r"about one axis",
             "refused: all rotations are about one axis, the principal point is not determined"))
    add(Case("pan -o naming the match file", 7, MATCH,
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "-o", "m.txt"), E,
             r"overwrite.*m\.txt|m\.txt.*overwrite", "refuses to overwrite its input"))
    add(Case("pan --draw into a missing folder", 7, PAIR,
             ("pan", "a.png", "b.png", "--focal", "300", "--draw", "missing/m.png", "-o", "out.yaml"), E,
             r"missing.*does not exist", "says the folder does not exist; out.yaml is not written either"))
    add(Case("pan -o into a missing folder after --draw", 7, PAIR,
             ("pan", "a.png", "b.png", "--focal", "300", "--draw", "m.png", "-o", "missing/out.yaml"), E,
             r"missing.*does not exist", "says the folder does not exist; the --draw PNG is not left behind"))
    add(Case("only one image", 3, PAIR, ("pan", "a.png"), U, r"at least two images",
             "usage error: at least two images"))

    # ---------------- center / predict (issue 4)
    add(Case("NaN pixel", 4, CAM, ("center", "nan", "100", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E,
             r"U V: .*(NaN|non-finite|not finite)", "says the pixel U V is not finite"))
    add(Case("NaN in a pixel table", 4, files(CAM, text("px.txt", "u v\n10 20\nnan 30\n")),
             ("center", "--pixels", "px.txt", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E,
             r"px\.txt(:3)?: .*non-finite", "names the file and the pixel"))
    add(Case("random bytes as pixel table", 7, files(CAM, random_bytes("px.txt")),
             ("center", "--pixels", "px.txt", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E,
             r"px\.txt: not a text file", "says the file is not text"))
    add(Case("missing intrinsics file", 4, files(), ("center", "10", "20", "--intrinsics", "cam.yaml"), E,
             r"cam\.yaml: .*not found", "names the file: not found"))
    add(Case("no --intrinsics", 4, files(), ("center", "10", "20"), U, r"--intrinsics",
             "usage error: --intrinsics FILE is required"))
    add(Case("intrinsics without fx", 4, text("cam.yaml", "intrinsics: {fy: 300, ox: 99.5, oy: 99.5}\n"),
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*fx",
             "names the file and the missing key fx"))
    add(Case("non-numeric focal length", 5, cam(fx="abc"),
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*fx",
             "names the file and the key fx"))
    add(Case("zero focal length", 4, cam(fx="0.0"),
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "out.yaml"),
             E, r"cam\.yaml: .*fx", "names the file and fx: it must be positive"))
    add(Case("stray NaN focal length", 7, cam(fx=".nan"),
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*fx",
             "names the file and fx: it must be finite"))
    add(Case("random bytes as intrinsics", 7, random_bytes("cam.yaml"),
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: not a text file",
             "says the file is not text"))
    add(Case("target outside the tilt range", 4, CAM,
             ("center", "100", "0", "--intrinsics", "cam.yaml", "--tilt", "10", "--tilt-range", "-5", "5",
              "-o", "out.yaml"), E, r"outside the head's range.*--clamp",
             "exit 1; the output (complete, reachable: false) is kept; says --clamp gives the nearest reachable pose",
             outputs=("out.yaml",)))
    add(Case("NaN current pan", 4, CAM, ("center", "10", "20", "--intrinsics", "cam.yaml", "--pan", "nan"), U,
             r"'--pan': expected a finite number", "usage error naming --pan"))
    add(Case("tilt range MIN > MAX", 4, CAM,
             ("center", "10", "20", "--intrinsics", "cam.yaml", "--tilt-range", "5", "-5"), U,
             r"'--tilt-range': expected MIN <= MAX, got 5 -5", "usage error naming --tilt-range and the values"))
    add(Case("zero trajectory time step", 4, CAM,
             ("center", "10", "20", "--intrinsics", "cam.yaml", "--max-rate", "50", "--max-accel", "100",
              "--trajectory", "t.csv", "--dt", "0"), U, r"'--dt': expected a finite number above 0",
             "usage error naming --dt"))
    add(Case("target outside the tilt range with --clamp", 4, CAM,
             ("center", "100", "0", "--intrinsics", "cam.yaml", "--tilt", "10", "--tilt-range", "-5", "5", "--clamp",
              "-o", "out.yaml"), OK, r"outside the head's range.*clamped",
             "succeeds with the nearest reachable pose; a warning on stderr and in the output's warnings list",
             outputs=("out.yaml",), warnings_key=True))
    add(Case("--units device without unit mappings", 5, CAM,
             ("center", "10", "20", "--intrinsics", "cam.yaml", "--units", "device", "-o", "out.yaml"), E,
             r"cam\.yaml: .*unit mappings", "says the file has no pan/tilt unit mappings"))
    add(Case("device pose outside the device range", 5, MODEL,
             ("center", "10", "20", "--intrinsics", "model.yaml", "--units", "device", "--pan", "3", "-o", "out.yaml"),
             E, r"model\.yaml: key 'ptz\.pan\.range': --pan: device pan 3",
             "names the option, the value and the range"))
    add(Case("zoom outside the table", 5, MODEL,
             ("center", "10", "20", "--intrinsics", "model.yaml", "--zoom", "2", "-o", "out.yaml"), E,
             r"model\.yaml: .*zoom.*--extrapolate", "says the zoom is outside the table, --extrapolate allows it"))
    add(Case("center -o naming the pixel table", 7, files(CAM, text("px.txt", "10 20\n30 40\n")),
             ("center", "--pixels", "px.txt", "--intrinsics", "cam.yaml", "-o", "px.txt"), E,
             r"overwrite.*px\.txt|px\.txt.*overwrite", "refuses to overwrite its input"))
    add(Case("center -o naming the intrinsics", 7, CAM,
             ("center", "10", "20", "--intrinsics", "cam.yaml", "-o", "cam.yaml"), E,
             r"overwrite.*cam\.yaml|cam\.yaml.*overwrite", "refuses to overwrite its input"))
    add(Case("zero rate limit", 4, CAM,
             ("center", "10", "20", "--intrinsics", "cam.yaml", "--max-rate", "0", "--max-accel", "100"), U,
             r"positive number", "usage error: one positive number or PAN,TILT"))
    add(Case("predict NaN pixel", 4, CAM,
             ("predict", "10", "nan", "--intrinsics", "cam.yaml", "--from", "0", "0", "--to", "5", "0",
              "-o", "out.yaml"), E, r"U V: .*(NaN|non-finite|not finite)", "says the pixel U V is not finite"))
    add(Case("predict NaN pose", 4, CAM,
             ("predict", "10", "20", "--intrinsics", "cam.yaml", "--from", "nan", "0", "--to", "5", "0",
              "-o", "out.yaml"), U, r"'--from': expected a finite number", "usage error naming --from"))
    add(Case("predict with a zero focal length", 4, cam(fx="0"),
             ("predict", "10", "20", "--intrinsics", "cam.yaml", "--from", "0", "0", "--to", "5", "0",
              "-o", "out.yaml"), E, r"cam\.yaml: .*fx", "names the file and fx"))
    add(Case("predict without an image size", 4,
             text("cam.yaml", "intrinsics: {fx: 300, fy: 300, ox: 99.5, oy: 99.5}\n"),
             ("predict", "10", "20", "--intrinsics", "cam.yaml", "--from", "0", "0", "--to", "5", "0",
              "-o", "out.yaml"), OK, r"no image size.*in_view is null",
             "succeeds; a warning (stderr and the output's warnings list) says in_view is null without an image size",
             outputs=("out.yaml",), warnings_key=True))

    # ---------------- export / model files (issue 5)
    add(Case("OpenCV matrix with too few numbers", 5, opencv(data="300., 0., 99.5, 0., 300., 99.5, 0., 0."),
             ("export", "cv.yaml", "-o", "out.yaml"), E, r"cv\.yaml:5: .*8 values for 3x3",
             "names the file and the matrix's line: 8 values for 3x3"))
    add(Case("OpenCV matrix of the wrong shape", 5, opencv(rows=2, data="300., 0., 99.5, 0., 300., 99.5"),
             ("export", "cv.yaml", "-o", "out.yaml"), E, r"cv\.yaml: key 'camera_matrix': must hold 9 numbers, got 6",
             "names the file and camera_matrix: 9 numbers expected"))
    add(Case("unknown tag in a camera file", 5, opencv(tag="!!opencv-matrx"), ("export", "cv.yaml", "-o", "out.yaml"),
             E, r"cv\.yaml:5: .*tag.*opencv-matrx", "names the file, the line and the tag it cannot read"))
    add(Case("non-numeric OpenCV data", 5, opencv(data="300., 0., 99.5, 0., x, 99.5, 0., 0., 1."),
             ("export", "cv.yaml", "-o", "out.yaml"), E, r"cv\.yaml:5: .*numbers",
             "names the file and the matrix's line: numbers expected"))
    add(Case("ROS matrix of the wrong size", 5, ros(data="300, 0, 99.5, 0, 300, 99.5"),
             ("export", "ros.yaml", "-o", "out.yaml"), E, r"ros\.yaml: .*camera_matrix", "names the file and key"))
    add(Case("camera file without intrinsics", 5, text("cam.yaml", "image_width: 200\nimage_height: 200\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*intrinsics",
             "names the file: no intrinsics / camera_matrix found"))
    add(Case("intrinsics as a list", 5, text("cam.yaml", "intrinsics: [300, 300, 99.5, 99.5]\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*intrinsics", "names the file and the key"))
    add(Case("negative image size", 5, text("cam.yaml", CAM_YAML.format(fx=300, fy=300).replace("200", "-200", 1)),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: .*image_width", "names the file and the key"))
    add(Case("stray NaN in a zoom table", 7, model(replace=("fx: 900.0", "fx: .nan")),
             ("export", "model.yaml", "--zoom", "0.5", "-o", "out.yaml"), E, r"model\.yaml: .*(fx|zoom)",
             "names the file and the zoom step's key"))
    add(Case("zoom table whose focal length rises and falls", 5,
             model(replace=("  - {zoom: 1.0,", "  - {zoom: 0.5, fx: 200.0, fy: 300.0, ox: 99.5, oy: 99.5, skew: 0.0}\n"
                                               "  - {zoom: 1.0,")),
             ("export", "model.yaml", "-o", "out.yaml"), OK, r"model\.yaml: ptz\.zoom: fx rises and falls",
             "succeeds; a warning on stderr says to check the zoom values (the model file written has no warnings "
             "list)", outputs=("out.yaml",)))
    add(Case("zoom table whose focal length changes sign", 5,
             model(replace=("  - {zoom: 1.0,", "  - {zoom: 0.5, fx: -5.0, fy: 300.0, ox: 99.5, oy: 99.5, skew: 0.0}\n"
                                               "  - {zoom: 1.0,")),
             ("export", "model.yaml", "--zoom", "0.7", "-o", "out.yaml"), E,
             r"model\.yaml: key 'ptz\.zoom\[1\]\.fx': fx changes sign along the zoom table",
             "names the file and the step: interpolating through a focal length of zero is refused"))
    add(Case("zoom outside the table (export)", 5, MODEL,
             ("export", "model.yaml", "--format", "ros", "--zoom", "1.5", "-o", "out.yaml"), E,
             r"model\.yaml: .*zoom.*--extrapolate", "says the zoom is outside 0..1; --extrapolate allows it"))
    add(Case("zoom table export to OpenCV without --zoom", 5, MODEL,
             ("export", "model.yaml", "--format", "opencv", "-o", "out.yaml"), OK, r"holds one camera.*--zoom",
             "succeeds; a warning on stderr (an OpenCV file has no warnings list) says the zoom table is not in "
             "the file and --zoom picks a step",
             outputs=("out.yaml",)))
    add(Case("random bytes as camera file", 7, random_bytes("cam.yaml"), ("export", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: not a text file", "says the file is not text"))
    add(Case("camera file YAML with a Python tag", 7,
             text("cam.yaml", PYTHON_TAG.replace("camera_matrix", "intrinsics")),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml:1: cannot parse YAML",
             "refused by the safe loader"))
    add(Case("camera file alias bomb", 7, text("cam.yaml", alias_bomb()), ("export", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: .*alias", "refused: too many aliases"))
    add(Case("export -o naming the input", 7, MODEL, ("export", "model.yaml", "-o", "model.yaml"), E,
             r"overwrite.*model\.yaml|model\.yaml.*overwrite", "refuses to overwrite its input"))
    add(Case("export -o into a missing folder", 7, MODEL, ("export", "model.yaml", "-o", "missing/out.yaml"), E,
             r"missing.*does not exist", "says the output folder does not exist"))

    add(Case("model init with zero focal length", 5, files(),
             ("model", "init", "--fx", "0", "--image-size", "200x200", "-o", "out.yaml"), E, r"--fx: .*non-zero",
             "names --fx: the focal length must be non-zero"))
    add(Case("model init with NaN focal length", 7, files(),
             ("model", "init", "--fx", "nan", "--image-size", "200x200", "-o", "out.yaml"), E,
             r"--fx: must be finite, got nan", "names --fx: it must be finite"))
    add(Case("model init without an image size", 5, files(), ("model", "init", "--fx", "300", "-o", "out.yaml"), E,
             r"--ox.*--image-size", "says to give --ox or --image-size"))
    add(Case("model init -o naming the source", 7, CAM, ("model", "init", "cam.yaml", "-o", "cam.yaml"), E,
             r"overwrite.*cam\.yaml|cam\.yaml.*overwrite", "refuses to overwrite its input"))
    add(Case("model add-zoom from a result without intrinsics", 5, files(MODEL, text("res.yaml", "rms_px: 0.3\n")),
             ("model", "add-zoom", "model.yaml", "res.yaml", "--zoom", "0.5"), E, r"res\.yaml: ",
             "names the result file and what it lacks; the model is unchanged"))
    add(Case("model add-zoom from random bytes", 7, files(MODEL, random_bytes("res.yaml")),
             ("model", "add-zoom", "model.yaml", "res.yaml", "--zoom", "0.5"), E, r"res\.yaml: not a text file",
             "says the file is not text; the model is unchanged"))
    add(Case("model add-zoom of an existing step", 5, files(MODEL, CAM),
             ("model", "add-zoom", "model.yaml", "cam.yaml", "--zoom", "1"), E, r"zoom.*(exists|--replace)",
             "says the step exists; --replace replaces it"))
    add(Case("model add-zoom -o naming the result", 7, files(MODEL, CAM),
             ("model", "add-zoom", "model.yaml", "cam.yaml", "--zoom", "0.5", "-o", "cam.yaml"), E,
             r"overwrite.*cam\.yaml|cam\.yaml.*overwrite", "refuses to overwrite the result file"))
    add(Case("model add-zoom in place", 5, files(MODEL, CAM), ("model", "add-zoom", "model.yaml", "cam.yaml", "--zoom",
                                                               "0.5"), OK, r"^$",
             "succeeds: the model file is rewritten in place with the new step", rewrites=("model.yaml",)))
    add(Case("model fit-units from one pair", 5, files(MODEL, text("pairs.txt", "0.1 17\n")),
             ("model", "fit-units", "model.yaml", "--axis", "pan", "--pairs", "pairs.txt"), E,
             r"pairs\.txt: need at least 3 .* got 1", "names the file: at least 3 pairs needed"))
    add(Case("model fit-units with one device value", 5,
             files(MODEL, text("pairs.txt", "0.1 17\n0.1 17.2\n0.1 16.9\n")),
             ("model", "fit-units", "model.yaml", "--axis", "pan", "--pairs", "pairs.txt"), E,
             r"pairs\.txt: all device values are equal", "names the file: the device values do not determine a scale"))
    add(Case("model fit-units with NaN", 7, files(MODEL, text("pairs.txt", "0.1 17\n0.2 nan\n0.3 51\n")),
             ("model", "fit-units", "model.yaml", "--axis", "pan", "--pairs", "pairs.txt"), E,
             r"pairs\.txt(:2)?: .*(must be finite|non-finite)", "names the file: values must be finite"))
    add(Case("model fit-units into a missing folder", 7, files(MODEL, text("pairs.txt", "0.1 17\n0.2 34\n0.3 51\n")),
             ("model", "fit-units", "model.yaml", "--axis", "pan", "--pairs", "pairs.txt", "-o", "missing/m.yaml"), E,
             r"missing.*does not exist", "says the output folder does not exist"))
    add(Case("model show of random bytes", 7, random_bytes("model.yaml"), ("model", "show", "model.yaml"), E,
             r"model\.yaml: not a text file", "says the file is not text"))
    add(Case("model show --plot without a zoom table", 5, CAM, ("model", "show", "cam.yaml", "--plot", "f.png"), E,
             r"cam\.yaml: .*zoom", "says the file has no zoom table to plot"))
    add(Case("model show --plot into a missing folder", 7, MODEL,
             ("model", "show", "model.yaml", "--plot", "missing/f.png"), E, r"missing.*does not exist",
             "says the folder does not exist"))

    # ---------------- calibrate (issue 5)
    add(Case("no board in the images", 5, files(flat_png("c1.png"), flat_png("c2.png")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "-o", "out.yaml"), E,
             r"found in 0 of 2 images", "says the board was found in 0 of 2 images (2 views needed)"))
    add(Case("calibrate --draw then no board", 7, files(flat_png("c1.png"), flat_png("c2.png"), directory("drawn")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "--draw", "drawn", "-o", "out.yaml"), E,
             r"found in 0 of 2 images", "fails as above and leaves no drawn PNG behind (outputs are staged)"))
    add(Case("unreadable calibration image", 5, files(random_bytes("c1.png"), flat_png("c2.png")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "-o", "out.yaml"), E,
             r"c1\.png: cannot read as an image", "names the file: cannot read as an image"))
    add(Case("calibration images of different sizes", 5,
             files(flat_png("c1.png"), image("c2.png", lambda: np.full((100, 120), 128, np.uint8))),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "-o", "out.yaml"), E,
             r"c2\.png: image is 120x100, the first image is 200x200", "names the file and both sizes"))
    add(Case("bad chessboard size", 5, flat_png("c1.png"), ("calibrate", "c1.png", "--chessboard", "9by6"), E,
             r"9by6|COLSxROWS|chessboard", "says how to write the board size"))
    add(Case("corner file with the wrong count", 5,
             files(table("model.txt", np.c_[np.arange(12) % 4, np.arange(12) // 4]),
                   table("v1.txt", np.c_[np.arange(10), np.arange(10)])),
             ("calibrate", "--corners", "v1.txt", "--corners", "v1.txt", "--model-points", "model.txt",
              "--image-size", "200x200", "-o", "out.yaml"), E, r"v1\.txt: holds 10 corners but model\.txt holds 12",
             "names the corner file and both counts"))
    add(Case("random bytes as corner file", 7,
             files(table("model.txt", np.c_[np.arange(12) % 4, np.arange(12) // 4]), random_bytes("v1.txt")),
             ("calibrate", "--corners", "v1.txt", "--corners", "v1.txt", "--model-points", "model.txt",
              "--image-size", "200x200", "-o", "out.yaml"), E, r"v1\.txt: not a text file",
             "says the file is not text"))
    add(Case("calibrate -o naming a corner file", 7, corners(), (*CORNER_ARGS, "-o", "v1.txt"), E,
             r"refusing to overwrite v1\.txt", "refuses to overwrite its input"))
    add(Case("calibrate --model in place", 5, files(corners(), MODEL), (*CORNER_ARGS, "--zoom", "0", "--replace",
                                                                          "--model", "model.yaml"), OK, r"^$",
             "succeeds: the model file is rewritten in place with the new zoom step", rewrites=("model.yaml",)))
    add(Case("calibrate --model -o naming a corner file", 7, files(corners(), MODEL),
             (*CORNER_ARGS, "--zoom", "0", "--replace", "--model", "model.yaml", "-o", "v2.txt"), E,
             r"refusing to overwrite v2\.txt", "refuses: only the model file may be rewritten"))
    add(Case("calibrate --model without --zoom", 5, files(MODEL, flat_png("c1.png")),
             ("calibrate", "c1.png", "--chessboard", "9x6", "--model", "model.yaml"), U, r"--model needs --zoom",
             "usage error: --model needs --zoom"))

    # ---------------- camera files from other tools, contradictions, YAML numbers, extrapolation (trust-files:
    # issues 11, 12)
    ros_k = ("image_width: 200\nimage_height: 200\n"
             "camera_matrix: {rows: 3, cols: 3, data: [300, 0, 99.5, 0, 300, 99.5, 0, 0, 1]}\n")
    add(Case("camera key ptzcal does not read", 11, text("cam.yaml", ros_k + "focal_length: 1200\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: key 'focal_length': looks like a camera parameter",
             "names the key it would otherwise drop"))
    add(Case("two distortion spellings that differ", 11,
             text("cam.yaml", ros_k + "distortion_coefficients: [-0.2, 0, 0, 0, 0]\n"
                  "dist_coeffs: [0.1, 0, 0, 0, 0]\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: key 'dist_coeffs': .*both given and differ",
             "refuses, naming both keys"))
    add(Case("intrinsics next to a different camera_matrix", 12,
             text("cam.yaml", CAM_YAML.format(fx=300, fy=300)
                  + "camera_matrix: {rows: 3, cols: 3, data: [600, 0, 99.5, 0, 600, 99.5, 0, 0, 1]}\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: key 'camera_matrix': 'intrinsics' and 'camera_matrix' are both given and differ",
             "refuses, naming both keys"))
    add(Case("image_size next to a different image_width", 12,
             text("cam.yaml", CAM_YAML.format(fx=300, fy=300) + "image_size: [400, 300]\n"),
             ("export", "cam.yaml", "-o", "out.yaml"), E, r"cam\.yaml: key 'image_size': .*both given and differ",
             "refuses, naming both keys"))
    add(Case("YAML 1.1 base-60 number", 12, text("cam.yaml", CAM_YAML.format(fx="13:20", fy=300)),
             ("export", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: key 'intrinsics\.fx': must be a number, got '13:20'",
             "refuses 13:20 (YAML 1.1 reads 800) as not a number"))
    add(Case("YAML 1.1 octal-looking number", 12, text("cam.yaml", CAM_YAML.format(fx="0300", fy="0300")),
             ("export", "cam.yaml", "-o", "out.yaml"), OK, r"^$", "succeeds: 0300 is read as 300 (not octal 192)",
             outputs=("out.yaml",)))
    add(Case("Kalibr camchain of two cameras", 11,
             text("camchain.yaml", "".join(f"cam{i}:\n  camera_model: pinhole\n"
                                            "  intrinsics: [300, 300, 99.5, 99.5]\n"
                                            "  distortion_model: radtan\n  distortion_coeffs: [0, 0, 0, 0]\n"
                                            "  resolution: [200, 200]\n" for i in range(2))),
             ("export", "camchain.yaml", "-o", "out.yaml"), E, r"camchain\.yaml: key 'cam1': a camchain of 2 cameras",
             "refuses: one camera per file"))
    add(Case("continuous tilt", 11, model(replace=("tilt: {scale_deg_per_unit: 45.0",
                                                   "tilt: {continuous: true, scale_deg_per_unit: 45.0")),
             ("export", "model.yaml", "-o", "out.yaml"), E, r"model\.yaml: key 'ptz\.tilt\.continuous'",
             "refuses: only pan turns without end"))
    add(Case("add-zoom with an absurd zoom value", 12, files(MODEL, CAM),
             ("model", "add-zoom", "model.yaml", "cam.yaml", "--zoom", "1e300", "-o", "out.yaml"), E,
             r"--zoom: zoom must be a finite number of at most 1e\+09", "blames --zoom, not two other steps"))
    add(Case("extrapolated zoom far beyond the table", 12, MODEL,
             ("export", "model.yaml", "--zoom", "10", "--extrapolate", "-o", "out.yaml"), E,
             r"model\.yaml: key 'ptz\.zoom': extrapolated to zoom 10, fx is .* far beyond the table's range",
             "refuses: the focal length would leave the table's range far behind"))
    add(Case("add-zoom from a pan result of other images", 11,
             files(MODEL, text("pan.yaml", "pan_deg: 2.0\nfocal_px: 310.0\nrms_px: 0.2\nimage_width: 200\n"
                                           "image_height: 150\n"
                                           "intrinsics: {fx: 310.0, fy: 310.0, ox: 99.5, oy: 74.5}\n")),
             ("model", "add-zoom", "model.yaml", "pan.yaml", "--zoom", "0.5", "-o", "out.yaml"), E,
             r"pan\.yaml: key 'image_width': the pan result is for 200x150 images, the model .*for 200x200",
             "refuses, naming both image sizes"))

    # ---------------- trust-aim: uncertainty through decompose, absurd angles, continuous heads (issues 11, 12)
    cov_yaml = "camera_matrix: " + str(_rig().P.tolist()) + "\ncamera_matrix_covariance: {}\n"
    add(Case("camera_matrix_covariance not 12x12", 11, text("est.yaml", cov_yaml.format(np.eye(11).tolist())),
             ("decompose", "est.yaml", "-o", "out.yaml"), E,
             r"est\.yaml: key 'camera_matrix_covariance': must have shape \(12, 12\)", "names the file and the key"))
    add(Case("camera_matrix_covariance not symmetric", 11,
             text("est.yaml", cov_yaml.format((np.eye(12) + np.eye(12, k=1)).tolist())),
             ("decompose", "est.yaml", "-o", "out.yaml"), E, r"est\.yaml: .*covariance is not symmetric",
             "names the file: the covariance is not symmetric"))
    add(Case("camera_matrix_covariance not positive semi-definite", 11,
             text("est.yaml", cov_yaml.format(np.diag([-1.0] + [1.0] * 11).tolist())),
             ("decompose", "est.yaml", "-o", "out.yaml"), E, r"est\.yaml: .*not positive semi-definite",
             "names the file: the covariance has a negative eigenvalue"))
    add(Case("standard_errors without camera_matrix_covariance", 11,
             text("est.yaml", "camera_matrix: " + str(_rig().P.tolist()) + "\nstandard_errors: {fx: 3.0}\n"),
             ("decompose", "est.yaml", "-o", "out.yaml"), OK, r"standard_errors not propagated.*re-run ptzcal estimate",
             "succeeds; a warning says the errors cannot be propagated without the covariance (re-run estimate)",
             outputs=("out.yaml",), warnings_key=True))
    add(Case("center --tilt 1e6", 12, CAM, ("center", "10", "20", "--intrinsics", "cam.yaml", "--tilt", "1e6", "-o",
                                            "out.yaml"), E, r"--tilt 1e\+06 deg is beyond the physical range",
             "refused: a tilt is within -90..90 deg (it answered a delta of -1000055 deg)"))
    endless = ("ptzcal_model: 1\nimage_width: 200\nimage_height: 200\n"
               "intrinsics: {fx: 300.0, fy: 300.0, ox: 99.5, oy: 99.5, skew: 0.0}\n"
               "ptz:\n  pan: {scale_deg_per_unit: 0.01, range: [0, 35999], continuous: true}\n"
               "  tilt: {scale_deg_per_unit: 0.01, range: [-9000, 9000]}\n")
    add(Case("center --pan-range on a continuous head", 11, text("endless.yaml", endless),
             ("center", "10", "20", "--intrinsics", "endless.yaml", "--pan-range", "-170", "170", "-o", "out.yaml"), E,
             r"endless\.yaml: key 'ptz\.pan\.continuous': pan range .* contradicts",
             "refused naming the key: a head that turns without end has no pan travel"))
    add(Case("predict --to with tilt 100", 12, CAM, ("predict", "10", "20", "--intrinsics", "cam.yaml", "--from", "0",
                                                     "0", "--to", "0", "100", "-o", "out.yaml"), E,
             r"--to 100 deg is beyond the physical range", "refused: a tilt is within -90..90 deg"))


    # ---------------- pan: camera files, units and sizes (issues 11, 12; trust-pan)
    add(Case("pan intrinsics for another image size", 12,
             files(PAIR, text("cam.yaml", CAM_YAML.format(fx="300.0", fy="300.0").replace("200", "400"))),
             ("pan", "a.png", "b.png", "--intrinsics", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: the intrinsics are for 400x400 images, but the images are 200x200",
             "refused naming the camera file and both sizes (not blamed on a moving camera)"))
    add(Case("pan --tilt outside the device range", 11, files(MATCH, MODEL),
             ("pan", "--matches", "m.txt", "--intrinsics", "model.yaml", "--zoom", "0", "--units", "device",
              "--tilt", "5", "-o", "out.yaml"), E,
             r"model\.yaml: key 'ptz\.tilt\.range': --tilt: device tilt 5 is outside the head's device range",
             "names the model file, the key and the range"))
    add(Case("pan --units device without a model file", 11, MATCH,
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200x200", "--units", "device",
              "--tilt", "0.5"), U, r"--units device needs --intrinsics",
             "usage error: device units need the model file"))
    add(Case("pan --image-size as two numbers", 11, MATCH,
             ("pan", "--matches", "m.txt", "--focal", "300", "--image-size", "200", "200"), U,
             r"expected WIDTHxHEIGHT", "usage error: the size is WxH, as in every command"))

    # ---------------- synth (issues 2, 6)
    add(Case("synth rig with 5 points", 2, files(), ("synth", "rig", "--points", "5"), U, r"--points",
             "usage error: at least 6 points"))
    add(Case("synth pair from an unreadable photo", 6, random_bytes("photo.png"),
             ("synth", "pair", "photo.png", "--pan", "3", "--focal", "300", "-o", "v2.png"), E,
             r"photo\.png: cannot read as an image", "names the file: cannot read as an image"))
    add(Case("synth pair with zero focal length", 6, image("photo.png", texture),
             ("synth", "pair", "photo.png", "--pan", "3", "--focal", "0", "-o", "v2.png"), E, r"focal",
             "says the focal length must be positive"))
    # ---------------- track / synth video (issue 17)
    add(Case("video that is not a video", 17, random_bytes("v.mp4"),
             ("track", "v.mp4", "--focal", "300", "-o", "t.csv"), E, r"v\.mp4: cannot read as a video",
             "names the file; no CSV is written"))
    add(Case("track a camera that does not turn, without a focal length", 17,
             files(image("a.png", texture), image("b.png", texture)), ("track", "a.png", "b.png", "-o", "t.csv"), E,
             r"could not be self-calibrated.*give --focal", "the focal length is not observable: says what to give"))
    add(Case("track with both --focal and --intrinsics", 17, PAIR,
             ("track", "a.png", "b.png", "--focal", "300", "--intrinsics", "a.png", "-o", "t.csv"), U,
             r"--focal PX, not both", "usage error: one source of the focal length"))
    add(Case("frames of different sizes", 17, files(image("a.png", texture), image("b.png", lambda: texture(100))),
             ("track", "a.png", "b.png", "--focal", "300", "-o", "t.csv"), E,
             r"frame 1 is 100x100, the first was 200x200", "names the frame and both sizes"))
    add(Case("synth video from an unreadable photo", 17, random_bytes("photo.png"),
             ("synth", "video", "photo.png", "-o", "v.mp4", "--truth", "t.csv", "--frames", "3", "--size", "64x48"), E,
             r"photo\.png", "names the file; no video or truth is written"))
    add(Case("synth video cut that is not a range", 17, image("photo.png", texture),
             ("synth", "video", "photo.png", "-o", "v.mp4", "--truth", "t.csv", "--cut", "5-9"), U, r"FIRST:LAST",
             "usage error naming the expected form"))
    add(Case("synth pair -o naming the photo", 7, image("photo.png", texture),
             ("synth", "pair", "photo.png", "--pan", "3", "--focal", "300", "-o", "photo.png"), E,
             r"overwrite.*photo\.png|photo\.png.*overwrite", "refuses to overwrite its input"))
    add(Case("synth pair truth into a missing folder", 7, image("photo.png", texture),
             ("synth", "pair", "photo.png", "--pan", "3", "--focal", "300", "-o", "v2.png", "--truth",
              "missing/t.yaml"), E, r"missing.*does not exist", "says the folder does not exist; v2.png is not left"))
    add(Case("synth sweep commands with NaN", 6, text("cmd.txt", "0 0 0\nnan 0.1 0\n0.2 0.1 0\n"),
             ("synth", "sweep", "--commands", "cmd.txt", "-o", "out.yaml"), E,
             r"cmd\.txt: .*non-finite value \(nan\) at row 1", "names the file and the row"))
    add(Case("synth sweep model without ptz", 6, CAM, ("synth", "sweep", "--model", "cam.yaml", "-o", "out.yaml"), E,
             r"cam\.yaml: .*ptz", "says a sweep model needs ptz.pan, ptz.tilt and a zoom table"))
    add(Case("synth sweep from an unreadable photo", 6, files(random_bytes("photo.png"), directory("frames")),
             ("synth", "sweep", "--frames", "2", "--photo", "photo.png", "--render", "frames", "-o", "out.yaml"), E,
             r"photo\.png: cannot read", "names the file: cannot read the photograph"))

    # ---------------- fleet (issue 18)
    fleet_manifest = text("m.csv", "camera,preset,reference,current\ncam1,1,r.png,c.png\n")
    add(Case("fleet manifest without the current column", 18, text("m.csv", "camera,preset,reference\nc,1,r.png\n"),
             ("fleet", "check", "m.csv", "-o", "report.csv"), E, r"m\.csv:1: missing column 'current'",
             "names the manifest, the line and the missing column; no report is written"))
    add(Case("fleet check onto an existing report", 18, files(fleet_manifest, text("report.csv", "camera\n")),
             ("fleet", "check", "m.csv", "-o", "report.csv"), E, r"report\.csv exists: --resume",
             "refuses: last night's report is never overwritten (--resume continues it)"))
    add(Case("fleet check -o naming the manifest", 18, fleet_manifest, ("fleet", "check", "m.csv", "-o", "m.csv"), E,
             r"m\.csv", "refuses to overwrite its input"))
    add(Case("fleet check --scheduler with the pool engine", 18, fleet_manifest,
             ("fleet", "check", "m.csv", "-o", "report.csv", "--engine", "pool", "--scheduler", "tcp://127.0.0.1:1"),
             U, r"--scheduler goes with --engine dask", "usage error: a scheduler address is for the dask engine"))
    add(Case("fleet summary of a file that is not a report", 18, fleet_manifest, ("fleet", "summary", "m.csv"), E,
             r"m\.csv:1: not a ptzcal fleet report", "names the file: not a fleet report"))
    add(Case("synth fleet from an unreadable photo", 18, random_bytes("photo.png"),
             ("synth", "fleet", "2", "--photo", "photo.png", "-o", "fleet"), E, r"photo\.png: cannot read",
             "names the file: cannot read the photograph"))

    # ---------------- the camera in its world (issue 15)
    mounted = text("m.yaml", CAM_YAML.format(fx="300.0", fy="300.0")
                   + "mount: {position: [0, 0, 10], orientation: {heading_deg: 0, elevation_deg: 0, roll_deg: 0}}\n")
    add(Case("register observations with 6 columns", 15, files(CAM, text("obs.txt", "1 2 3 4 5 6\n")),
             ("register", "obs.txt", "--intrinsics", "cam.yaml", "-o", "m.yaml"), E, r"obs\.txt:1: expected 7 or 8",
             "names the file: rows are 'pan tilt u v X Y Z [zoom]'"))
    add(Case("register with too few observations", 15, files(CAM, text("obs.txt", "0 0 99.5 99.5 0 10 0\n")),
             ("register", "obs.txt", "--intrinsics", "cam.yaml", "-o", "m.yaml"), E, r"obs\.txt: .*at least 4",
             "names the file: at least 4 observations"))
    add(Case("malformed mount", 15, text("m.yaml", CAM_YAML.format(fx="300.0", fy="300.0")
                                         + "mount: {position: [0, 0], orientation: {heading_deg: 0}}\n"),
             ("locate", "99.5", "150", "--intrinsics", "m.yaml", "--pan", "0", "--tilt", "-30"), E,
             r"m\.yaml: key 'mount\.position'", "names the file and the key mount.position"))
    add(Case("locate without a mount", 15, CAM,
             ("locate", "99.5", "150", "--intrinsics", "cam.yaml", "--pan", "0", "--tilt", "-30"), E,
             r"cam\.yaml: key 'mount': .*ptzcal register", "says the camera file has no mount: run ptzcal register"))
    add(Case("locate a pixel above the horizon", 15, mounted,
             ("locate", "99.5", "10", "--intrinsics", "m.yaml", "--pan", "0", "--tilt", "0"), E,
             r"above the horizon.*elevation", "says the ray looks above the horizon, with its elevation"))
    add(Case("footprint looking at the sky", 15, mounted,
             ("footprint", "--intrinsics", "m.yaml", "--pan", "0", "--tilt", "60", "--max-range", "100",
              "-o", "fp.json"), E, r"no part of the plane", "says the image sees no ground within the range"))
    add(Case("follow a track with one row", 15, files(mounted, text("track.txt", "0 1 20\n")),
             ("follow", "track.txt", "--intrinsics", "m.yaml", "--max-rate", "60", "--max-accel", "80",
              "-o", "f.csv"), E, r"track\.txt: .*two rows", "names the file: a track needs at least two rows"))

    # ---------------- review: fleet options and reports that were silently ignored or mixed (issue 18)
    modelled = files(CAM, text("m.csv", "camera,preset,reference,current,model\ncam1,1,r.png,c.png,cam.yaml\n"))
    add(Case("fleet check --focal when every job has a model", 18, modelled,
             ("fleet", "check", "m.csv", "-o", "report.csv", "--focal", "300"), E,
             r"m\.csv: --focal is given but every job has a model", "refuses: --focal would change nothing"))
    judged = ("camera,preset,status,pan_deg,tilt_deg,zoom_ratio,pan_se_deg,tilt_se_deg,inliers,coverage,message\n"
              "cam1,1,ok,0.01,0,,0.001,0.001,100,,drift 0.0100 deg <= threshold 0.1 deg\n")
    add(Case("fleet check --resume with another threshold", 18, files(fleet_manifest, text("report.csv", judged)),
             ("fleet", "check", "m.csv", "-o", "report.csv", "--resume", "--focal", "300", "--threshold", "0.5"), E,
             r"report\.csv:2: .*--threshold 0\.1, this run has --threshold 0\.5",
             "names the report and both thresholds: one report, one threshold"))
    add(Case("fleet check --resume with another zoom threshold", 18,
             files(fleet_manifest, text("report.csv", judged.replace(
                 "threshold 0.1 deg\n", "threshold 0.1 deg; zoom +0.00 % (ratio 1.000010 +- 2e-05) <= zoom threshold "
                 "0.5 %\n"))),
             ("fleet", "check", "m.csv", "-o", "report.csv", "--resume", "--focal", "300", "--zoom-threshold", "1"), E,
             r"report\.csv:2: .*--zoom-threshold 0\.5, this run has --zoom-threshold 1",
             "names the report and both zoom thresholds"))
    add(Case("fleet check --fast with the lk features", 18, fleet_manifest,
             ("fleet", "check", "m.csv", "-o", "report.csv", "--focal", "300", "--features", "lk", "--fast"), U,
             r"--fast goes with --features sift, orb or akaze",
             "usage error: lk already detects at reduced resolution"))
    add(Case("fleet summary of a report with a NaN", 18, text("report.csv", judged.replace(",ok,0.01,", ",ok,nan,")),
             ("fleet", "summary", "report.csv"), E, r"report\.csv:2: column 'pan_deg': not a finite number",
             "names the report, the line and the column"))

    # ---------------- selfcal (issue 14)
    frames = files(image("a.png", texture), image("b.png", _view2()), image("c.png", lambda: texture(seed=2)))
    add(Case("selfcal frame without readings", 14, files(frames, text("r.txt", "a.png 0 0 0\nb.png 300 0 0\n"
                                                                             "x.png 0 100 0\n")),
             ("selfcal", "a.png", "b.png", "c.png", "--readings", "r.txt", "-o", "out.yaml"), E,
             r"r\.txt: no readings for c\.png", "names the readings file and the frame without a line"))
    add(Case("selfcal readings with a word for a number", 14, files(frames, text("r.txt", "a.png 0 0 0\n"
                                                                                        "b.png 300 up 0\n")),
             ("selfcal", "a.png", "b.png", "c.png", "--readings", "r.txt", "-o", "out.yaml"), E,
             r"r\.txt:2: pan, tilt and zoom must be numbers", "names the file and the line"))
    add(Case("selfcal of a single frame", 14, frames, ("selfcal", "a.png", "--readings", "r.txt", "-o", "out.yaml"),
             U, r"at least 3 frames", "usage error: a sweep needs at least 3 frames"))

    # ---------------- trust-estimate: estimate, calibrate, the shared options (issue 11)
    add(Case("a single-value option given twice", 11, RIG,
             ("estimate", "--world", "rig.txt", "--image", "rig.txt", "--image", "rig.txt"), U,
             r"option --image given more than once", "usage error: --image given more than once (click would "
             "silently keep the last)"))
    add(Case("calibrate --square without a unit", 11, files(flat_png("c1.png"), flat_png("c2.png")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "--square", "25", "-o", "out.yaml"), E,
             r"square size must be given with its unit: '25' has no unit; give 25mm, 25cm or 25m",
             "says to give the unit: 25mm, 25cm or 25m"))
    add(Case("calibrate --model on a missing file", 11, files(flat_png("c1.png"), flat_png("c2.png")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "--zoom", "1", "--model", "ptz.yaml"), E,
             r"ptz\.yaml: model file not found: make it first with `ptzcal model init`",
             "names the file and says to make it with ptzcal model init"))
    add(Case("calibrate --draw into a new folder, then no board", 11, files(flat_png("c1.png"), flat_png("c2.png")),
             ("calibrate", "c1.png", "c2.png", "--chessboard", "9x6", "--draw", "drawn", "-o", "out.yaml"), E,
             r"found in 0 of 2 images.*counts inner corners",
             "says the size counts inner corners; the folder --draw created is removed again"))
    return c


# --------------------------------------------------------------------------------------------------
# issue 12 (reliability): files the sensor wrote with an EXIF flag, outputs that would destroy data,
# streams and file systems that say no


def exif_jpeg(name: str, array_fn: Callable[[], np.ndarray], orientation: int) -> Make:
    """``array_fn()`` as a JPEG whose EXIF block (an APP1 segment written here) carries ``orientation``."""
    import struct

    def make(folder: Path) -> None:
        import cv2

        ok, buf = cv2.imencode(".jpg", array_fn(), [cv2.IMWRITE_JPEG_QUALITY, 95])
        assert ok
        tiff = (b"MM\x00*" + struct.pack(">IH", 8, 1) + struct.pack(">HHIHH", 274, 3, 1, orientation, 0)
                + struct.pack(">I", 0))
        seg = b"Exif\x00\x00" + tiff
        data = buf.tobytes()
        (folder / name).write_bytes(data[:2] + b"\xff\xe1" + struct.pack(">H", len(seg) + 2) + seg + data[2:])
    return make


def board_image(seed: int, cols: int = 9, rows: int = 6, size=(320, 240)) -> Callable[[], np.ndarray]:
    """A chessboard of ``cols`` x ``rows`` inner corners seen obliquely (a seeded homography), gray uint8."""
    def fn():
        import cv2

        sq = 20
        board = np.kron((np.add.outer(np.arange(rows + 1), np.arange(cols + 1)) % 2), np.ones((sq, sq)))
        board = np.pad(board * 255, sq, constant_values=255).astype(np.uint8)
        h, w = board.shape
        rng = np.random.default_rng(seed)
        src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
        dst = np.float32([[20, 15], [300, 20], [295, 225], [25, 220]]) + rng.uniform(-12, 12, (4, 2)).astype(
            np.float32)
        H = cv2.getPerspectiveTransform(src, dst)
        return cv2.warpPerspective(board, H, size, borderValue=255)
    return fn


def write_protected(name: str, content: str = "old: 1\n") -> Make:
    def make(folder: Path) -> None:
        (folder / name).write_text(content)
        (folder / name).chmod(0o444)
    return make


LONG_NAME = "a" * 250 + ".yaml"  # 255 bytes: legal on every common file system


def _reliability_cases() -> list[Case]:
    c: list[Case] = []
    add = c.append
    add(Case("JPEG with an EXIF orientation flag", 12, files(exif_jpeg("a.jpg", texture, 1),
                                                            exif_jpeg("b.jpg", _view2(), 2)),
             ("pan", "a.jpg", "b.jpg", "--focal", "300", "-o", "out.yaml"), OK,
             r"b\.jpg: EXIF orientation 2 \(mirror left-right\) ignored",
             "succeeds on the pixels as the sensor stored them (pan +3, not the mirrored -3); a warning names the "
             "file and the flag it ignored", outputs=("out.yaml",), warnings_key=True))
    add(Case("calibrate --draw onto an input image", 12,
             files(image("v.png", lambda: np.full((240, 320), 128, np.uint8)), image("v_corners.png", board_image(1)),
                   image("w.png", board_image(2)), image("x.png", board_image(3))),
             ("calibrate", "v.png", "v_corners.png", "w.png", "x.png", "--chessboard", "9x6", "--draw", ".",
              "-o", "out.yaml"), E, r"refusing to overwrite (\./)?v_corners\.png: it is an input",
             "refused: the drawing of v.png would replace the input v_corners.png; nothing is written"))
    add(Case("two outputs with one name", 12, PAIR,
             ("pan", "a.png", "b.png", "--focal", "300", "--draw", "same.png", "-o", "same.png"), E,
             r"two outputs of this command are named same\.png",
             "refused: one would be lost; nothing is written"))
    add(Case("write-protected output file", 12, files(RIG, write_protected("out.yaml")),
             ("estimate", "rig.txt", "-o", "out.yaml"), E, r"cannot write out\.yaml: it is write-protected "
             r"\(mode 0444\); --force", "refused as cp would; --force replaces it"))
    add(Case("write-protected output file, --force", 12, files(RIG, write_protected("out.yaml")),
             ("estimate", "rig.txt", "-o", "out.yaml", "--force"), OK, r"^$",
             "succeeds: --force replaces the file (it stays 0444)", rewrites=("out.yaml",)))
    add(Case("output name over the file system's limit", 12, RIG,
             ("estimate", "rig.txt", "-o", "a" * 300 + ".yaml"), E, r"cannot write a+\.yaml: the name is 305 bytes, "
             r"longer than the file system's limit of 255", "names the file and the limit"))
    add(Case("output name of 255 bytes", 12, RIG, ("estimate", "rig.txt", "-o", LONG_NAME), OK, r"^$",
             "succeeds (the temporary file's name is shortened to fit)", outputs=(LONG_NAME,)))
    add(Case("/dev/zero as a point file", 12, files(), ("estimate", "/dev/zero", "-o", "out.yaml"), E,
             r"/dev/zero: not a text file \(holds a NUL byte\)",
             "refused at the first MiB (its size says 0: it is read in chunks with a running count)"))
    add(Case("images too large for the memory available", 12, PAIR,
             ("pan", "a.png", "b.png", "--focal", "300", "--features", "sift", "-o", "out.yaml"), E,
             r"sift feature detection on a\.png \(200x200\) and b\.png \(200x200\) would need about 16 MB of "
             r"memory, 10\.5 MB is available: give --fast", "refused before detecting, with the estimate (about 200 "
             "bytes per pixel for SIFT, two images at once) and what to do; PTZCAL_MEMORY_LIMIT caps the memory "
             "ptzcal plans for (else the system's available memory and the cgroup limit)",
             env={"PTZCAL_MEMORY_LIMIT": "10M"}))
    add(Case("/dev/full as -o", 12, RIG, ("estimate", "rig.txt", "-o", "/dev/full"), E,
             r"cannot write /dev/full: No space left on device", "names the file and the reason"))
    return c


CASES: list[Case] = _cases() + _reliability_cases()


# --------------------------------------------------------------------------------------------------
# Markdown


def _cell(s: str) -> str:
    return s.replace("|", "\\|")


def markdown(cases: list[Case] | None = None) -> str:
    """The table for docs/errors.md: one row per case, grouped by command."""
    cases = CASES if cases is None else cases
    lines = ["| bad input | command | exit | what the user gets |",
             "|---|---|---|---|"]
    for c in cases:
        gets = c.gets if not c.xfail else f"{c.gets}. **Not yet** (a known bug, the test is an xfail): {c.xfail}"
        lines.append(f"| {_cell(c.name)} | `{_cell(c.command)}` | {c.exit_code} | {_cell(gets)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
