"""``ptzcal calibrate``: intrinsics and distortion from chessboard images or corner files (Zhang's method).

The command parses its options, calls :func:`ptzcal.chessboard.calibrate_images` (or
:func:`~ptzcal.chessboard.calibrate_corner_files`) and writes the model file, the drawings and the step.
"""

from __future__ import annotations

import os
import sys

import click

from ..chessboard import DIST_MODELS
from . import options


@click.command(name="calibrate")
@click.argument("images", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--chessboard", "board", default=None,
              help="Inner corners COLSxROWS, e.g. 9x6 for a board of 10x7 squares (with IMAGES).")
@click.option("--square", default=None,
              help="Square size with its unit: 25mm, 2.5cm or 0.025m (the unit of the extrinsics; the intrinsics "
                   "do not depend on it). Default: extrinsics in squares.")
@click.option("--detector", type=click.Choice(["classic", "sb"]), default="classic", show_default=True,
              help="classic: findChessboardCorners + cornerSubPix; sb: findChessboardCornersSB.")
@click.option("--dist-model", type=click.Choice(list(DIST_MODELS)), default="k1k2p1p2k3", show_default=True,
              help="Distortion terms to estimate (k1k2 = two radial terms, as Zhang).")
@click.option("--fix-aspect", is_flag=True, help="Keep fx/fy fixed at 1 (square pixels), as OpenCV's sample.")
@click.option("--corners", "corner_files", multiple=True, type=click.Path(dir_okay=False),
              help="Corner file per view (rows of x y pairs, e.g. Zhang's data1.txt) instead of IMAGES; repeat.")
@click.option("--model-points", type=click.Path(dir_okay=False), default=None,
              help="Target points for --corners: rows of x y pairs (Z = 0) or x y z.")
@options.image_size("WIDTHxHEIGHT of the images the corner files come from.")
@click.option("--draw", "draw_dir", type=click.Path(file_okay=False), default=None,
              help="Write each image with its detected corners to this folder (PNG; created if missing).")
@options.progress
@click.option("--zoom", type=float, default=None, help="Zoom value of these images: adds a zoom step.")
@click.option("--model", "model_file", type=click.Path(dir_okay=False), default=None,
              help="Add the result as zoom step --zoom to this model file (in place unless -o; "
                   "`ptzcal model init` makes one).")
@click.option("--replace", is_flag=True, help="Replace an existing zoom step at the same zoom value.")
@click.option("--name", "camera_name", default="camera", show_default=True, help="camera_name of a new model.")
@options.output
@options.fmt()
def calibrate(images, board, square, detector, dist_model, fix_aspect, corner_files, model_points, image_size,
              draw_dir, progress, zoom, model_file, replace, camera_name, output, fmt):
    """Calibrate intrinsics and distortion from chessboard IMAGES (or --corners files).

    Writes a ptzcal model file (stdout or -o) with the intrinsics, distortion, their standard errors,
    the RMS reprojection error, and a `calibration` block: per-image RMS, images whose board was not
    found. With --zoom Z --model FILE the result becomes zoom step Z of FILE instead (written in
    place atomically, or to -o) and the step is printed.

    \b
    Examples:
      ptzcal calibrate left*.jpg --chessboard 9x6 --square 25mm -o cam.yaml --draw corners/
      ptzcal calibrate --corners data1.txt --corners data2.txt ... --model-points Model.txt \\
          --image-size 640x480 --dist-model k1k2
    """
    from ..chessboard import calibrate_corner_files, calibrate_images, parse_board, parse_length
    from ..io.atomic import make_output_folder, write_png
    from ..io.camera_files import provenance

    _check_usage(images, board, corner_files, model_points, image_size, model_file, zoom, draw_dir)
    base = _load_base_model(model_file)
    if images:
        cols, rows = parse_board(board)
        square_m = None if square is None else parse_length(square)
        if draw_dir:
            make_output_folder(draw_dir)
        with _progress_reporter(images, progress, draw_dir, (cols, rows)) as on_image:
            result = calibrate_images(images, (cols, rows), square_m, detector, dist_model, fix_aspect, on_image)
    else:
        result = calibrate_corner_files(corner_files, model_points, image_size, dist_model, fix_aspect)
    for image_file, picture in result.drawings() if draw_dir and images else ():
        write_png(_drawn_name(draw_dir, image_file), picture)
    prov = provenance("ptzcal calibrate", list(corner_files) + ([model_points] if model_points else []) or
                      list(images))
    _write(result, base, model_file, zoom, replace, camera_name, prov, output, fmt)


