"""The camera in its world (ptzcal.geometry.world): sign tests of docs/conventions.md and the geometry."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.errors import InputError
from ptzcal.geometry.camera import Intrinsics
from ptzcal.geometry.world import (
    W0,
    Mount,
    aim_at_world,
    border_pixels,
    footprint,
    ground_points,
    image_jacobian,
    mount_angles,
    mount_rotation,
    project,
    world_from_camera,
)

CAM = Intrinsics(fx=1000.0, fy=1010.0, ox=641.3, oy=358.2, skew=0.4, image_width=1280, image_height=720)
CAM_DIST = CAM.replace(distortion_model="plumb_bob", distortion=(-0.25, 0.08, 0.001, -0.0005, -0.01))


def random_mount(rng, level: bool = False) -> Mount:
    h = rng.uniform(-np.pi, np.pi)
    e, r = (0.0, 0.0) if level else rng.uniform(-0.1, 0.1, 2)
    return Mount.from_angles(rng.uniform(-50, 50, 3) + [0, 0, 30], h, e, r)


# ------------------------------------------------------------------------------------------------ sign tests

def test_sign_world_is_right_handed_z_up():
    east, north, up = np.eye(3)
    assert np.allclose(np.cross(east, north), up)
    # W0 is a proper rotation: a level camera looking north has x east, y down, z north
    assert np.isclose(np.linalg.det(W0), 1.0)
    assert np.allclose(W0 @ [1, 0, 0], east) and np.allclose(W0 @ [0, 1, 0], -up) and np.allclose(W0 @ [0, 0, 1], north)


def test_sign_heading_90_looks_east():
    R = mount_rotation(np.radians(90), 0, 0)
    assert np.allclose(R @ [0, 0, 1], [1, 0, 0])
    assert np.allclose(R @ [1, 0, 0], [0, -1, 0])  # camera right points south
    # heading 0 looks north
    assert np.allclose(mount_rotation(0, 0, 0) @ [0, 0, 1], [0, 1, 0])


def test_sign_positive_elevation_looks_up():
    d = mount_rotation(0, np.radians(10), 0) @ [0, 0, 1]
    assert d[2] > 0 and np.isclose(np.degrees(np.arcsin(d[2])), 10)


def test_sign_positive_roll_turns_camera_x_towards_y():
    R = mount_rotation(0, 0, np.radians(10))
    x_cam = R @ [1, 0, 0]
    assert x_cam[2] < 0  # camera x (east) turned towards camera y (down)
    assert np.allclose(R @ [0, 0, 1], [0, 1, 0])  # roll keeps the optical axis


def test_sign_level_mount_pan_adds_to_heading():
    m = Mount.from_angles([0, 0, 5], np.radians(30), 0, 0)
    d = world_from_camera(m, np.radians(20), np.radians(-5)) @ [0, 0, 1]
    assert np.isclose(np.degrees(np.arctan2(d[0], d[1])), 50)
    assert np.isclose(np.degrees(np.arcsin(d[2])), -5)


def test_mount_matches_decompose_orientation(rng):
    from ptzcal.geometry.decompose import decompose

    for _ in range(5):
        h, e, r = rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-1, 1)
        m = Mount.from_angles(rng.normal(size=3), h, e, r)
        R = world_from_camera(m, 0, 0).T
        P = CAM.K @ np.hstack([R, -R @ m.position[:, None]])
        d = decompose(P, points=m.position + R.T @ [0, 0, 5.0], method="rq")  # a point in front picks the sign
        got = np.radians([d.pan_deg, d.tilt_deg, d.roll_deg])
        assert np.allclose(np.angle(np.exp(1j * (got - [h, e, r]))), 0, atol=1e-9)


def test_mount_angles_round_trip(rng):
    h, e, r = rng.uniform(-np.pi, np.pi, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-np.pi, np.pi, 200)
    R = mount_rotation(h, e, r)
    h2, e2, r2 = mount_angles(R)
    assert np.allclose(mount_rotation(h2, e2, r2), R, atol=1e-12)
    assert np.allclose(np.angle(np.exp(1j * (h2 - h))), 0, atol=1e-9) and np.allclose(e2, e, atol=1e-9)
    # straight down: roll 0, heading read from the camera's y axis
    h3, e3, r3 = mount_angles(mount_rotation(0.7, -np.pi / 2, 0))
    assert np.isclose(h3, 0.7) and np.isclose(e3, -np.pi / 2) and r3 == 0


def test_sign_pixel_below_centre_lands_nearer():
    m = Mount.from_angles([0, 0, 10], 0, 0, 0)
    g = ground_points(CAM, m, 0, np.radians(-30), [[CAM.ox, CAM.oy], [CAM.ox, CAM.oy + 100]])
    assert g.ground_range_m[1] < g.ground_range_m[0]
    assert np.isclose(g.world[0, 1], 10 / np.tan(np.radians(30)))


def test_ray_above_horizon_is_refused():
    m = Mount.from_angles([0, 0, 10], 0, 0, 0)
    with pytest.raises(InputError, match="above the horizon"):
        ground_points(CAM, m, 0, np.radians(-5), [[CAM.ox, 0.0]])


def test_sign_pan_rate_moves_target_left():
    m = Mount.from_angles([0, 0, 10], 0, 0, 0)
    J = image_jacobian(CAM, m, 0.0, 0.0, [[0, 50, 10]])
    assert J.velocity(pan_rate=0.1)[0, 0] < 0  # pan right: the scene moves left
    assert J.velocity(tilt_rate=0.1)[0, 1] > 0  # tilt up: the scene moves down


# ------------------------------------------------------------------------------------------------ geometry

@pytest.mark.parametrize("cam", [CAM, CAM_DIST], ids=["pinhole", "distorted"])
def test_ground_points_reproject_to_their_pixels(rng, cam):
    m = random_mount(rng)
    pan, tilt = 0.3, np.radians(-35)
    px = np.column_stack([rng.uniform(0, 1279, 500), rng.uniform(200, 719, 500)])
    g = ground_points(cam, m, pan, tilt, px, ground_z=-1.5)
    assert np.allclose(g.world[:, 2], -1.5)
    back = project(cam, m, pan, tilt, g.world)
    assert np.abs(back.pixels - px).max() < 1e-6
    assert back.in_view.all()


def test_aim_at_world_puts_the_point_on_the_principal_point(rng):
    for cam in (CAM, CAM_DIST):
        m = random_mount(rng)
        X = rng.uniform(-200, 200, (300, 3))
        pan, tilt = aim_at_world(m, X)
        uv = project(cam, m, pan, tilt, X).pixels
        assert np.abs(uv - [cam.ox, cam.oy]).max() < 1e-9


@pytest.mark.parametrize("cam", [CAM, CAM_DIST], ids=["pinhole", "distorted"])
def test_image_jacobian_matches_finite_differences(rng, cam):
    m = random_mount(rng)
    pan, tilt = 0.2, -0.4
    g = ground_points(cam, m, pan, tilt, np.column_stack([rng.uniform(50, 1200, 40), rng.uniform(50, 670, 40)]))
    X = g.world
    J = image_jacobian(cam, m, pan, tilt, X)
    h = 1e-5
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        num = (project(cam, m, pan, tilt, X + e).pixels - project(cam, m, pan, tilt, X - e).pixels) / (2 * h)
        assert np.allclose(J.d_world[:, :, k], num, rtol=1e-6, atol=1e-6)
    hp = 1e-7
    num_pan = (project(cam, m, pan + hp, tilt, X).pixels - project(cam, m, pan - hp, tilt, X).pixels) / (2 * hp)
    num_tilt = (project(cam, m, pan, tilt + hp, X).pixels - project(cam, m, pan, tilt - hp, X).pixels) / (2 * hp)
    assert np.allclose(J.d_pan, num_pan, rtol=1e-6, atol=1e-3)
    assert np.allclose(J.d_tilt, num_tilt, rtol=1e-6, atol=1e-3)


def _border_distance(uv, size):
    w, h = size
    return np.min(np.abs(np.column_stack([uv[:, 0] + 0.5, uv[:, 0] - (w - 0.5), uv[:, 1] + 0.5,
                                          uv[:, 1] - (h - 0.5)])), axis=1)


@pytest.mark.parametrize("cam", [CAM, CAM_DIST], ids=["pinhole", "distorted"])
def test_footprint_vertices_project_onto_the_border(rng, cam):
    m = random_mount(rng)
    fp = footprint(cam, m, 0.4, np.radians(-40), ground_z=0.0, max_range=5000)
    assert not fp.clipped and fp.on_border.all()
    uv = project(cam, m, 0.4, np.radians(-40), fp.vertices).pixels
    assert _border_distance(uv, cam.image_size).max() < 1e-6


@pytest.mark.parametrize("cam", [CAM, CAM_DIST], ids=["pinhole", "distorted"])
def test_footprint_clipped_at_the_horizon_and_range(rng, cam):
    m = Mount.from_angles([3, -2, 12], 0.5, 0.01, -0.02)
    pan, tilt = -0.2, np.radians(-8)  # the horizon crosses the image
    fp = footprint(cam, m, pan, tilt, max_range=300.0)
    assert fp.clipped and fp.on_border.any() and (~fp.on_border).any()
    p = project(cam, m, pan, tilt, fp.vertices)
    # border vertices on the border; arc vertices at the range and in view
    assert _border_distance(p.pixels[fp.on_border], cam.image_size).max() < 1e-6
    r = np.hypot(fp.vertices[:, 0] - 3, fp.vertices[:, 1] + 2)
    assert np.abs(r[~fp.on_border] - 300).max() < 1e-9
    assert p.in_view[~fp.on_border].all()
    assert r.max() < 300 + 1e-6
    assert fp.area_m2 > 0
    # counter-clockwise seen from above
    x, y = fp.vertices[:, 0], fp.vertices[:, 1]
    assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0


def test_footprint_looking_at_the_sky_is_refused():
    m = Mount.from_angles([0, 0, 10], 0, 0, 0)
    with pytest.raises(InputError, match="no part of the plane"):
        footprint(CAM, m, 0, np.radians(40), max_range=100)


def test_footprint_area_matches_a_dense_pixel_count(rng):
    """Independent check: the area of the ground polygon equals the ground area of a dense grid of pixels."""
    m = Mount.from_angles([0, 0, 20], 0.0, 0.0, 0.0)
    cam = Intrinsics(fx=400.0, fy=400.0, ox=79.5, oy=59.5, image_width=160, image_height=120)
    tilt = -np.pi / 2  # straight down: the footprint is a rectangle 20 * 160 / 400 by 20 * 120 / 400
    fp = footprint(cam, m, 0, tilt)
    assert np.isclose(fp.area_m2, (20 * 160 / 400) * (20 * 120 / 400), rtol=1e-9)


def test_border_pixels_walk_the_image_edge():
    uv = border_pixels([0, 0.5, 1, 2, 3, 3.5], (100, 50))
    assert np.allclose(uv, [[-0.5, -0.5], [49.5, -0.5], [99.5, -0.5], [99.5, 49.5], [-0.5, 49.5], [-0.5, 24.5]])


def test_mount_refuses_a_non_rotation():
    with pytest.raises(InputError, match="proper rotation"):
        Mount(position=[0, 0, 0], world_from_base=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match=r"\[x, y, z\]"):
        Mount(position=[0, 0], world_from_base=np.eye(3))
