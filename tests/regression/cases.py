"""The regression cases: every ptzcal command on small seeded synthetic inputs.

Order matters when regenerating: a case may read what an earlier case wrote into ``inputs/``
(``synth rig`` makes the points that ``estimate`` reads, and so on). In the test each case runs on a
copy of the committed ``inputs/``, so cases are independent there.

To add a command: append a Case, add a tolerance block to ``tolerances.yaml`` if the defaults do not fit
(with the reason), and run ``python -m tests.regression.regenerate --only NAME``.
"""

from __future__ import annotations

from .harness import Case

SWEEP_MATCHES = ("sweep_00_01.txt", "sweep_01_02.txt", "sweep_02_03.txt")
FLEET = tuple(f"fleet/{n}" for n in ("manifest.csv", "truth.csv", "camera.yaml", "cam001_1_reference.png",
                                     "cam002_1_reference.png", "cam002_1_current.png"))
SELFCAL_FRAMES = tuple(f"frame_{i:02d}.png" for i in range(12))
ZHANG = tuple(a for i in range(1, 6) for a in ("--corners", f"{{data}}/zhang/data{i}.txt"))

CASES: list[Case] = [
    # ---- synthetic inputs (their products are the committed inputs of the cases below)
    Case("synth_rig", ("synth", "rig", "--seed", "11", "--points", "40", "--noise", "0.5", "-o", "rig.txt",
                       "--truth", "rig_truth.yaml"), produces=("rig.txt", "rig_truth.yaml")),
    Case("synth_rig_a34_zero", ("synth", "rig", "--seed", "12", "--points", "30", "--noise", "0.3", "--a34-zero",
                                "-o", "rig_a34.txt", "--truth", "rig_a34_truth.yaml"),
         produces=("rig_a34.txt", "rig_a34_truth.yaml")),
    Case("synth_rig_outliers", ("synth", "rig", "--seed", "13", "--points", "60", "--noise", "0.5", "--outliers",
                                "0.2", "-o", "rig_outliers.txt"), produces=("rig_outliers.txt",)),
    Case("synth_sweep", ("synth", "sweep", "--seed", "6", "--frames", "4", "--points", "60", "--noise", "0.3",
                         "--size", "640x480", "--focal-range", "500,1500", "--zoom", "0,1", "--pan-range", "-12,6",
                         "--tilt-range", "-8,-2", "--matches", "sweep", "--model-out", "sweep_model.yaml",
                         "--unit-pairs", "units", "--angle-noise", "0.01", "-o", "sweep.yaml"),
         produces=("sweep.yaml", "sweep_model.yaml", "units_pan.txt", "units_tilt.txt") + SWEEP_MATCHES),
    Case("synth_pair", ("synth", "pair", "{data}/sf-pair/San_Francisco_2315.jpg", "--pan", "4", "--tilt", "1.5",
                        "--focal", "260", "--image-size", "240x180", "-o", "pair.png", "--first", "pair_view1.png",
                        "--truth", "pair_truth.yaml"), produces=("pair.png", "pair_view1.png", "pair_truth.yaml"),
         needs_data=True),
    Case("synth_sweep_selfcal", ("synth", "sweep", "--grid", "3x2", "--zoom", "0,1", "--size", "200x150",
                                 "--focal-range", "175,290", "--k1", "-0.08,-0.03", "--tilt-axis-error", "0.3",
                                 "--base-roll", "-0.2", "--tilt-range", "-6,-4", "--photo",
                                 "{data}/sf-pair/San_Francisco_2315.jpg", "--photo-focal", "420", "--jpeg-quality",
                                 "92", "--render", ".", "--readings", "selfcal_readings.txt", "-o",
                                 "selfcal_truth.yaml"),
         produces=("selfcal_readings.txt", "selfcal_truth.yaml") + SELFCAL_FRAMES, needs_data=True),
    # ---- estimate (rig.txt: 40 points, 0.5 px noise)
    Case("estimate", ("estimate", "rig.txt", "-o", "estimate.yaml"), produces=("estimate.yaml",)),
    Case("estimate_no_refine", ("estimate", "rig.txt", "--no-refine")),
    Case("estimate_pinv", ("estimate", "rig.txt", "--method", "pinv", "--no-refine")),
    Case("estimate_free_skew", ("estimate", "rig.txt", "--free-skew", "--format", "json")),
    Case("estimate_a34_zero_dlt", ("estimate", "rig_a34.txt")),
    Case("estimate_a34_zero_pinv", ("estimate", "rig_a34.txt", "--method", "pinv", "--no-refine")),
    Case("estimate_ransac", ("estimate", "rig_outliers.txt", "--ransac", "2", "--seed", "1")),
    Case("estimate_bad_input", ("estimate", "sweep_00_01.txt")),
    # ---- decompose
    Case("decompose", ("decompose", "estimate.yaml", "--image-size", "1280x960", "-o", "camera.yaml"),
         produces=("camera.yaml",)),
    Case("decompose_rq", ("decompose", "estimate.yaml", "--method", "rq")),
    Case("decompose_truth", ("decompose", "rig_truth.yaml", "--world-up", "z")),
    Case("decompose_bad_input", ("decompose", "rig.txt")),
    # ---- pan from matched pixels of the sweep (frames 0-1 at zoom 0, frames 2-3 at zoom 1)
    Case("pan_matches_known_k", ("pan", "--matches", "sweep_00_01.txt", "--intrinsics", "sweep_model.yaml",
                                 "--zoom", "0", "--tilt", "-8")),
    Case("pan_matches_focal", ("pan", "--matches", "sweep_02_03.txt", "--image-size", "640x480", "--tilt", "-4")),
    # ---- pan on the rendered 240x180 pair (committed PNGs: SIFT, MAGSAC, rotation fit)
    Case("pan_images_focal", ("pan", "pair_view1.png", "pair.png")),
    Case("pan_images_known_focal", ("pan", "pair_view1.png", "pair.png", "--focal", "260", "--format", "json")),
    Case("pan_matches_result", ("pan", "--matches", "sweep_02_03.txt", "--image-size", "640x480", "--tilt", "-4",
                                "-o", "pan_matches_result.yaml"), produces=("pan_matches_result.yaml",)),
    Case("pan_matches_full", ("pan", "--matches", "sweep_00_01.txt", "--intrinsics", "sweep_model.yaml", "--zoom",
                              "0", "--model", "full", "--tilt", "-8")),
    # ---- selfcal on the 12 rendered 200x150 frames (two zoom steps)
    Case("selfcal", ("selfcal", *SELFCAL_FRAMES, "--readings", "selfcal_readings.txt", "-o", "selfcal_model.yaml",
                     "--holdout", "0", "--window", "12", "--max-features", "800"), produces=("selfcal_model.yaml",)),
    # ---- aiming
    Case("center", ("center", "1100", "150", "--intrinsics", "camera.yaml", "--pan", "10", "--tilt", "15")),
    Case("center_model_zoom", ("center", "600", "50", "--intrinsics", "sweep_model.yaml", "--zoom", "0.5",
                               "--max-rate", "100,60", "--max-accel", "100")),
    Case("predict", ("predict", "600", "400", "--intrinsics", "camera.yaml", "--from", "0", "0", "--to", "10", "-5")),
    # ---- model file, export
    Case("model_show", ("model", "show", "sweep_model.yaml")),
    Case("model_show_yaml", ("model", "show", "sweep_model.yaml", "--format", "yaml")),
    Case("model_init", ("model", "init", "camera.yaml", "--name", "regression", "--zoom", "0", "-o",
                        "model_init.yaml"), produces=("model_init.yaml",)),
    # a pan result of the sweep's 640x480 images (at its zoom 1, fx 1500) goes into the sweep's 640x480 model
    # (model_init.yaml is 1280x960: add-zoom refuses a result for other images)
    Case("model_add_zoom", ("model", "add-zoom", "sweep_model.yaml", "pan_matches_result.yaml", "--zoom", "1",
                            "--replace", "-o", "model_zoomed.yaml"), produces=("model_zoomed.yaml",)),
    Case("model_fit_units_pan", ("model", "fit-units", "sweep_model.yaml", "--axis", "pan", "--pairs",
                                 "units_pan.txt", "--dry-run")),
    Case("model_fit_units_tilt", ("model", "fit-units", "sweep_model.yaml", "--axis", "tilt", "--pairs",
                                  "units_tilt.txt", "--dry-run")),
    Case("export_opencv", ("export", "sweep_model.yaml", "--format", "opencv", "--zoom", "0.5")),
    Case("export_ros", ("export", "camera.yaml", "--format", "ros")),
    Case("export_json", ("export", "sweep_model.yaml", "--format", "json")),
    # ---- video (issue 17): a tiny rendered video (its truth CSV compared; the MPEG-4 bytes are not), and the tracker
    # on the rendered pair as a two-frame video (PNG frames: pan 4, tilt 1.5 at f 260)
    Case("synth_video", ("synth", "video", "pair_view1.png", "-o", "video.mp4", "--truth", "video_truth.csv",
                         "--frames", "8", "--size", "96x64", "--focal", "90", "--pan-amplitude", "2", "--seed", "1",
                         "--format", "json"), produces=("video_truth.csv",)),
    Case("track", ("track", "pair_view1.png", "pair.png", "--focal", "260", "-o", "track.csv", "--quiet",
                   "--format", "json"), produces=("track.csv",)),
    # ---- fleet: a two-camera synthetic fleet (one current frame missing), checked in-process and summarized
    Case("synth_fleet", ("synth", "fleet", "2", "--presets", "1", "--photo", "pair_view1.png", "--size", "160x120",
                         "--focal", "170", "--broken", "1", "--drifted", "0.5", "--seed", "3", "-o", "fleet"),
         produces=FLEET),
    Case("fleet_check", ("fleet", "check", "fleet/manifest.csv", "-o", "fleet_report.csv", "--engine", "inprocess"),
         produces=("fleet_report.csv",)),
    Case("fleet_summary", ("fleet", "summary", "fleet_report.csv", "--threshold", "0.2")),
    # ---- the camera in its world (world_obs.txt: 16 sightings of 6 surveyed points at 4 poses, 0.3 px noise;
    # committed by hand, as in docs/world.md)
    Case("register", ("register", "world_obs.txt", "--intrinsics", "world_camera.yaml", "--origin", "48.137",
                      "11.575", "520", "-o", "world_mounted.yaml"), produces=("world_mounted.yaml",)),
    Case("locate", ("locate", "1200", "800", "--intrinsics", "world_mounted.yaml", "--pan", "-10", "--tilt", "-20")),
    Case("footprint", ("footprint", "--intrinsics", "world_mounted.yaml", "--pan", "-10", "--tilt", "-5",
                       "--max-range", "200", "--samples", "6", "--world-frame", "--format", "yaml")),
    Case("follow", ("follow", "world_track.txt", "--intrinsics", "world_mounted.yaml", "--max-rate", "60,40",
                    "--max-accel", "80,60", "--dt", "0.1", "--pan", "-40", "--tilt", "-10", "-o", "world_follow.csv"),
         produces=("world_follow.csv",)),
    Case("center_world", ("center", "--world", "30", "25", "0", "--intrinsics", "world_mounted.yaml", "--pan", "-10",
                          "--tilt", "-20", "--max-rate", "100", "--max-accel", "100")),
    # ---- calibrate from Zhang's published corner files (real data, small)
    Case("calibrate_zhang", ("calibrate", *ZHANG, "--model-points", "{data}/zhang/Model.txt", "--image-size",
                             "640x480", "--dist-model", "k1k2"), needs_data=True),
]


def by_name() -> dict[str, Case]:
    return {c.name: c for c in CASES}
