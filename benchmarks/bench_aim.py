"""Aiming benchmark: speed of ``ptzcal.aim`` / ``ptzcal.predict``, exactness, and the atan shortcut's error.

Speed: 10^6 pixels through ``ptzcal.aim`` against a plain Python loop over the same maths (``math``
module, one pixel at a time). The loop is timed on a subset (10^4 pixels) and scaled linearly to
10^6 (it is linear in N; running it on 10^6 pixels would take a minute for nothing). ``predict`` is
also timed against ``cv2.perspectiveTransform`` with the same homography ``K R12 K^-1``.

Accuracy (known truth): after moving to the returned pose every pixel's ray projects onto the principal
point (max miss in px); ``predict`` agrees with OpenCV's ``perspectiveTransform`` on the same data.

Shortcut table: ``pan' = pan + atan((u - ox) / fx)``, ``tilt' = tilt + atan((oy - v) / fy)`` against the
exact solution over a 1920x1080 image (a 49 x 28 grid including the corners), for several lens widths
and tilts: worst pan and tilt error (deg) and where the target lands after the shortcut's move (px from
the principal point).

Kinematics: slew time from the closed form against the duration of the simulated state-space trajectory.

Round 2, same run: ``aim`` against its general kernel (pose arrays, distortion), which was round 1's hot path
(``general s``), and against a floor: the passes no numpy kernel of this maths avoids (two arctan and one sqrt
per pixel, in cache-sized blocks, and writing the four output rows), timed on the same pixels.

Run: ``python -m benchmarks.bench_aim [--quick]``.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.common import best_time, main


def loop_design(K, pixels, pan, tilt):
    """The obvious implementation: design section 5 written out per pixel (numpy 3x3 products, math.atan2)."""
    from ptzcal.geometry.rotations import base_from_camera

    K_inv = np.linalg.inv(np.asarray(K))
    B = base_from_camera(pan, tilt)
    out = []
    for u, v in pixels:
        d_base = B @ (K_inv @ np.array([u, v, 1.0]))
        p = math.atan2(d_base[0], d_base[2])
        t = math.atan2(-d_base[1], math.hypot(d_base[0], d_base[2]))
        out.append((p, t, (p - pan + math.pi) % (2 * math.pi) - math.pi, t - tilt))
    return out


def loop_aim(K, pixels, pan, tilt):
    """A hand-inlined loop: one pixel at a time with the math module only, rotations multiplied out."""
    fx, s, ox, fy, oy = K[0][0], K[0][1], K[0][2], K[1][1], K[1][2]
    cp, sp, ct, st = math.cos(pan), math.sin(pan), math.cos(tilt), math.sin(tilt)
    out = []
    for u, v in pixels:
        y = (v - oy) / fy
        x = (u - ox - s * y) / fx
        # Rx(tilt) then Ry(pan)
        y1, z1 = ct * y - st, st * y + ct
        xb, zb = cp * x + sp * z1, -sp * x + cp * z1
        p = math.atan2(xb, zb)
        t = math.atan2(-y1, math.hypot(xb, zb))
        out.append((p, t, (p - pan + math.pi) % (2 * math.pi) - math.pi, t - tilt))
    return out


def aim_general(K, pixels, pan, tilt):
    """Round 1's hot path, kept for pose arrays and distortion: blocks of ``_aim_angles``, then wrap on whole arrays."""
    from ptzcal.geometry import aim as A

    cam, n, b = A._camera(K), len(pixels), A._BLOCK
    delta_pan, tilt_t = np.empty(n), np.empty(n)
    for i in range(0, n, b):  # blocks, as aim did
        delta_pan[i:i + b], tilt_t[i:i + b] = A._aim_angles(cam, pixels[i:i + b], pan, tilt)
    return A._wrap_sum(pan, delta_pan), tilt_t, delta_pan, tilt_t - tilt


def floor_passes(ratios, squares, block: int = 8192):
    """The unavoidable numpy passes of aim: arctan of the two ratios, sqrt of x^2 + z^2, four output rows."""
    n = ratios.shape[1]
    out = np.empty((4, n))
    for lo in range(0, n, block):
        sl = slice(lo, lo + block)
        np.arctan(ratios[0, sl], out=out[0, sl])
        np.arctan(ratios[1, sl], out=out[1, sl])
        np.sqrt(squares[sl], out=out[2, sl])
        out[3, sl] = 0.0
    return out


