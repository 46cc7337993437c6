"""``ptzcal synth sweep``: a multi-image PTZ sweep with commanded device units, zoom steps and known truth."""

from __future__ import annotations

import click

from . import options


def _floats(n=None):
    def parse(ctx, param, value):
        if value is None:
            return None
        try:
            vals = tuple(float(v) for v in value.split(","))
        except ValueError:
            raise click.BadParameter(f"expected comma-separated numbers, got {value!r}") from None
        if n is not None and len(vals) != n:
            raise click.BadParameter(f"expected {n} comma-separated numbers, got {value!r}")
        return vals
    return parse


@click.command()
@options.seed
@click.option("--frames", "n_frames", type=click.IntRange(min=2), default=8, show_default=True,
              help="Number of frames of the generated raster (ignored with --commands).")
@click.option("--points", "n_points", type=click.IntRange(min=1), default=60, show_default=True,
              help="Matched pixels per pair of consecutive frames (fewer when they overlap less).")
@click.option("--noise", "noise_px", type=click.FloatRange(min=0), default=0.5, show_default=True, metavar="PX",
              help="Standard deviation of the Gaussian noise on every matched pixel.")
@options.image_size("Image size of the default camera.", default="1920x1080", minimum=16)
@click.option("--focal-range", default="1400,4200", show_default=True, callback=_floats(2), metavar="MIN,MAX",
              help="Focal length (px) at zoom 0 and zoom 1 of the default camera (geometric in between).")
@click.option("--zoom", "zooms", default="0", show_default=True, callback=_floats(), metavar="Z1,Z2,...",
              help="Zoom values of the raster: the frames are split into one block per value.")
@click.option("--pan-range", default="-20,20", show_default=True, callback=_floats(2), metavar="MIN,MAX",
              help="Pan (deg, positive right) from the first to the last frame of the raster.")
@click.option("--tilt-range", default="-10,-2", show_default=True, callback=_floats(2), metavar="MIN,MAX",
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
@options.output
def sweep(seed, n_frames, n_points, noise_px, image_size, focal_range, zooms, pan_range, tilt_range, commands_file,
          trajectory_file, model_file, model_out, matches_prefix, units_prefix, angle_noise,
          photo_file, photo_focal, render_dir, output):
    """A PTZ sweep: commanded (device pan, device tilt, zoom) per frame with the true angles and intrinsics.

    Writes the truth (YAML, -o FILE or stdout): the true PTZ model (unit mappings, zoom table), one entry per
    frame (device_pan, device_tilt, zoom, pan_deg, tilt_deg, intrinsics) and one per pair of consecutive
    frames (pan_deg and tilt_deg from the first to the second, first_tilt_deg, matches, matches_file).
    The same --seed gives the same data.
    """
    from pathlib import Path

    import numpy as np

    from ..errors import InputError
    from ..io.atomic import write_png, write_text
    from ..io.camera_files import load_model, mapping_from_model, write_model
    from ..io.points import format_points_table
    from ..io.text import read_table
    from ..synth import sweep as sw

    if (photo_file is None) != (render_dir is None):
        raise click.UsageError("--photo and --render go together")
    if commands_file and trajectory_file:
        raise click.UsageError("give --commands or --trajectory, not both")
    model = load_model(model_file) if model_file else sw.default_model(image_size, focal_range)
    if model_file and (model.pan_units is None or model.tilt_units is None or not model.zoom_table):
        raise InputError("a sweep model needs ptz.pan, ptz.tilt and a zoom table (ptz.zoom)", source=model_file)
    if commands_file:
        from ..errors import PtzcalError
        from ..geometry.validate import as_points
        from ..io.text import source_name

        try:  # rows `device_pan device_tilt zoom`, finite (the file and row named, not the sweep's own check)
            commanded = as_points(read_table(commands_file, 3), 3, "commanded values (device_pan device_tilt zoom)",
                                  min_count=2)
        except PtzcalError as exc:
            raise exc.with_source(source_name(commands_file)) from None
    elif trajectory_file:
        from ..io.trajectory import read_trajectory

        commanded = sw.commanded_from_trajectory(model, *read_trajectory(trajectory_file), n_frames=n_frames)
    else:
        commanded = None
    s = sw.make_sweep(seed, n_frames=n_frames, n_points=n_points, noise_px=noise_px, model=model,
                      commanded=commanded, pan_range_deg=pan_range, tilt_range_deg=tilt_range, zooms=zooms)

    frames = s.frame_truth()
    if render_dir:
        from ..io.images import read_image

        photo = read_image(photo_file, gray=False)
        if not Path(render_dir).is_dir():
            raise InputError("folder does not exist", source=render_dir)
        focal = photo_focal or s.intrinsics[0].fx
        for i, img in enumerate(sw.render_frames(s, photo, focal)):
            name = f"frame_{i:02d}.png"
            write_png(Path(render_dir) / name, img)
            frames[i]["image"] = str(Path(render_dir) / name)
    pairs = []
    for p in s.pairs:
        entry = {"first": p.first, "second": p.second, "pan_deg": p.pan_deg, "tilt_deg": p.tilt_deg,
                 "first_tilt_deg": p.first_tilt_deg, "matches": int(p.pts1.shape[0])}
        if matches_prefix:
            name = f"{matches_prefix}_{p.first:02d}_{p.second:02d}.txt"
            write_text(name, format_points_table(np.round(p.pts1, 6), np.round(p.pts2, 6), header="u1 v1 u2 v2"))
            entry["matches_file"] = name
        pairs.append(entry)
    if model_out:
        write_model(model_out, model)
    units = {}
    if units_prefix:
        for axis, rows in sw.unit_pairs(s, angle_noise, np.random.default_rng([seed, 1])).items():
            name = f"{units_prefix}_{axis}.txt"
            write_text(name, "device deg\n" + "".join(f"{d:.10g} {a:.10g}\n" for d, a in rows))
            units[f"{axis}_pairs_file"] = name
    truth = {"seed": seed, "noise_px": noise_px, "points_per_pair": n_points, "frames_count": s.n_frames,
             "image_width": model.image_width, "image_height": model.image_height,
             "model": mapping_from_model(model), "frames": frames, "pairs": pairs, **units}
    options.emit(truth, output, "yaml")
