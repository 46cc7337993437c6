"""``ptzcal synth sweep``: a multi-image PTZ sweep with commanded device units, zoom steps and known truth."""

from __future__ import annotations

import click

from . import options


@click.command()
@options.seed
@click.option("--frames", "n_frames", type=click.IntRange(min=2), default=8, show_default=True,
              help="Number of frames of the generated raster (ignored with --commands).")
@click.option("--points", "n_points", type=click.IntRange(min=1), default=60, show_default=True,
              help="Matched pixels per pair of consecutive frames (fewer when they overlap less).")
@click.option("--noise", "noise_px", type=click.FloatRange(min=0), default=0.5, show_default=True, metavar="PX",
              help="Standard deviation of the Gaussian noise on every matched pixel.")
@options.image_size("Image size of the default camera.", default="1920x1080", minimum=16)
@click.option("--focal-range", default="1400,4200", show_default=True, callback=options.float_list(2),
              metavar="MIN,MAX",
              help="Focal length (px) at zoom 0 and zoom 1 of the default camera (geometric in between).")
@click.option("--zoom", "zooms", default="0", show_default=True, callback=options.float_list(), metavar="Z1,Z2,...",
              help="Zoom values of the raster: the frames are split into one block per value.")
@click.option("--pan-range", default="-20,20", show_default=True, callback=options.float_list(2), metavar="MIN,MAX",
              help="Pan (deg, positive right) from the first to the last frame of the raster.")
@click.option("--tilt-range", default="-10,-2", show_default=True, callback=options.float_list(2), metavar="MIN,MAX",
              help="Tilt (deg, positive up) from the first to the last frame of the raster.")
@click.option("--commands", "commands_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Commanded frames instead of the raster: rows `device_pan device_tilt zoom`.")
@click.option("--trajectory", "trajectory_file", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="A recorded trajectory (rows `[name] pan_deg tilt_deg focal_px`, e.g. "
                   "../shared/data/ptz-basketball/seq1.txt); --frames picks evenly spaced frames.")
@click.option("--model", "model_file", type=click.Path(dir_okay=False), default=None,
              help="The true camera: a ptzcal model file with ptz.pan, ptz.tilt and a zoom table "
                   "(default: the built-in camera, see docs/synth-sweep.md).")
@click.option("--model-out", type=click.Path(dir_okay=False), default=None,
              help="Write the true PTZ model (ptzcal model file) here.")
@click.option("--matches", "matches_prefix", default=None, metavar="PREFIX",
              help="Write the matched pixels of frames i, i+1 to PREFIX_<i>_<i+1>.txt (rows u1 v1 u2 v2).")
@click.option("--unit-pairs", "units_prefix", default=None, metavar="PREFIX",
              help="Write PREFIX_pan.txt and PREFIX_tilt.txt: rows `device deg` (for `ptzcal model fit-units`).")
@click.option("--angle-noise", type=click.FloatRange(min=0), default=0.0, show_default=True, metavar="DEG",
              help="Gaussian noise on the measured angles of --unit-pairs.")
@click.option("--photo", "photo_file", type=click.Path(dir_okay=False, exists=False), default=None,
              help="Render every frame from this photograph (taken at pan = tilt = 0) into --render DIR.")
@click.option("--photo-focal", type=click.FloatRange(min=0, min_open=True), default=None, metavar="PX",
              help="Focal length of --photo (square pixels, centred principal point); default: zoom-0 focal.")
@click.option("--render", "render_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the rendered frames frame_<i>.png (needs --photo).")
@click.option("--k1", "k1_range", default=None, callback=options.float_list(2), metavar="WIDE,TELE",
              help="Radial distortion k1 of the default camera at zoom 0 and zoom 1 (linear in zoom; default none).")
@click.option("--tilt-axis-error", "tilt_axis_error_deg", type=float, default=0.0, show_default=True, metavar="DEG",
              help="The head's tilt axis leans this far towards the pan axis (docs/synth-sweep.md).")
@click.option("--base-roll", "base_roll_deg", type=float, default=0.0, show_default=True, metavar="DEG",
              help="The camera image rolled this far about the optical axis relative to the head.")
@click.option("--jpeg-quality", type=click.IntRange(1, 100), default=None, metavar="Q",
              help="Pass every rendered frame through JPEG compression at quality Q (needs --photo).")
@click.option("--occluders", "occluder_fraction", type=click.FloatRange(0, 1), default=0.0, show_default=True,
              metavar="FRACTION", help="Paste moving textured boxes into this fraction of the rendered frames.")