def speed(quick: bool) -> tuple[dict, list]:
    import cv2

    import ptzcal
    from ptzcal.geometry.rotations import relative_rotation

    rng = np.random.default_rng(1)
    K = np.array([[1500.0, 0.4, 960.0], [0.0, 1490.0, 540.0], [0.0, 0.0, 1.0]])
    sizes = [10**4, 10**5] if quick else [10**4, 10**5, 10**6]
    n_loop = 2000 if quick else 10**4
    pan, tilt = 0.4, -0.3
    rows, targets = [], []
    big = rng.uniform([0, 0], [1919, 1079], (sizes[-1], 2))
    t_loop, _ = best_time(loop_design, K.tolist(), big[:n_loop].tolist(), pan, tilt, repeat=3)
    per_px_loop = t_loop / n_loop
    t_fast, _ = best_time(loop_aim, K.tolist(), big[:n_loop].tolist(), pan, tilt, repeat=3)
    per_px_fast = t_fast / n_loop
    H = K @ relative_rotation(pan, tilt, pan + 0.1, tilt + 0.05) @ np.linalg.inv(K)
    for n in sizes:
        px = big[:n]
        t_aim, r = best_time(ptzcal.aim, K, px, pan, tilt, repeat=5)
        t_gen, _ = best_time(aim_general, K, px, pan, tilt, repeat=5)
        # the floor's inputs: the same ratios (tan of the angles) and squared norms the kernel meets
        ratios = np.tan(np.stack([r.delta_pan, r.tilt]))
        t_floor, _ = best_time(floor_passes, ratios, 1.0 + ratios[0] ** 2, repeat=5)
        t_pred, p = best_time(ptzcal.predict, K, px, (pan, tilt), (pan + 0.1, tilt + 0.05), repeat=3)
        t_cv, q = best_time(cv2.perspectiveTransform, px.reshape(-1, 1, 2), H, repeat=3)
        agree = float(np.max(np.abs(p.pixels - q.reshape(-1, 2))))
        loop_est, fast_est = per_px_loop * n, per_px_fast * n
        rows.append([n, t_aim, loop_est, loop_est / t_aim, fast_est, fast_est / t_aim, t_pred, t_cv, t_cv / t_pred,
                     agree, t_gen, t_gen / t_aim, t_floor, t_aim / t_floor, fast_est / t_floor])
    n, t_aim, ratio, ratio_fast = rows[-1][0], rows[-1][1], rows[-1][3], rows[-1][5]
    agree = max(row[9] for row in rows)
    # the loops' answers are the same numbers
    r = ptzcal.aim(K, big[:200], pan, tilt)
    mine = np.column_stack([r.pan, r.tilt, r.delta_pan, r.delta_tilt])
    same = max(float(np.max(np.abs(np.array(f(K.tolist(), big[:200].tolist(), pan, tilt)) - mine)))
               for f in (loop_design, loop_aim))
    targets.append({"what": f"ptzcal.aim on {n:.0e} px vs the Python loop over design section 5 (loop timed on "
                            f"{n_loop} px, scaled)", "target": ">= 50x", "measured": f"{ratio:.0f}x",
                    "met": ratio >= 50})
    targets.append({"what": f"ptzcal.aim on {n:.0e} px vs a hand-inlined math-module loop (same scaling)",
                    "target": ">= 50x", "measured": f"{ratio_fast:.0f}x", "met": ratio_fast >= 50})
    targets.append({"what": "aim vs loop: same angles (max |diff| rad, 200 px)", "target": "<= 1e-12",
                    "measured": same, "met": same <= 1e-12})
    targets.append({"what": "predict vs cv2.perspectiveTransform, same H (max |diff| px)", "target": "<= 1e-6",
                    "measured": agree, "met": agree <= 1e-6})
    table = {"title": "Speed: seconds (best of 3); loop time is per-pixel time x N",
             "columns": ["pixels", "aim s", "design loop s (scaled)", "speed-up", "inlined loop s (scaled)",
                         "speed-up", "predict s",
                         "cv2.perspectiveTransform s", "predict / cv2 speed", "predict vs cv2 max px",
                         "general (round 1) s", "aim gain", "floor s", "aim x floor", "inlined loop / floor"],
             "rows": rows}
    return table, targets


def exactness(quick: bool) -> tuple[dict, list]:
    import ptzcal
    from ptzcal.geometry.camera import Intrinsics

    rng = np.random.default_rng(2)
    n = 10**4 if quick else 10**5
    rows, worst = [], 0.0
    for skew in (0.0, 3.0):
        cam = Intrinsics(fx=1500.0, fy=1480.0, ox=955.0, oy=545.0, skew=skew, image_width=1920, image_height=1080)
        px = rng.uniform([-200, -200], [2120, 1280], (n, 2))
        pan = rng.uniform(-np.pi, np.pi, n)
        tilt = rng.uniform(-np.radians(80), np.radians(80), n)
        r = ptzcal.aim(cam, px, pan, tilt)
        p = ptzcal.predict(cam, px, (pan, tilt), (r.pan, r.tilt))
        miss = float(np.max(np.hypot(p.pixels[:, 0] - cam.ox, p.pixels[:, 1] - cam.oy)))
        back = ptzcal.predict(cam, np.tile([cam.ox, cam.oy], (n, 1)), (r.pan, r.tilt), (pan, tilt))
        inv = float(np.max(np.abs(back.pixels - px)))
        worst = max(worst, miss, inv)
        rows.append([n, skew, miss, inv])
    table = {"title": "Exactness over random poses (tilt +-80, pan +-180) and pixels",
             "columns": ["pixels", "skew px", "max miss of principal point px", "predict back to pixel max px"],
             "rows": rows}
    return table, [{"what": "target lands on the principal point (max px)", "target": "<= 1e-6",
                    "measured": worst, "met": worst <= 1e-6}]


