"""``ptzcal estimate``: the 3x4 camera matrix from 3D points and their pixels (see docs/estimate.md)."""

from __future__ import annotations

import click

from . import options


@click.command()
@options.input_file("points", required=False)
@click.option("--world", "world_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="World points file (rows X Y Z), with --image.")
@click.option("--image", "image_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Image points file (rows u v, same order as --world).")
@click.option("--method", type=click.Choice(["dlt", "pinv"]), default="dlt", show_default=True,
              help="dlt: normalized homogeneous DLT (robust); pinv: textbook pseudo-inverse with a34 = 1.")
@click.option("--refine/--no-refine", default=True, show_default=True,
              help="Levenberg-Marquardt on the reprojection error, with standard errors.")
@click.option("--free-skew", is_flag=True, help="Estimate the skew too (default: zero skew).")
@click.option("--ransac", "ransac_px", type=click.FloatRange(min=0, min_open=True), default=None, metavar="PX",
              help="Robust estimation: RANSAC over 6-point samples with this inlier threshold (px).")
@click.option("--with-points", is_flag=True, help="Embed the world and image points in the output.")
@click.option("--residuals", is_flag=True,
              help="Also write residuals_px: each point's reprojection error (px), in input order.")
@options.seed
@options.output
@options.fmt()
def estimate(points, world_file, image_file, method, refine, free_skew, ransac_px, with_points, residuals, seed, output,
             fmt):
    """Estimate the camera matrix P = K [R | T] from >= 6 non-coplanar 3D-2D correspondences.

    POINTS is a file of rows `X Y Z u v` (whitespace or commas, optional header, # comments; `-` for
    stdin) or YAML/JSON with `world` and `image` lists; or give --world and --image. Pixels: u right,
    v down. The output camera_matrix is scaled so its third row's first three entries have unit norm
    and the points have positive depth; points_centroid (centroid of the inliers) is in front of the
    camera, for `ptzcal decompose`.

    Example: ptzcal estimate samples/rig.txt | ptzcal decompose -
    """
    from ..errors import PtzcalError
    from ..geometry.dlt import estimate as run_estimate
    from ..io.points import read_correspondences

    # usage errors (exit 2), as click's own: which inputs were given
    if points is not None and (world_file is not None or image_file is not None):
        raise click.UsageError("give either POINTS or --world and --image, not both")
    if points is None and (world_file is None or image_file is None):
        raise click.UsageError("no input: give a POINTS file (rows X Y Z u v, or - for stdin) or both --world "
                               "and --image")
    world, image, source = read_correspondences(points, world_file, image_file)
    try:
        result = run_estimate(world, image, method=method, refine=refine, free_skew=free_skew,
                              ransac_px=ransac_px, rng=seed)
    except PtzcalError as exc:
        raise exc.with_source(source) from None
    out = result.as_dict(world, image, residuals=residuals) if with_points else result.as_dict(residuals=residuals)
    options.emit(out, output, fmt)
