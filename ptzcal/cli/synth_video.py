"""``ptzcal synth video``: a rendered PTZ video with known truth (pure rotations and zoom over a real photograph)."""

from __future__ import annotations

import click

from . import options
from .options import FiniteFloat


def _ranges(ctx, param, value):
    out = []
    for v in value:
        try:
            a, b = (int(x) for x in v.split(":"))
        except ValueError:
            raise click.BadParameter(f"expected FIRST:LAST frame numbers, got {v!r}") from None
        if not 0 <= a <= b:
            raise click.BadParameter(f"expected 0 <= FIRST <= LAST, got {v!r}")
        out.append((a, b))
    return tuple(out)


def _coefficients(ctx, param, value):
    """``--distortion k1,k2,p1,p2[,k3...]`` as a tuple of floats (None when absent), checked as every camera file's
    distortion is (:func:`ptzcal.synth.video.frame_distortions`)."""
    if value is None:
        return None
    from ..synth.video import frame_distortions

    coeffs = options.float_list()(ctx, param, value)
    options.usage_check(None, frame_distortions, coeffs, 1)
    return coeffs


#: options that shape a generated trajectory, and those that read a recorded one (--trajectory): parameter -> option
_GENERATED = {"focal_px": "--focal", "zoom_ratio": "--zoom-ratio", "pan_amplitude_deg": "--pan-amplitude",
              "tilt_amplitude_deg": "--tilt-amplitude", "tilt0_deg": "--start-tilt"}
_RECORDED = {"step": "--step", "focal_scale": "--focal-scale"}


def _check_trajectory_options(ctx: click.Context, recorded: bool, occluders: float) -> None:
    """A usage error for an option the chosen trajectory would read and ignore: the generated path's options with
    --trajectory (and --seed, which then only draws the occluders), --step and --focal-scale without it."""
    from click.core import ParameterSource

    def given(names):
        return [opt for name, opt in names.items()
                if ctx.get_parameter_source(name) not in (ParameterSource.DEFAULT, ParameterSource.DEFAULT_MAP)]

    if recorded:
        ignored = given(_GENERATED) + (given({"seed": "--seed"}) if occluders == 0 else [])
        if ignored:
            raise click.UsageError(f"{ignored[0]} shapes a generated trajectory (--seed: and the occluders), and "
                                   f"--trajectory gives a recorded one: give one or the other")
    elif given(_RECORDED):
        raise click.UsageError(f"{given(_RECORDED)[0]} applies to a recorded trajectory: give --trajectory too")


@click.command()
@click.argument("photo", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), callback=options.check_output,
              help="The video (MPEG-4, .mp4).")
@click.option("--truth", "truth_out", required=True, type=click.Path(dir_okay=False), callback=options.check_output,
              help="The truth CSV, in the format ptzcal track writes.")
@options.image_size("Frame size.", default="1280x720", minimum=16)
@click.option("--frames", "n_frames", type=click.IntRange(min=2), default=300, show_default=True,
              help="Frames of a generated trajectory (at most this many of a recorded one).")
@click.option("--fps", type=FiniteFloat(minimum=0.0), default=30.0, show_default=True)
@click.option("--trajectory", "trajectory_file", type=click.Path(dir_okay=False), default=None,
              help="Recorded trajectory (rows [name] pan_deg tilt_deg focal_px, e.g. the UBC basketball data) "
                   "instead of a generated one.")
@click.option("--step", type=click.IntRange(min=1), default=10, show_default=True,
              help="Video frames between two rows of --trajectory (interpolated by a cubic spline).")
@click.option("--focal-scale", type=FiniteFloat(minimum=0.0), default=1.0, show_default=True,
              help="Multiply the recorded focal lengths (a recording made for another image width).")
@click.option("--focal", "focal_px", type=FiniteFloat(minimum=0.0), default=1100.0, show_default=True,
              help="Generated trajectory: focal length at the start (px).")
@click.option("--zoom-ratio", type=FiniteFloat(minimum=0.0), default=1.6, show_default=True,
              help="Generated trajectory: largest focal / starting focal.")
@click.option("--pan-amplitude", "pan_amplitude_deg", type=FiniteFloat(), default=20.0, show_default=True)
@click.option("--tilt-amplitude", "tilt_amplitude_deg", type=FiniteFloat(), default=5.0, show_default=True)
@click.option("--start-tilt", "tilt0_deg", type=FiniteFloat(), default=-5.0, show_default=True,
              help="Generated trajectory: tilt at the start (deg).")
@click.option("--occluders", type=click.FloatRange(0.0, 0.9), default=0.0, show_default=True,
              help="Fraction of the frame covered by moving textured rectangles (outliers to the rotation).")
@click.option("--jpeg-quality", type=click.IntRange(1, 100), default=90, show_default=True,
              help="Each frame through JPEG at this quality before the MPEG-4 encoder.")
@click.option("--cut", "cuts", multiple=True, callback=_ranges, metavar="FIRST:LAST",
              help="Frames showing another scene (a cut away and back): the truth says lost there. Repeatable.")
@click.option("--distortion", callback=_coefficients, default=None, metavar="K1,K2,P1,P2[,K3...]",
              help="OpenCV distortion coefficients of the lens (4, 5, 8, 12 or 14), applied at every focal length.")
@options.seed
@options.fmt()
def video(photo, output, truth_out, image_size, n_frames, fps, trajectory_file, step, focal_scale, focal_px,
          zoom_ratio, pan_amplitude_deg, tilt_amplitude_deg, tilt0_deg, occluders, jpeg_quality, cuts, distortion,
          seed, fmt):
    """Render a video of a PTZ camera turning and zooming over PHOTO, and its truth CSV.

    PHOTO is mapped onto the sphere of viewing directions (equirectangular, about the trajectory's mean pan and
    tilt), so every frame is an exact rotation and zoom of one scene. The truth CSV has the track columns
    (absolute pan and tilt, roll 0, standard errors 0, status truth, or lost in --cut frames). Prints a summary.
    """
    from ..io.images import read_image
    from ..synth.video import check_cuts, check_video_size, mpeg4_fps, write_video

    options.usage_check("--image-size", check_video_size, image_size)
    options.usage_check("--fps", mpeg4_fps, fps)
    _check_trajectory_options(click.get_current_context(), trajectory_file is not None, occluders)
    if trajectory_file is None:   # a recorded trajectory's frame count is known once it is read (write_video)
        options.usage_check("--cut", check_cuts, cuts, n_frames)

    summary = write_video(read_image(photo, gray=False), output, truth_out, size=image_size, n_frames=n_frames,
                          fps=fps, trajectory_file=trajectory_file, step=step, focal_scale=focal_scale,
                          focal_px=focal_px, zoom_ratio=zoom_ratio, pan_amplitude_deg=pan_amplitude_deg,
                          tilt_amplitude_deg=tilt_amplitude_deg, tilt0_deg=tilt0_deg, occluded=occluders,
                          jpeg_quality=jpeg_quality, cuts=cuts, seed=seed, distortion=distortion)
    options.emit(summary, None, fmt)
