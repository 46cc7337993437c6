"""The camera in its world (issue 15): the targets of register, center --world, locate, footprint and follow.

- register, noise-free: a 1920x1080 camera with distortion on a 9.5 m pole, 15 surveyed points seen at 8 poses;
  the mount's position and rotation error.
- register, 0.5 px noise (Monte Carlo, 300 trials on 10 points at 5 poses): the spread of each of the six
  parameters against the Cramer-Rao bound (``sigma^2 (J^T J)^-1`` at the truth with the true sigma), and how often
  every error is within 3 reported standard errors.
- center --world: 300 random world points; the miss on the principal point after the move (px).
- locate / footprint against cameratransform 1.2.1 (``spaceFromImage``, ``getImageBorder``) on one fixed
  camera, when it is installed; footprint vertices projected back onto the image border (px).
- follow: a car passing at 12 m/s and turning, 60/40 deg/s and 80/60 deg/s^2 limits; the error after the target
  is first centred, and the peak rate and acceleration against the limits.
- a head with errors (tilt-axis 0.3 deg, base roll -0.2 deg; selfcal.head_errors) over a survey 35-65 deg down:
  register, then locate and center --world through the registered mount, with the head's errors and, beside
  them, with the ideal head (what the world commands gave before they applied the errors).

Run: ``python -m benchmarks.bench_world [--quick]`` (about 20 s; quick: 40 Monte Carlo trials).
"""

from __future__ import annotations

import numpy as np

from benchmarks.common import main
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.mount_fit import fit_mount, rotation_error
from ptzcal.geometry.rotations import rotvec_from_rotation
from ptzcal.geometry.world import Mount, aim_at_world, footprint, ground_points, project
from ptzcal.synth.survey import SURVEY_CAMERA, SURVEY_MOUNT, survey_scene

CAM = SURVEY_CAMERA
TRUTH = SURVEY_MOUNT


def scene(rng, n_points, n_poses):
    s = survey_scene(rng, n_points, n_poses)
    return s.pan, s.tilt, s.pixels, s.world


def register_targets(quick: bool):
    rng = np.random.default_rng(7)
    pan, tilt, uv, X = scene(rng, 15, 8)
    fit = fit_mount(CAM, pan, tilt, uv, X)
    pos_mm = 1e3 * float(np.abs(fit.mount.position - TRUTH.position).max())
    rot_deg = float(np.degrees(rotation_error(fit.mount, TRUTH)))
    rng = np.random.default_rng(7)
    pan, tilt, uv, X = scene(rng, 10, 5)
    sigma = 0.5
    crb = np.sqrt(np.diag(fit_mount(CAM, pan, tilt, uv, X, sigma_px=sigma).mount.covariance))
    trials = 40 if quick else 300
    err = np.empty((trials, 6))
    within = 0
    for k in range(trials):  # Monte Carlo trials
        f = fit_mount(CAM, pan, tilt, uv + rng.normal(0, sigma, uv.shape), X, threshold_px=5.0)
        err[k] = np.r_[f.mount.position - TRUTH.position,
                       rotvec_from_rotation(TRUTH.world_from_base.T @ f.mount.world_from_base)]
        within += bool(np.all(np.abs(err[k]) <= 3 * f.standard_errors))
    ratio = err.std(axis=0) / crb
    names = ("x", "y", "z", "rx", "ry", "rz")
    table = {"title": f"register: Monte Carlo spread / Cramer-Rao bound ({trials} trials, {len(uv)} sightings, "
                      f"sigma {sigma} px)",
             "columns": ["parameter", "CRB (m or deg)", "MC spread", "ratio"],
             "rows": [[n, float(c if i < 3 else np.degrees(c)), float(s if i < 3 else np.degrees(s)), float(r)]
                      for i, (n, c, s, r) in enumerate(zip(names, crb, err.std(axis=0), ratio, strict=True))]}
    targets = [
        {"what": "register, noise-free: position error (mm)", "target": "<= 1", "measured": pos_mm,
         "met": pos_mm <= 1},
        {"what": "register, noise-free: rotation error (deg)", "target": "<= 0.001", "measured": rot_deg,
         "met": rot_deg <= 1e-3},
        {"what": "register, 0.5 px: worst deviation of MC spread / CRB from 1 over the 6 parameters",
         "target": "<= 0.10", "measured": float(np.abs(ratio - 1).max()), "met": bool(np.abs(ratio - 1).max() <= 0.10)},
        {"what": "register, 0.5 px: trials with every error within 3 SE", "target": ">= 95 %",
         "measured": f"{100 * within / trials:.1f} %", "met": within / trials >= 0.95},
    ]
    return table, targets