def shortcut_table() -> tuple[dict, list]:
    import ptzcal
    from ptzcal.geometry.aim import aim_shortcut
    from ptzcal.geometry.camera import Intrinsics

    w, h = 1920, 1080
    uu, vv = np.meshgrid(np.linspace(0, w - 1, 49), np.linspace(0, h - 1, 28))
    grid = np.column_stack([uu.ravel(), vv.ravel()])
    rows, at15 = [], None
    for hfov in (60.0, 30.0, 18.0, 10.0):
        f = (w / 2) / math.tan(math.radians(hfov / 2))
        cam = Intrinsics.from_focal(f, w, h)
        for tilt_deg in (0, 15, 30, 45, 60, 75):
            tilt = math.radians(tilt_deg)
            ex = ptzcal.aim(cam, grid, 0.0, tilt)
            sc = aim_shortcut(cam, grid, 0.0, tilt)
            dpan = np.degrees(np.abs(ptzcal.geometry.rotations.wrap_angle(ex.pan - sc.pan)))
            dtilt = np.degrees(np.abs(ex.tilt - sc.tilt))
            pose = np.abs(sc.tilt) <= np.pi / 2  # the shortcut's tilt beyond straight up is no pose: left out
            land = ptzcal.predict(cam, grid[pose], (0.0, tilt), (sc.pan[pose], sc.tilt[pose])).pixels
            miss = np.hypot(land[:, 0] - cam.ox, land[:, 1] - cam.oy)
            rows.append([hfov, round(f, 1), tilt_deg, float(dpan.max()), float(dtilt.max()), float(np.nanmax(miss))])
            if hfov == 18.0 and tilt_deg == 15:
                at15 = float(dpan.max())
    table = {"title": "Shortcut atan((u - ox) / fx), atan((oy - v) / fy) vs exact, 1920x1080, worst over the image "
                      "(up = positive tilt)",
             "columns": ["HFOV deg", "f px", "tilt deg", "max pan error deg", "max tilt error deg",
                         "shortcut lands px from centre"],
             "rows": rows}
    return table, [{"what": "shortcut pan error at 15 deg tilt, corner, 18 deg lens (design: about 0.5 deg)",
                    "target": "about 0.5 deg", "measured": at15, "met": 0.3 <= at15 <= 0.8}]


def kinematics() -> tuple[dict, list]:
    from ptzcal.geometry.kinematics import plan_move, slew_time

    rows, ok = [], True
    moves = [((0, 0), (30, 0)), ((0, 0), (120, 10)), ((170, 10), (-170, -20)), ((-90, -40), (90, 40))]
    for start, target in moves:
        for dt in (0.04, 0.01, 0.001):
            s, t = np.radians(start), np.radians(target)
            v, a = np.radians([100.0, 60.0]), np.radians([100.0, 100.0])
            T = float(slew_time(t[0] - s[0], t[1] - s[1], v, a).total_s)
            tr = plan_move(s, t, v, a, dt)
            end = np.degrees([ptzcal_wrap(tr.pan[-1] - t[0]), tr.tilt[-1] - t[1]])
            err = float(np.max(np.abs(end)))
            over = tr.duration_s - T
            ok &= (0 <= over + 1e-12 <= 2 * dt + 1e-12) and err < 1e-9
            rows.append([f"{start} -> {target}", dt, T, tr.duration_s, over / dt, err])
    table = {"title": "Slew time: closed form vs simulated state-space trajectory (v = 100, 60 deg/s; a = 100 deg/s^2)",
             "columns": ["move (pan, tilt) deg", "dt s", "closed form s", "trajectory s", "excess / dt",
                         "final error deg"],
             "rows": rows}
    return table, [{"what": "trajectory lands on target; duration - closed form in [0, 2 dt]", "target": "all moves",
                    "measured": "all" if ok else "NOT all", "met": bool(ok)}]


def ptzcal_wrap(a):
    from ptzcal.geometry.rotations import wrap_angle

    return float(wrap_angle(a))


def run(quick: bool = False) -> dict:
    tables, targets = [], []
    for part in (lambda: speed(quick), lambda: exactness(quick), shortcut_table, kinematics):
        t, g = part()
        tables.append(t)
        targets += g
    return {"name": "aim", "tables": tables, "targets": targets, "plots": []}


if __name__ == "__main__":
    main(run)
