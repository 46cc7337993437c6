"""``ptzcal calibrate``: intrinsics and distortion from chessboard images or corner files (Zhang's method)."""

from __future__ import annotations

import os
import sys

import click

from ..chessboard import DIST_MODELS
from . import options


def _drawn_name(draw_dir, image_file) -> str:
    return os.path.join(draw_dir, os.path.splitext(os.path.basename(image_file))[0] + "_corners.png")


def _draw_found(draw_dir, names, corners, model_points, result, board) -> None:
    """Each image whose board was found, with its corners, the calibrated camera's reprojection errors
    (x20) and its RMS, as ``<name>_corners.png`` in ``draw_dir`` (read again: no image kept in memory)."""
    import cv2
    import numpy as np

    from ..drawing import draw_corners
    from ..io.atomic import write_png
    from ..io.images import read_image

    intr = result.intrinsics
    dist = np.asarray(intr.distortion, dtype=np.float64)
    for f, c, rvec, tvec, rms in zip(names, corners, result.rotation_vectors, result.translations,
                                     result.per_view_rms_px, strict=True):  # per image, not per point
        proj, _ = cv2.projectPoints(model_points, rvec, tvec, intr.K, dist if dist.size else None)
        err = np.linalg.norm(proj.reshape(-1, 2) - c, axis=1)
        caption = (f"{os.path.basename(f)}: {len(c)} corners, RMS {rms:.2f} px, worst {err.max():.2f} px "
                   f"(magenta: error x20)")
        write_png(_drawn_name(draw_dir, f), draw_corners(read_image(f), board, c, proj.reshape(-1, 2), caption))


@click.command(name="calibrate")
@click.argument("images", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--chessboard", "board", default=None, help="Inner corners COLSxROWS, e.g. 9x6 (with IMAGES).")
@click.option("--square", default="1", show_default=True,
              help="Square size: 25mm, 2.5cm, 0.025m or a plain number (metres). Does not change the intrinsics.")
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
              help="Write each image with its detected corners to this folder (PNG).")
