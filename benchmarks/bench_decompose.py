"""Benchmark ``ptzcal.decompose`` on stacks of camera matrices against ``cv2.decomposeProjectionMatrix`` in a loop.

- Speed: one batched call on a stack of N matrices (N = 10^2 .. 10^5) against the obvious implementation,
  ``cv2.decomposeProjectionMatrix`` called in a Python loop, on the same matrices in the same run; reported as a
  ratio. Target: >= 20x at N = 10^5 (issue 2). ``decompose`` computes K, R, T, C, pan/tilt/roll and the
  orthogonality error eagerly; the Rodrigues vector is computed on first access, so its time is reported apart.
  Round-2 columns, same matrices, same run: the same kernel on the whole stack in one block (the round-1 memory
  layout, whole-(N,) temporaries: ``unblocked``), and the closed-form rotation vector against scipy's
  ``Rotation.from_matrix(R).as_rotvec()`` (what ``rotation_vector`` called in round 1).
- Accuracy on exact matrices (known truth, arbitrary scale and sign): worst relative error of K, R, C, for
  ptzcal and for OpenCV (signs normalized) on the same stack.
- Noisy matrices (each entry perturbed by a relative Gaussian noise): the returned rotations must be proper
  (det = +1) and orthonormal to rounding, for both methods; OpenCV's rotations on the same stack are shown too.

Run: ``python -m benchmarks.bench_decompose [--quick]``.
"""

from __future__ import annotations

import warnings

import numpy as np

from benchmarks.common import best_time, main
from ptzcal.synth.stack import make_stack

TARGET_SPEEDUP = 20.0


def cv2_loop(P):
    import cv2

    return [cv2.decomposeProjectionMatrix(m) for m in P]


def cv2_normalized(results):
    """OpenCV's outputs with signs normalized: positive-diagonal K, proper R, camera centre from transVect."""
    K = np.array([r[0] for r in results])
    R = np.array([r[1] for r in results])
    t = np.array([r[2][:, 0] for r in results])
    K = K / K[:, 2:3, 2:3]
    D = np.sign(np.diagonal(K, axis1=1, axis2=2))  # (n, 3)
    K = K * D[:, None, :]
    R = R * D[:, :, None]
    R = R * np.sign(np.linalg.det(R))[:, None, None]
    return K, R, t[:, :3] / t[:, 3:4]


def ours(P, method):
    from ptzcal.geometry.decompose import decompose

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return decompose(P, method=method)


def ours_with_rotvec(P, method):
    d = ours(P, method)
    _ = d.rotation_vector
    return d


def ours_unblocked(P, method):
    """The same kernel with the whole stack as one block: the round-1 layout (every temporary (N,) long)."""
    from ptzcal.geometry import decompose as dec

    saved = dec._BLOCK
    dec._BLOCK = max(len(P), 1)
    try:
        return ours(P, method)
    finally:
        dec._BLOCK = saved