@click.option("--grid", default=None, metavar="COLSxROWS",
              help="Instead of the raster: at each --zoom value a grid of COLS pans by ROWS tilts around the middle of "
                   "--tilt-range, 0.3 field of view apart, in snake order (a self-calibration sweep).")
@click.option("--readings", "readings_out", type=click.Path(dir_okay=False), default=None,
              help="Write the readings table of the rendered frames (`file pan_device tilt_device zoom_device`, the "
                   "input of `ptzcal selfcal`).")
@options.output
def sweep(seed, n_frames, n_points, noise_px, image_size, focal_range, zooms, pan_range, tilt_range, commands_file,
          trajectory_file, model_file, model_out, matches_prefix, units_prefix, angle_noise,
          photo_file, photo_focal, render_dir, k1_range, tilt_axis_error_deg, base_roll_deg, jpeg_quality,
          occluder_fraction, grid, readings_out, output):
    """A PTZ sweep: commanded (device pan, device tilt, zoom) per frame with the true angles and intrinsics.

    Writes the truth (YAML, -o FILE or stdout): the true PTZ model (unit mappings, zoom table with distortion),
    the head's errors, one entry per frame (device_pan, device_tilt, zoom, pan_deg, tilt_deg, intrinsics,
    distortion, base_from_camera) and one per pair of consecutive frames (pan_deg and tilt_deg from the first
    to the second, first_tilt_deg, matches, matches_file). The same --seed gives the same data.
    """
    from ..synth import sweep as sw

    _check_usage(photo_file, render_dir, commands_file, trajectory_file, model_file, k1_range, jpeg_quality,
                 occluder_fraction)
    if grid and (commands_file or trajectory_file):
        raise click.UsageError("--grid replaces the raster: not with --commands or --trajectory")
    if readings_out and not render_dir:
        raise click.UsageError("--readings lists the rendered frames: give --photo and --render")
    model = _true_model(model_file, image_size, focal_range, k1_range)
    head = sw.HeadErrors(tilt_axis_error_deg, base_roll_deg)
    commanded = _grid(model, grid, zooms, tilt_range) if grid else _commanded(model, commands_file, trajectory_file,
                                                                            n_frames)
    s = sw.make_sweep(seed, n_frames=n_frames, n_points=n_points, noise_px=noise_px, model=model,
                      commanded=commanded, pan_range_deg=pan_range, tilt_range_deg=tilt_range, zooms=zooms, head=head)
    frames = s.frame_truth()
    occluded = _render(s, frames, photo_file, photo_focal, render_dir, jpeg_quality, occluder_fraction, seed)
    pairs = _pair_entries(s, matches_prefix)
    if model_out:
        from ..io.camera_files import write_model

        write_model(model_out, model)
    units = _unit_pair_files(s, units_prefix, angle_noise, seed)
    if readings_out:
        from ..io.atomic import write_text

        write_text(readings_out, "file pan_device tilt_device zoom_device\n" + "".join(
            f"{f['image']} {f['device_pan']:.10g} {f['device_tilt']:.10g} {f['zoom']:.10g}\n" for f in frames))
    from ..io.camera_files import mapping_from_model

    truth = {"seed": seed, "noise_px": noise_px, "points_per_pair": n_points, "frames_count": s.n_frames,
             "image_width": model.image_width, "image_height": model.image_height,
             "model": mapping_from_model(model), **({"head_errors": head.as_dict()} if head != sw.HeadErrors() else {}),
             "frames": frames, "pairs": pairs, **units}
    if render_dir and (jpeg_quality or occluder_fraction):
        truth["render"] = {"jpeg_quality": jpeg_quality, "occluded_frames": occluded}
    options.emit(truth, output, "yaml")


def _grid(model, grid, zooms, tilt_range):
    """Commanded rows of ``--grid COLSxROWS`` (whole device units)."""
    import re

    import numpy as np

    from ..synth import sweep as sw

    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", grid)
    if not m or min(int(m.group(1)), int(m.group(2))) < 1 or int(m.group(1)) * int(m.group(2)) * len(zooms) < 2:
        raise click.BadParameter(f"expected COLSxROWS (e.g. 4x3) making at least 2 frames, got {grid!r}",
                                 param_hint="--grid")
    cmd = sw.commanded_grid(model, zooms, int(m.group(1)), int(m.group(2)), float(np.mean(tilt_range)))
    cmd[:, :2] = np.round(cmd[:, :2])
    return cmd


