"""A surveyed world scene seen by a mounted PTZ camera, with known truth: what ``ptzcal register`` takes in.

:func:`survey_scene` draws surveyed points around a camera on a pole, aims the head near some of them (each
pose centres one point, then moves a little) and records every point in view at every pose: pan, tilt
(radians), pixel and world point, observation by observation. The head may carry its own errors (a tilt-axis
error and a base roll, :mod:`ptzcal.geometry.head`): the truth ``mount`` carries them and the pixels are
projected through them. Noise-free unless ``pixel_sigma_px`` is given.

One generator for the mount-registration tests (tests/geometry/test_mount_fit.py), the world tests and
benchmarks/bench_world.py.

Example
-------
>>> s = survey_scene(7, n_points=10, n_poses=4)
>>> s.pixels.shape[1], s.world.shape[1], len(s.pan) == len(s.tilt) == len(s.pixels) == len(s.world)
(2, 3, True)
>>> bool(s.camera.image_size == (1920, 1080)) and s.mount.head_errors == (0.0, 0.0)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.camera import Intrinsics
from ..geometry.world import Mount, aim_at_world, project

#: the default camera: 1920x1080 with barrel distortion
SURVEY_CAMERA = Intrinsics(fx=1500.0, fy=1500.0, ox=960.0, oy=540.0, image_width=1920, image_height=1080,
                           distortion_model="plumb_bob", distortion=(-0.12, 0.05, 0.0, 0.0, 0.0))

#: the default mount: 9.5 m up, heading 35 deg, base tilted 1.5 deg up and rolled -0.8 deg
SURVEY_MOUNT = Mount.from_angles([12.0, -7.0, 9.5], np.radians(35.0), np.radians(1.5), np.radians(-0.8))

#: the default survey box around the camera: x, y, z ranges in world metres
SURVEY_BOX = ((-40.0, 60.0), (-30.0, 70.0), (0.0, 3.0))


@dataclass(frozen=True)
class SurveyScene:
    """Surveyed ``points`` (M, 3) m, the ``camera`` (:class:`Intrinsics`), the true ``mount`` (with its head
    errors), and the observations: ``pan``, ``tilt`` (N,) radians, ``pixels`` (N, 2) (with noise when asked),
    ``world`` (N, 3) m; ``pose_index`` (N,) which of the poses saw each one."""

    points: np.ndarray
    camera: Intrinsics
    mount: Mount
    pan: np.ndarray
    tilt: np.ndarray
    pixels: np.ndarray
    world: np.ndarray
    pose_index: np.ndarray

    def table(self) -> np.ndarray:
        """The observations as ``ptzcal register`` reads them: rows ``pan_deg tilt_deg u v X Y Z`` (N, 7)."""
        return np.column_stack([np.degrees(self.pan), np.degrees(self.tilt), self.pixels, self.world])


def survey_scene(seed, n_points: int = 15, n_poses: int = 8, *, camera: Intrinsics = SURVEY_CAMERA,
                 mount: Mount = SURVEY_MOUNT, head_errors=None, box=SURVEY_BOX, jitter_rad: float = 0.05,
                 pixel_sigma_px: float = 0.0) -> SurveyScene:
    """A seeded survey scene (module doc). ``seed``: an int or a ``numpy.random.Generator`` (used as is, so a
    caller's stream goes on after it). ``n_points`` uniform in ``box`` (((x0, x1), (y0, y1), (z0, z1)) m);
    ``n_poses`` poses each centring a different point (``n_poses <= n_points``), moved by up to ``jitter_rad``
    in pan and tilt; ``head_errors`` (tilt-axis error, base roll) radians, default the mount's own;
    ``pixel_sigma_px``: Gaussian pixel noise (drawn after the scene)."""
    rng = np.random.default_rng(seed)
    truth = mount if head_errors is None else mount.with_head_errors(head_errors)
    (x0, x1), (y0, y1), (z0, z1) = box
    X = np.column_stack([rng.uniform(x0, x1, n_points), rng.uniform(y0, y1, n_points), rng.uniform(z0, z1, n_points)])
    pan0, tilt0 = aim_at_world(truth, X[rng.choice(n_points, n_poses, replace=False)])
    pan = np.repeat(pan0 + rng.uniform(-jitter_rad, jitter_rad, n_poses), n_points)
    tilt = np.repeat(tilt0 + rng.uniform(-jitter_rad, jitter_rad, n_poses), n_points)
    Xr = np.tile(X, (n_poses, 1))
    pose = np.repeat(np.arange(n_poses), n_points)
    p = project(camera, truth, pan, tilt, Xr)
    keep = p.in_view
    uv = p.pixels[keep]
    if pixel_sigma_px:
        uv = uv + rng.normal(0.0, pixel_sigma_px, uv.shape)
    return SurveyScene(points=X, camera=camera, mount=truth, pan=pan[keep], tilt=tilt[keep], pixels=uv,
                       world=Xr[keep], pose_index=pose[keep])