def center_targets():
    rng = np.random.default_rng(3)
    X = rng.uniform(-200, 200, (300, 3))
    pan, tilt = aim_at_world(TRUTH, X)
    miss = float(np.abs(project(CAM, TRUTH, pan, tilt, X).pixels - [CAM.ox, CAM.oy]).max())
    return [{"what": "center --world: world point on the principal point (max px, 300 points)", "target": "<= 1e-9",
             "measured": miss, "met": miss <= 1e-9}]


def crosscheck_targets():
    cam = Intrinsics(fx=1200.0, fy=1200.0, ox=950.5, oy=530.25, image_width=1920, image_height=1080)
    heading, elevation, roll, pos = 30.0, -55.0, 4.0, (5.0, -3.0, 12.0)
    mount = Mount.from_angles(pos, *np.radians([heading, elevation, roll]))
    fp = footprint(cam, mount, 0.0, 0.0, max_range=1e6)
    uv = project(cam, mount, 0.0, 0.0, fp.vertices).pixels
    w, h = cam.image_size
    edge = float(np.min(np.abs(np.column_stack([uv[:, 0] + 0.5, uv[:, 0] - w + 0.5, uv[:, 1] + 0.5,
                                                uv[:, 1] - h + 0.5])), axis=1).max())
    out = [{"what": "footprint vertices on the image border (max px)", "target": "<= 1e-6", "measured": edge,
            "met": edge <= 1e-6}]
    try:
        import cameratransform as ct
    except ImportError:
        out.append({"what": "locate / footprint vs cameratransform", "target": "<= 1e-6 m",
                    "measured": "not installed", "met": False})
        return out
    ctcam = ct.Camera(ct.RectilinearProjection(focallength_px=cam.fx, image=cam.image_size, center=(cam.ox, cam.oy)),
                      ct.SpatialOrientation(elevation_m=pos[2], tilt_deg=90 + elevation, roll_deg=-roll,
                                            heading_deg=heading, pos_x_m=pos[0], pos_y_m=pos[1]))
    rng = np.random.default_rng(5)
    px = np.column_stack([rng.uniform(0, 1919, 1000), rng.uniform(0, 1079, 1000)])
    d_loc = float(np.abs(ground_points(cam, mount, 0.0, 0.0, px).world - ctcam.spaceFromImage(px, Z=0)).max())
    border = np.asarray(ctcam.getImageBorder(resolution=10), dtype=np.float64)
    d_fp = float(np.abs(ground_points(cam, mount, 0.0, 0.0, border).world - ctcam.spaceFromImage(border, Z=0)).max())
    out += [{"what": "locate vs cameratransform spaceFromImage (max m, 1000 pixels)", "target": "<= 1e-6",
             "measured": d_loc, "met": d_loc <= 1e-6},
            {"what": "footprint border vs cameratransform getImageBorder (max m)", "target": "<= 1e-6",
             "measured": d_fp, "met": d_fp <= 1e-6}]
    return out