def _check_usage(photo_file, render_dir, commands_file, trajectory_file, model_file, k1_range, jpeg_quality,
                 occluder_fraction) -> None:
    """Usage errors (exit 2) for options that go together or contradict each other."""
    if (photo_file is None) != (render_dir is None):
        raise click.UsageError("--photo and --render go together")
    if commands_file and trajectory_file:
        raise click.UsageError("give --commands or --trajectory, not both")
    if model_file and k1_range is not None:
        raise click.UsageError("--k1 sets the default camera's distortion: with --model the zoom table's "
                               "distortion is the truth")
    if (jpeg_quality is not None or occluder_fraction) and render_dir is None:
        raise click.UsageError("--jpeg-quality and --occluders act on rendered frames: give --photo and --render")


def _true_model(model_file, image_size, focal_range, k1_range):
    """The true camera: the --model file (checked for units and a zoom table) or the default camera."""
    from ..errors import InputError
    from ..io.camera_files import load_model
    from ..synth import sweep as sw

    if not model_file:
        return sw.default_model(image_size, focal_range, k1_range=k1_range or (0.0, 0.0))
    model = load_model(model_file)
    if model.pan_units is None or model.tilt_units is None or not model.zoom_table:
        raise InputError("a sweep model needs ptz.pan, ptz.tilt and a zoom table (ptz.zoom)", source=model_file)
    return model


def _commanded(model, commands_file, trajectory_file, n_frames):
    """Rows (device_pan, device_tilt, zoom) from --commands or --trajectory, or None for the raster."""
    if commands_file:
        from ..errors import PtzcalError
        from ..geometry.validate import as_points
        from ..io.text import read_table, source_name

        try:  # rows `device_pan device_tilt zoom`, finite (the file and row named, not the sweep's own check)
            return as_points(read_table(commands_file, 3), 3, "commanded values (device_pan device_tilt zoom)",
                             min_count=2)
        except PtzcalError as exc:
            raise exc.with_source(source_name(commands_file)) from None
    if trajectory_file:
        from ..io.trajectory import read_trajectory
        from ..synth import sweep as sw

        return sw.commanded_from_trajectory(model, *read_trajectory(trajectory_file), n_frames=n_frames)
    return None


def _render(s, frames, photo_file, photo_focal, render_dir, jpeg_quality, occluder_fraction, seed) -> list:
    """Render the frames into render_dir (frame_<i>.png, named in ``frames``); returns the occluded frames."""
    if not render_dir:
        return []
    from pathlib import Path

    import numpy as np

    from ..errors import InputError
    from ..io.atomic import write_png
    from ..io.images import read_image
    from ..synth import sweep as sw

    photo = read_image(photo_file, gray=False)
    if not Path(render_dir).is_dir():
        raise InputError("folder does not exist", source=render_dir)
    focal = photo_focal or s.intrinsics[0].fx
    images = sw.render_frames(s, photo, focal)
    occluded = sw.add_occluders(images, occluder_fraction, np.random.default_rng([seed, 2])) \
        if occluder_fraction else []
    for i, img in enumerate(images):
        if jpeg_quality is not None:  # after the occluders: they are part of the scene the camera saw
            img = sw.jpeg_roundtrip(img, jpeg_quality)
        name = f"frame_{i:02d}.png"
        write_png(Path(render_dir) / name, img)
        frames[i]["image"] = str(Path(render_dir) / name)
    return occluded


def _pair_entries(s, matches_prefix) -> list[dict]:
    """One truth entry per consecutive pair; with a prefix, its matches written to PREFIX_<i>_<j>.txt."""
    import numpy as np

    from ..io.atomic import write_text
    from ..io.points import format_points_table

    pairs = []
    for p in s.pairs:
        entry = {"first": p.first, "second": p.second, "pan_deg": p.pan_deg, "tilt_deg": p.tilt_deg,
                 "first_tilt_deg": p.first_tilt_deg, "matches": int(p.pts1.shape[0])}
        if matches_prefix:
            name = f"{matches_prefix}_{p.first:02d}_{p.second:02d}.txt"
            write_text(name, format_points_table(np.round(p.pts1, 6), np.round(p.pts2, 6), header="u1 v1 u2 v2"))
            entry["matches_file"] = name
        pairs.append(entry)
    return pairs


def _unit_pair_files(s, units_prefix, angle_noise, seed) -> dict:
    """With a prefix, PREFIX_pan.txt and PREFIX_tilt.txt (rows ``device deg``); their names for the truth."""
    if not units_prefix:
        return {}
    import numpy as np

    from ..io.atomic import write_text
    from ..synth import sweep as sw

    units = {}
    for axis, rows in sw.unit_pairs(s, angle_noise, np.random.default_rng([seed, 1])).items():
        name = f"{units_prefix}_{axis}.txt"
        write_text(name, "device deg\n" + "".join(f"{d:.10g} {a:.10g}\n" for d, a in rows))
        units[f"{axis}_pairs_file"] = name
    return units