@click.option("--progress/--no-progress", default=None, help="Progress bar on stderr (default: when a terminal).")
@click.option("--zoom", type=float, default=None, help="Zoom value of these images: adds a zoom step.")
@click.option("--model", "model_file", type=click.Path(dir_okay=False), default=None,
              help="Add the result as zoom step --zoom to this model file (in place unless -o).")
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
      ptzcal calibrate left*.jpg --chessboard 9x6 --square 25mm -o cam.yaml
      ptzcal calibrate --corners data1.txt --corners data2.txt ... --model-points Model.txt \\
          --image-size 640x480 --dist-model k1k2
    """
    import numpy as np

    from ..chessboard import board_points, corners_from_rows, detect_corners, parse_board, parse_length
    from ..chessboard import calibrate as run
    from ..drawing import draw_corners
    from ..errors import InputError
    from ..io.atomic import write_png, write_text
    from ..io.camera_files import dumps_ptzcal, load_model, provenance
    from ..io.output import dumps, emit_text, to_builtin
    from ..model import PTZModel, ZoomStep

    if model_file and zoom is None:
        raise click.UsageError("--model needs --zoom (the zoom value of the new step)")
    if bool(images) == bool(corner_files):
        raise click.UsageError("give chessboard IMAGES or --corners files (one of them)")
    if draw_dir:
        stems = [os.path.splitext(os.path.basename(f))[0] for f in images]
        if len(set(stems)) != len(stems):  # cam1/a.jpg and cam2/a.jpg would draw over each other
            dup = next(s for s in stems if stems.count(s) > 1)
            raise click.UsageError(f"--draw needs distinct image names: {dup!r} appears {stems.count(dup)} times")
    info: dict = {"dist_model": dist_model}
    names: list[str] = []
    not_found: list[str] = []
    obj_list, img_list = [], []
    if corner_files:
        if not model_points or not image_size:
            raise click.UsageError("--corners needs --model-points and --image-size")
        from ..io.text import read_table

        size = image_size
        def points_in(table, path, dims):
            try:
                return corners_from_rows(table, dims)
            except InputError as exc:
                raise exc.with_source(str(path)) from None

        table = read_table(model_points)
        model = points_in(table, model_points, 3 if table.shape[1] == 3 else 2)
        if model.shape[1] == 2:
            model = np.hstack([model, np.zeros((model.shape[0], 1))])
        for f in corner_files:
            pts = points_in(read_table(f), f, 2)
            if pts.shape[0] != model.shape[0]:
                raise InputError(f"holds {pts.shape[0]} corners but {model_points} holds {model.shape[0]} "
                                 "target points (same order expected)", source=f)
            obj_list.append(model)
            img_list.append(pts)
            names.append(str(f))
        info.update(model_points=str(model_points), corner_files=len(corner_files))
    else:
        if not board:
            raise click.UsageError("IMAGES need --chessboard COLSxROWS (inner corners)")
        from ..io.images import read_image

        cols, rows = parse_board(board)
        square_m = parse_length(square)
        model = board_points(cols, rows, square_m)
        info.update(chessboard=f"{cols}x{rows}", square_size_m=square_m, detector=detector)
        if draw_dir and not os.path.isdir(draw_dir):
            raise InputError(f"--draw folder does not exist: {draw_dir}")
        size = None
        tty = sys.stderr.isatty()
        show = progress if progress is not None else tty
        with click.progressbar(images, label="detecting corners", file=sys.stderr, hidden=not (show and tty),
                               item_show_func=lambda f: os.path.basename(f) if f else None) as bar:
            for k, f in enumerate(bar, start=1):  # one image at a time: detection is per image
                gray = read_image(f)
                hw = (gray.shape[1], gray.shape[0])
                if size is None:
                    size = hw
                elif hw != size:
                    raise InputError(f"image is {hw[0]}x{hw[1]}, the first image is {size[0]}x{size[1]}", source=f)
                corners = detect_corners(gray, (cols, rows), detector)
                if show and not tty:  # --progress into a log: one line per image
                    click.echo(f"detecting corners {k}/{len(images)}: {f}: "
                               f"{'found' if corners is not None else 'not found'}", err=True)
                if corners is None:
                    not_found.append(str(f))
                    if draw_dir:
                        write_png(_drawn_name(draw_dir, f), draw_corners(gray, (cols, rows), None,
                                                                          caption=os.path.basename(f)))
                    continue
                obj_list.append(model)
                img_list.append(corners)
                names.append(str(f))
        info["not_found"] = not_found
        if len(img_list) < 2:
            from ..errors import DegenerateDataError

            raise DegenerateDataError(f"the {cols}x{rows} board was found in {len(img_list)} of {len(images)} "
                                      "images; calibration needs at least 2 views")
    result = run(obj_list, img_list, size, dist_model=dist_model, fix_aspect=fix_aspect)
    if draw_dir and images:
        _draw_found(draw_dir, names, img_list, model, result, (cols, rows))
    info.update(views=result.views, points=result.points,  # the overall RMS is reprojection_rms_px
                per_image=[{"file": n, "rms_px": float(r)} for n, r in zip(names, result.per_view_rms_px,
                                                                              strict=True)])
    inputs = list(corner_files) + ([model_points] if model_points else []) or list(images)
    prov = provenance("ptzcal calibrate", inputs)
    if zoom is not None:
        step = ZoomStep.from_intrinsics(zoom, result.intrinsics, extra={
            "standard_errors": result.standard_errors, "reprojection_rms_px": result.rms_px,
            "calibration": info, "provenance": prov})
        if model_file:
            base = load_model(model_file)
            if base.image_width is not None and (base.image_width, base.image_height) != tuple(size):
                raise InputError(f"the model is for {base.image_width}x{base.image_height} images, these are "
                                 f"{size[0]}x{size[1]}", source=model_file, key="image_width")
            updated = base.with_zoom_step(step, replace_existing=replace)
            write_text(output if output not in (None, "-") else model_file, dumps_ptzcal(updated), edits=model_file)
            emit_text(dumps(to_builtin({"zoom_step": {"zoom": step.zoom, **result.intrinsics.as_dict(),
                                                      **step.extra}}), fmt))
            return
        new = PTZModel(camera_name=camera_name, intrinsics=result.intrinsics, zoom_table=(step,),
                       standard_errors=result.standard_errors, reprojection_rms_px=result.rms_px, provenance=prov,
                       extra={"calibration": info})
    else:
        new = PTZModel(camera_name=camera_name, intrinsics=result.intrinsics, standard_errors=result.standard_errors,
                       reprojection_rms_px=result.rms_px, provenance=prov, extra={"calibration": info})
    emit_text(dumps_ptzcal(new, fmt=fmt), output)