def _check_usage(images, board, corner_files, model_points, image_size, model_file, zoom, draw_dir) -> None:
    """Usage errors (exit 2), before anything is read."""
    if model_file and zoom is None:
        raise click.UsageError("--model needs --zoom (the zoom value of the new step)")
    if bool(images) == bool(corner_files):
        raise click.UsageError("give chessboard IMAGES or --corners files (one of them)")
    if corner_files and not (model_points and image_size):
        raise click.UsageError("--corners needs --model-points and --image-size")
    if images and not board:
        raise click.UsageError("IMAGES need --chessboard COLSxROWS (inner corners)")
    if draw_dir:
        stems = [os.path.splitext(os.path.basename(f))[0] for f in images]
        if len(set(stems)) != len(stems):  # cam1/a.jpg and cam2/a.jpg would draw over each other
            dup = next(s for s in stems if stems.count(s) > 1)
            raise click.UsageError(f"--draw needs distinct image names: {dup!r} appears {stems.count(dup)} times")


def _load_base_model(model_file):
    """The model that --model edits, read before any work; a missing file says how to make one."""
    if not model_file:
        return None
    from ..errors import InputError
    from ..io.camera_files import load_model

    if not os.path.exists(model_file):
        raise InputError("model file not found: make it first with `ptzcal model init` (e.g. ptzcal model init "
                         "--fx F --image-size WxH -o MODEL), or leave out --model to write a new model with -o",
                         source=model_file)
    return load_model(model_file)


class _progress_reporter:  # noqa: N801 - a context manager used like a function
    """A progress bar on stderr (a terminal), one line per image (``--progress`` into a file or pipe), or
    nothing, and the --draw picture of each image whose board was not found (staged at once, while the image is
    in memory); yields the ``on_image`` callback of :func:`ptzcal.chessboard.detect_boards`."""

    def __init__(self, images, progress, draw_dir, board):
        self.draw_dir, self.board = draw_dir, board
        self.tty, self.total = sys.stderr.isatty(), len(images)
        self.show = progress if progress is not None else self.tty
        self.bar = options.progress_bar(self.total, "detecting corners", self.show)

    def __enter__(self):
        self.bar.__enter__()
        return self.on_image

    def __exit__(self, *exc):
        return self.bar.__exit__(*exc)

    def on_image(self, k, path, gray, corners) -> None:
        from ..chessboard import draw_not_found
        from ..io.atomic import write_png

        found = corners is not None
        if self.draw_dir and not found:
            write_png(_drawn_name(self.draw_dir, path), draw_not_found(gray, self.board, path))
        self.bar.update(1, os.path.basename(path))
        if self.show and not self.tty:  # --progress into a log: one line per image
            click.echo(f"detecting corners {k}/{self.total}: {path}: {'found' if found else 'not found'}", err=True)


def _drawn_name(draw_dir, image_file) -> str:
    return os.path.join(draw_dir, os.path.splitext(os.path.basename(image_file))[0] + "_corners.png")


def _write(result, base, model_file, zoom, replace, camera_name, prov, output, fmt) -> None:
    """A new model (stdout or -o), or the model file with the new zoom step (in place or -o) and the step
    on stdout."""
    from ..io.atomic import write_text
    from ..io.camera_files import dumps_ptzcal
    from ..io.output import dumps, emit_text, to_builtin

    if base is not None:
        updated = result.add_to(base, zoom, replace_existing=replace, provenance=prov)
        write_text(output if output not in (None, "-") else model_file, dumps_ptzcal(updated), edits=model_file)
        step = result.zoom_step(zoom, prov)
        emit_text(dumps(to_builtin({"zoom_step": {"zoom": step.zoom, **result.calibration.intrinsics.as_dict(),
                                                  **step.extra}}), fmt))
        return
    emit_text(dumps_ptzcal(result.as_model(camera_name, zoom, prov), fmt=fmt), output)
