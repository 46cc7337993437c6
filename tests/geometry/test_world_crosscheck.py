"""locate / footprint against cameratransform (its own spaceFromImage / getImageBorder) on one fixed camera,
and the locate uncertainty against Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.world import Mount, footprint, ground_points
from ptzcal.model import model_from_intrinsics

CAM = Intrinsics(fx=1200.0, fy=1200.0, ox=950.5, oy=530.25, image_width=1920, image_height=1080)
# cameratransform: tilt_deg 0 looks straight down (ours: elevation -90), its roll is our -roll, heading the same
HEADING, ELEVATION, ROLL, POS = 30.0, -20.0, 4.0, (5.0, -3.0, 12.0)


def _ct_camera(elevation=ELEVATION):
    ct = pytest.importorskip("cameratransform")
    return ct.Camera(ct.RectilinearProjection(focallength_px=CAM.fx, image=CAM.image_size, center=(CAM.ox, CAM.oy)),
                     ct.SpatialOrientation(elevation_m=POS[2], tilt_deg=90 + elevation, roll_deg=-ROLL,
                                           heading_deg=HEADING, pos_x_m=POS[0], pos_y_m=POS[1]))


MOUNT = Mount.from_angles(POS, *np.radians([HEADING, ELEVATION, ROLL]))
MOUNT_DOWN_ELEVATION = -55.0  # the whole image sees the ground
MOUNT_DOWN = Mount.from_angles(POS, *np.radians([HEADING, MOUNT_DOWN_ELEVATION, ROLL]))


def test_locate_agrees_with_cameratransform_space_from_image(rng):
    ctcam = _ct_camera()
    px = np.column_stack([rng.uniform(0, 1919, 300), rng.uniform(560, 1079, 300)])
    ours = ground_points(CAM, MOUNT, 0.0, 0.0, px).world
    theirs = ctcam.spaceFromImage(px, Z=0)
    assert np.abs(ours - theirs).max() < 1e-6


def test_footprint_agrees_with_cameratransform_image_border():
    """cameratransform's getImageBorder samples the border at pixel coordinates 0 .. W (the pixels' outer edge in
    its convention, -0.5 .. W - 0.5 in OpenCV's): its ground points of those pixels equal ours, and our footprint's
    vertices equal its spaceFromImage of our border pixels (same camera, ground fully in view)."""
    from ptzcal.geometry.world import border_pixels, image_border

    ctcam = _ct_camera()
    border = np.asarray(ctcam.getImageBorder(resolution=40), dtype=np.float64)
    pan, tilt = 0.0, 0.0
    fp = footprint(CAM, MOUNT_DOWN, pan, tilt, max_range=1e6)
    assert not fp.clipped
    ours_on_theirs = ground_points(CAM, MOUNT_DOWN, pan, tilt, border).world
    assert np.abs(ours_on_theirs - _ct_camera(MOUNT_DOWN_ELEVATION).spaceFromImage(border, Z=0)).max() < 1e-6
    _, s = image_border(CAM.image_size)
    ref = _ct_camera(MOUNT_DOWN_ELEVATION).spaceFromImage(border_pixels(s, CAM.image_size), Z=0)
    # same vertices up to the polygon's orientation (ours counter-clockwise seen from above)
    d = np.linalg.norm(fp.vertices[:, None, :] - ref[None], axis=2).min(axis=1)
    assert len(fp.vertices) == len(ref) and d.max() < 1e-6


def test_locate_agrees_with_an_independent_construction(rng):
    """Without cameratransform: the ground point from the projection matrix P = K [R | T], solving
    P [X, Y, 0, 1] ~ [u, v, 1] as a homography (columns 1, 2, 4 of P), independent of the ray code."""
    from ptzcal.geometry.world import world_from_camera

    R = world_from_camera(MOUNT, 0.3, -0.2).T
    P = CAM.K @ np.hstack([R, -R @ MOUNT.position[:, None]])
    H = P[:, [0, 1, 3]]
    px = np.column_stack([rng.uniform(0, 1919, 200), rng.uniform(700, 1079, 200)])
    g = np.linalg.solve(H, np.column_stack([px, np.ones(len(px))]).T).T
    g = g[:, :2] / g[:, 2:]
    ours = ground_points(CAM, MOUNT, 0.3, -0.2, px).world
    assert np.abs(ours[:, :2] - g).max() < 1e-6


def test_locate_ellipse_matches_monte_carlo():
    from ptzcal.world import locate

    rng = np.random.default_rng(11)
    cov = np.diag([0.02, 0.02, 0.05, 1e-5, 2e-5, 1e-5]) ** 2
    mount = Mount(position=MOUNT.position, world_from_base=MOUNT.world_from_base, covariance=cov)
    model = model_from_intrinsics(CAM).replace(mount=mount)
    px = np.array([[900.0, 900.0], [200.0, 1000.0]])
    r = locate(model, px, 0.0, 0.0, pixel_sigma_px=0.7)
    n = 2000
    samples = np.empty((n, 2, 2))
    draws = rng.multivariate_normal(np.zeros(6), cov, n)
    for k in range(n):  # Monte Carlo draws of the mount and the pixels
        noisy = px + rng.normal(0, 0.7, px.shape)
        samples[k] = ground_points(CAM, mount.perturbed(draws[k]), 0.0, 0.0, noisy).world[:, :2]
    for i in range(2):
        mc = np.cov(samples[:, i].T)
        assert np.allclose(np.sqrt(np.diag(mc)), np.sqrt(np.diag(r.covariance_xy[i])), rtol=0.06)
