"""``ptzcal synth fleet``: a synthetic fleet of cameras with known drift, for ``ptzcal fleet check``."""

from __future__ import annotations

import click

from . import options
from .options import FiniteFloat


@click.command()
@click.argument("n_cameras", type=click.IntRange(min=1, max=100_000))
@click.option("--photo", type=click.Path(dir_okay=False), required=True,
              help="A real photograph: every preset looks at a part of it.")
@click.option("-o", "--output", type=click.Path(file_okay=False), required=True,
              help="Folder to write into (created): manifest.csv, truth.csv, camera.yaml and the frames.")
@click.option("--presets", type=click.IntRange(min=1, max=1000), default=2, show_default=True)
@options.image_size("Size of every frame.", default="640x480")
@click.option("--focal", "focal_px", type=FiniteFloat(minimum=0.0), default=700.0, show_default=True,
              help="Focal length in pixels (square pixels, centred principal point).")
@click.option("--drifted", "drifted_fraction", type=click.FloatRange(0.0, 1.0), default=0.3, show_default=True,
              help="Fraction of cameras whose head drifted.")
@click.option("--max-drift", "max_drift_deg", type=FiniteFloat(minimum=0.0), default=2.0, show_default=True,
              help="Largest drift in degrees (drifts are uniform from 0.2 to this).")
@click.option("--zoomed", "zoomed_fraction", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Fraction of cameras whose zoom also changed (current frame at another focal length).")
@click.option("--max-zoom-change", type=click.FloatRange(0.01, 0.5), default=0.03, show_default=True,
              help="Largest zoom change, a fraction of the focal length (changes are uniform from 0.01 to this, "
              "either way).")
@click.option("--broken", type=click.IntRange(min=0), default=0, show_default=True,
              help="Cameras with a broken job (missing, corrupt, blank frame, in turn).")
@options.seed
@options.fmt()
def fleet(n_cameras, photo, output, presets, image_size, focal_px, drifted_fraction, max_drift_deg, zoomed_fraction,
          max_zoom_change, broken, seed, fmt):
    """N_CAMERAS cameras, each with --presets presets: reference and current frames, and the true drift."""
    import os

    from ..io.fleet_files import write_synth_fleet
    from ..io.images import read_image
    from ..synth.fleet import make_fleet

    img = read_image(photo, gray=False)
    made = make_fleet(img, n_cameras, seed=seed, presets=presets, size=image_size, focal_px=focal_px,
                      drifted_fraction=drifted_fraction, max_drift_deg=max_drift_deg, broken=broken,
                      zoomed_fraction=zoomed_fraction, max_zoom_change=max_zoom_change)
    os.makedirs(output, exist_ok=True)
    paths = write_synth_fleet(output, made)
    options.emit({"cameras": n_cameras, "presets": len(made.presets), **paths}, None, fmt)