def follow_targets():
    from ptzcal.geometry.follow import follow

    cam = CAM.replace(fx=2000.0, fy=2000.0)
    t = np.linspace(0, 12, 121)
    X = np.column_stack([-60 + 12 * t, 25 + 0.15 * np.maximum(t - 6, 0) ** 2, np.zeros_like(t)])
    v, a = np.radians([60.0, 40.0]), np.radians([80.0, 60.0])
    r = follow(cam, TRUTH, t, X, v, a, dt=0.02, start=(np.radians(-90), 0.0))
    t0 = r.first_centred(1.0)
    err = float(r.error_px[r.t >= t0].max())
    rate = float(np.max(np.abs([r.pan_rate, r.tilt_rate]).max(axis=1) / v))
    acc = float((np.abs(np.diff(np.column_stack([r.pan_rate, r.tilt_rate]), axis=0)) / r.dt / a).max())
    return [{"what": f"follow: max error after first centred at {t0:.2f} s (px)", "target": "<= 1", "measured": err,
             "met": err <= 1},
            {"what": "follow: peak rate / limit, peak acceleration / limit", "target": "<= 1",
             "measured": f"{rate:.6f} / {acc:.6f}", "met": rate <= 1 + 1e-12 and acc <= 1 + 1e-9}]


HEAD_ERRORS = np.radians([0.3, -0.2])  # tilt-axis error, base roll
STEEP_BASE = Mount.from_angles([5.0, -3.0, 30.0], np.radians(10.0), np.radians(0.8), np.radians(-0.4))
STEEP_BOX = ((-15.0, 25.0), (12.0, 35.0), (0.0, 2.0))  # 30 m below, 15-40 m away: 35-65 deg down


def head_targets():
    """A head with errors (0.3 deg tilt-axis error, -0.2 deg base roll) over a survey seen 35-65 deg down:
    register (noise-free), then locate and center --world through the registered mount, with the head's errors
    and with the ideal head (the answer before the head errors were applied)."""
    s = survey_scene(11, 15, 8, mount=STEEP_BASE, head_errors=HEAD_ERRORS, box=STEEP_BOX)
    fits = {"head errors": fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, head_errors=HEAD_ERRORS),
            "ideal head": fit_mount(CAM, s.pan, s.tilt, s.pixels, s.world, threshold_px=50.0)}
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-10, 20, 300), rng.uniform(15, 30, 300), np.zeros(300)])
    pan, tilt = np.radians(5.0), np.radians(-50.0)
    p = project(CAM, s.mount, pan, tilt, X)
    px, X_seen = p.pixels[p.in_view], X[p.in_view]
    out = {}
    for name, f in fits.items():  # two registrations
        m = f.mount
        aim_pan, aim_tilt = aim_at_world(m, X)
        miss = project(CAM, s.mount, aim_pan, aim_tilt, X).pixels - [CAM.ox, CAM.oy]
        out[name] = [1e3 * float(np.abs(m.position - STEEP_BASE.position).max()),
                     float(np.degrees(rotation_error(m, STEEP_BASE))), f.rms_px,
                     1e3 * float(np.abs(ground_points(CAM, m, pan, tilt, px).world - X_seen).max()),
                     float(np.abs(miss).max())]
    names = ("register: position error (mm)", "register: rotation error (deg)", "register: RMS (px)",
             f"locate at 50 deg down: max error (mm, {len(px)} pixels)", "center --world: max miss (px, 300 points)")
    table = {"title": "a head with errors (tilt-axis 0.3 deg, base roll -0.2 deg), survey 35-65 deg down: the "
                      "registered mount, then locate and center --world through it",
             "columns": ["quantity", "with the head's errors", "ideal head"],
             "rows": [[n, a, b] for n, a, b in zip(names, out["head errors"], out["ideal head"], strict=True)]}
    h = out["head errors"]
    targets = [{"what": "head errors: register position / rotation error (mm / deg)", "target": "<= 1e-3 / 1e-6",
                "measured": f"{h[0]:.2g} / {h[1]:.2g}", "met": h[0] <= 1e-3 and h[1] <= 1e-6},
               {"what": "head errors: locate through the registered mount (max mm)", "target": "<= 1e-3",
                "measured": h[3], "met": h[3] <= 1e-3},
               {"what": "head errors: center --world through the registered mount (max px)", "target": "<= 1e-6",
                "measured": h[4], "met": h[4] <= 1e-6}]
    return table, targets


def run(quick: bool = False) -> dict:
    table, targets = register_targets(quick)
    head_table, head = head_targets()
    targets += center_targets() + crosscheck_targets() + follow_targets() + head
    return {"name": "world", "tables": [table, head_table], "targets": targets, "plots": []}


if __name__ == "__main__":
    main(run)
