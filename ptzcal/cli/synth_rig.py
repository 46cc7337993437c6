"""``ptzcal synth rig``: a known camera viewing a non-planar 3D rig (points file + truth file)."""

from __future__ import annotations

import click

from . import options


@click.command()
@options.seed
@click.option("--points", "n_points", type=click.IntRange(min=6), default=60, show_default=True,
              help="Number of rig points.")
@click.option("--noise", "noise_px", type=click.FloatRange(min=0), default=0.5, show_default=True, metavar="PX",
              help="Standard deviation of Gaussian pixel noise.")
@click.option("--outliers", "outlier_fraction", type=click.FloatRange(0, 1, max_open=True), default=0.0,
              show_default=True, metavar="FRACTION", help="Fraction of points given a random wrong pixel.")
@click.option("--focal", "focal_px", type=click.FloatRange(min=0, min_open=True), default=1000.0, show_default=True,
              metavar="PX", help="Focal length fx in pixels.")
@click.option("--aspect", type=click.FloatRange(min=0, min_open=True), default=1.0, show_default=True,
              help="fy / fx.")
@click.option("--skew", type=float, default=0.0, show_default=True, metavar="PX", help="Skew K[0, 1] in pixels.")
@options.image_size("Image size.", default="1280x960", minimum=16)
@click.option("--a34-zero", is_flag=True, help="Put the world origin on the camera's principal plane (a34 = 0).")
@click.option("--truth", "truth_file", type=click.Path(dir_okay=False), default=None,
              help="Write the true camera (K, R, T, camera_matrix, camera_center, noise) to this YAML file.")
@options.output
def rig(seed, n_points, noise_px, outlier_fraction, focal_px, aspect, skew, image_size, a34_zero, truth_file,
        output):
    """Points on three faces of a box corner seen by a known camera.

    Writes rows `X Y Z u v` with a header (to -o FILE or stdout) and, with --truth, the true camera.
    The same --seed gives the same data.
    """
    from ..io.atomic import write_text
    from ..io.output import dumps, emit_text
    from ..io.points import format_points_table
    from ..synth.rig import make_rig

    r = make_rig(seed, n_points=n_points, noise_px=noise_px, outlier_fraction=outlier_fraction, focal_px=focal_px,
                 image_size=image_size, skew=skew, aspect=aspect, a34_zero=a34_zero)
    text = format_points_table(r.world, r.image)
    truth = dict(r.truth(), seed=seed, a34_zero=a34_zero)
    if truth_file:
        write_text(truth_file, dumps(truth))
    emit_text(text, output)
