"""``ptzcal decompose``: split a 3x4 camera matrix into intrinsics, rotation, translation, centre, orientation.

Thin layer: read (:mod:`ptzcal.io.matrices`), decompose (:func:`ptzcal.geometry.decompose.decompose`), emit.
"""

from __future__ import annotations

import click

from ..errors import PtzcalError
from . import options


@click.command()
@options.input_file("matrix_file")
@click.option("--method", type=click.Choice(["trucco", "rq"]), default="trucco", show_default=True,
              help="trucco: Trucco-Verri / Strat steps (zero skew, nearest rotation); "
                   "rq: RQ decomposition of M[:, :3] (also recovers skew).")
@click.option("--world-up", type=click.Choice(["z", "-z", "y", "-y", "x", "-x"]), default="z", show_default=True,
              help="World axis pointing up, for the orientation: tilt_deg = elevation of the optical axis above the "
                   "horizontal plane (positive looking up); pan_deg = its azimuth, 0 along +Y when up is z or -z, "
                   "along +Z when up is x, -x, y or -y, positive turning right (clockwise seen from above, like a "
                   "compass and like the head's pan); roll_deg = rotation about the optical axis, 0 with the "
                   "camera x axis level and y axis down, positive turning x towards y.")
@click.option("--points", "points_file", type=click.Path(dir_okay=False), default=None,
              help="World points in front of the camera (rows X Y Z [u v]) to choose the sign of the matrix.")
@options.image_size("Record image_width/image_height, so the output serves as an --intrinsics file.")
@click.option("--frame", type=click.Choice(["opencv", "trucco"]), default="opencv", show_default=True,
              help="Camera frame of rotation/translation: opencv (x right, y down) or trucco (x, y negated).")
@options.output
@options.fmt()
def decompose(matrix_file, method, world_up, points_file, image_size, frame, output, fmt):
    """Decompose the 3x4 camera matrix in MATRIX_FILE (or - for stdin) into fx, fy, ox, oy, skew, R, T, C.

    MATRIX_FILE is YAML/JSON with camera_matrix (e.g. the output of `ptzcal estimate`) or a text file of
    3 rows of 4 numbers. Any non-zero scale or sign of the matrix gives the same answer: the sign is chosen so
    the points (--points, or the file's points_centroid) are in front of the camera, else so the world origin
    is (reported as sign_rule). R, T are world-to-camera (X_cam = R X + T), C the camera centre in world units.
    With the file's camera_matrix_covariance (written by `ptzcal estimate`) the output carries standard_errors
    of the intrinsics, the orientation, the rotation, the centre and the translation (first order).

    \b
    Example:
      ptzcal estimate samples/rig.txt | ptzcal decompose - --image-size 1280x960
    """
    import warnings

    from ..errors import PtzcalWarning
    from ..geometry.decompose import decompose as run
    from ..io.matrices import COVARIANCE_KEY, read_camera_matrix, read_world_points
    from ..io.text import source_name

    cam = read_camera_matrix(matrix_file)
    if cam.unpropagated:
        warnings.warn(f"{cam.source}: {', '.join(cam.unpropagated)} not propagated: the file has no {COVARIANCE_KEY} "
                      "(re-run ptzcal estimate to get the decomposition's standard errors)", PtzcalWarning,
                      stacklevel=1)
    points = cam.points
    source = cam.source
    if points_file is not None:
        points = read_world_points(points_file)
        source = f"{cam.source} with points {source_name(points_file)}"
    try:
        result = run(cam.matrix, method=method, world_up=world_up, points=points, image_size=image_size,
                     frame=frame, covariance=cam.covariance)
    except PtzcalError as exc:
        raise exc.with_source(source) from None
    options.emit(result.as_dict(), output, fmt)