def scipy_rotvec(R):
    """Round 1's rotation_vector: scipy's quaternion-based conversion."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def rotvec_diff(a, b):
    """max |a - b| of rotation vectors, r and -r counted equal at an angle of pi."""
    d = np.abs(a - b).max(axis=-1)
    at_pi = np.abs(np.linalg.norm(b, axis=-1) - np.pi) < 1e-6
    return float(np.where(at_pi, np.minimum(d, np.abs(a + b).max(axis=-1)), d).max())


def rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def rotation_quality(R):
    det = np.linalg.det(R)
    orth = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max()
    return float(np.abs(det - 1).max()), float(orth)


def run(quick: bool = False) -> dict:
    sizes = [100, 1000] if quick else [100, 1000, 10_000, 100_000]
    repeat = 3 if quick else 5
    speed_rows = []
    ratio_at_max = {}
    for n in sizes:
        P, K, R, C = make_stack(n, seed=n)
        t_cv, _ = best_time(cv2_loop, P, repeat=1 if n >= 10_000 else repeat)
        row = [n, t_cv * 1e3]
        for method in ("trucco", "rq"):
            t, _ = best_time(ours, P, method, repeat=repeat)
            row += [t * 1e3, t_cv / t]
            ratio_at_max[method] = t_cv / t
        t_rv, d = best_time(ours_with_rotvec, P, "trucco", repeat=repeat)
        row += [t_rv * 1e3, t_cv / t_rv]
        ratio_at_max["trucco+rotvec"] = t_cv / t_rv
        t_flat, _ = best_time(ours_unblocked, P, "trucco", repeat=repeat)
        from ptzcal.geometry.rotations import rotvec_from_rotation

        t_rvo, _ = best_time(rotvec_from_rotation, d.rotation, repeat=repeat)
        t_rvs, _ = best_time(scipy_rotvec, d.rotation, repeat=repeat)
        row += [t_flat * 1e3, t_flat * 1e3 / row[2], t_rvo * 1e3, t_rvs * 1e3, t_rvs / t_rvo]
        speed_rows.append(row)
    n_max = sizes[-1]

    # accuracy against the truth on exact matrices (same stack for ptzcal and OpenCV)
    n_acc = 2000 if quick else 20_000
    acc_rows = []
    worst = 0.0
    for skew in (False, True):
        P, K, R, C = make_stack(n_acc, seed=7, skew=skew)
        Kc, Rc, Cc = cv2_normalized(cv2_loop(P))
        methods = ("rq",) if skew else ("trucco", "rq")
        for method in methods:
            d = ours(P, method)
            errs = [rel_err(d.K, K), rel_err(d.rotation, R), rel_err(d.camera_center, C)]
            worst = max(worst, *errs)
            acc_rows.append([f"ptzcal {method}", "yes" if skew else "no", *errs])
        acc_rows.append(["OpenCV", "yes" if skew else "no", rel_err(Kc, K), rel_err(Rc, R), rel_err(Cc, C)])

    # the closed-form rotation vector against scipy on random rotations and on the edge cases
    from scipy.spatial.transform import Rotation

    from ptzcal.geometry.rotations import rotvec_from_rotation

    rv_rows = []
    rng_rv = np.random.default_rng(5)
    axes = rng_rv.normal(size=(n_acc, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    worst_rv = 0.0
    for label, angle in (("random (truth: scipy)", None), ("1e-12 rad", 1e-12), ("1e-6 rad", 1e-6),
                         ("pi - 1e-9", np.pi - 1e-9), ("pi", np.pi)):
        Rs = (Rotation.random(n_acc, random_state=6) if angle is None else
              Rotation.from_rotvec(axes * angle))
        truth = Rs.as_rotvec() if angle is None else axes * angle  # the generating vector where there is one
        mine, theirs = rotvec_from_rotation(Rs.as_matrix()), scipy_rotvec(Rs.as_matrix())
        scale = angle if angle is not None and angle < 1 else 1.0  # relative error for the small angles

        def err(r, truth=truth, scale=scale):
            return rotvec_diff(r, truth) / scale

        worst_rv = max(worst_rv, rotvec_diff(mine, theirs))
        rv_rows.append([label, n_acc, err(mine), err(theirs), rotvec_diff(mine, theirs)])

    # noisy matrices: proper, orthonormal rotations
    noisy_rows = []
    worst_det = worst_orth = 0.0
    rng = np.random.default_rng(3)
    n_noisy = 2000 if quick else 100_000
    n_cv = min(n_noisy, 20_000)  # OpenCV is run on the first n_cv (time); "R error vs truth" is over those for all
    P, K, R, C = make_stack(n_noisy, seed=11)
    for noise in (1e-6, 1e-4, 1e-2):
        Pn = P * (1 + noise * rng.normal(size=P.shape))
        for method in ("trucco", "rq"):
            d = ours(Pn, method)
            de, oe = rotation_quality(d.rotation)
            worst_det, worst_orth = max(worst_det, de), max(worst_orth, oe)
            left = int(np.sum(d.handedness == "left"))
            noisy_rows.append([noise, f"ptzcal {method}", de, oe, left, float(np.median(d.orthogonality_error)),
                               rel_err(d.rotation[:n_cv], R[:n_cv])])
        Kc, Rc, Cc = cv2_normalized(cv2_loop(Pn[:n_cv]))
        de, oe = rotation_quality(Rc)
        noisy_rows.append([noise, f"OpenCV (first {n_cv})", de, oe, "", "", rel_err(Rc, R[:n_cv])])

    targets = [
        {"what": f"decompose (trucco) of {n_max} matrices vs cv2.decomposeProjectionMatrix loop",
         "target": f">= {TARGET_SPEEDUP:g}x", "measured": f"{ratio_at_max['trucco']:.1f}x",
         "met": ratio_at_max["trucco"] >= TARGET_SPEEDUP},
        {"what": f"decompose (rq) of {n_max} matrices vs the same loop", "target": f">= {TARGET_SPEEDUP:g}x",
         "measured": f"{ratio_at_max['rq']:.1f}x", "met": ratio_at_max["rq"] >= TARGET_SPEEDUP},
        {"what": "exact matrices: worst relative error of K, R, C", "target": "<= 1e-9",
         "measured": f"{worst:.2g}", "met": worst <= 1e-9},
        {"what": "noisy matrices: worst |det R - 1| and |R R^T - I|", "target": "<= 1e-12",
         "measured": f"{worst_det:.2g} / {worst_orth:.2g}", "met": max(worst_det, worst_orth) <= 1e-12},
        {"what": f"decompose + rotation_vector of {n_max} matrices vs the same loop (round-2 goal)",
         "target": f">= {TARGET_SPEEDUP:g}x", "measured": f"{ratio_at_max['trucco+rotvec']:.1f}x",
         "met": ratio_at_max["trucco+rotvec"] >= TARGET_SPEEDUP},
        {"what": "closed-form rotation_vector vs scipy (random, near 0, near and at pi; max |diff| rad)",
         "target": "<= 1e-12", "measured": f"{worst_rv:.2g}", "met": worst_rv <= 1e-12},
    ]
    if quick:
        for t in targets[:2] + targets[4:5]:
            t["what"] += " (quick: small N, not the target size)"
    plots = []
    try:
        from benchmarks import plots as bplots

        ns = [r[0] for r in speed_rows]
        png = bplots.line_plot("decompose_speed", [
            {"x": ns, "y": [r[3] for r in speed_rows], "label": "ptzcal trucco"},
            {"x": ns, "y": [r[5] for r in speed_rows], "label": "ptzcal rq"},
            {"x": ns, "y": [r[7] for r in speed_rows], "label": "ptzcal trucco + rotation vector"},
        ], xlabel="matrices in the stack", ylabel="speed-up over a cv2.decomposeProjectionMatrix loop",
            title="decompose: batched vs OpenCV in a Python loop (same matrices, same run)", logx=True, logy=True,
            hlines=[{"y": TARGET_SPEEDUP, "label": "target 20x"}])
        if png:
            plots.append(png)
    except Exception as exc:  # a plot must never sink the numbers
        warnings.warn(f"plot skipped: {exc}", stacklevel=1)

    return {
        "name": "decompose",
        "tables": [
            {"title": "Speed (best wall time, ms; ratio = OpenCV loop time / ptzcal time)",
             "columns": ["N", "cv2 loop ms", "trucco ms", "trucco x", "rq ms", "rq x", "trucco+rotvec ms",
                         "trucco+rotvec x", "trucco unblocked ms", "blocked gain", "rotvec ms", "scipy rotvec ms",
                         "rotvec vs scipy x"],
             "rows": speed_rows},
            {"title": "rotation_vector: closed form (ptzcal) vs scipy, error against the generating rotation vector "
                      "(relative for small angles, absolute rad otherwise; r = -r at pi)",
             "columns": ["rotations", "N", "ptzcal error", "scipy error", "max |ptzcal - scipy|"], "rows": rv_rows},
            {"title": f"Exact matrices ({n_acc} cameras, random scale and sign): worst relative error vs truth",
             "columns": ["decomposition", "skew", "K", "R", "C"], "rows": acc_rows},
            {"title": f"Noisy matrices ({n_noisy} cameras, relative noise per entry): rotation quality",
             "columns": ["noise", "decomposition", "max |det R - 1|", "max |R R^T - I|", "left-handed",
                         "median orthogonality_error", f"R error vs truth (first {n_cv})"],
             "rows": noisy_rows},
        ],
        "targets": targets,
        "plots": plots,
    }


if __name__ == "__main__":
    main(run)
