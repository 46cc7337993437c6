"""The camera in its world: the pipelines behind ``register``, ``locate``, ``center --world``, ``footprint`` and
``follow`` (docs/world.md), on camera/model files and arrays.

Angles are radians (``pan``, ``tilt``) in these functions and degrees at the command line; world coordinates
are metres in the frame of docs/conventions.md ("The world frame", "The mount"). The geometry is in
:mod:`ptzcal.geometry.world` and :mod:`ptzcal.geometry.mount_fit`.

Example
-------
>>> import numpy as np
>>> from ptzcal.geometry.camera import Intrinsics
>>> from ptzcal.geometry.world import Mount
>>> from ptzcal.model import model_from_intrinsics
>>> cam = Intrinsics(fx=1000, fy=1000, ox=639.5, oy=359.5, image_width=1280, image_height=720)
>>> model = model_from_intrinsics(cam).replace(mount=Mount.from_angles([0, 0, 10], 0, 0, 0))
>>> r = locate(model, [[639.5, 359.5]], pan=0.0, tilt=np.radians(-45))
>>> np.round(r.world, 6).tolist(), round(float(r.range_m[0]), 6)
([[0.0, 10.0, 0.0]], 14.142136)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from .errors import DegenerateDataError, InputError, PtzcalWarning
from .geometry.camera import Intrinsics
from .geometry.head import is_ideal_head
from .geometry.mount_fit import DEFAULT_THRESHOLD_PX, Cameras, MountFit, fit_mount, mount_from_camera_matrix
from .geometry.world import (
    DEFAULT_EDGE_SAMPLES,
    DEFAULT_MAX_RANGE_M,
    MOUNT_STEPS,
    Footprint,
    Mount,
    footprint,
    ground_points,
    head_error_sensitivities,
    project,
)
from .model import PTZModel, model_from_intrinsics

#: a registration whose RMS exceeds this (pixels) gets a warning: intrinsics, poses or survey do not fit
RMS_WARNING_PX = 2.0


def as_model(camera) -> PTZModel:
    """A :class:`PTZModel` from a model, :class:`Intrinsics` or a camera file path."""
    if isinstance(camera, Intrinsics):
        return model_from_intrinsics(camera)
    if not isinstance(camera, PTZModel):
        from .io.camera_files import load_model

        camera = load_model(camera)
    return camera


def mounted(camera) -> PTZModel:
    """The model, which must carry a ``mount`` (InputError naming the file otherwise), its mount on the model's
    head: with the head errors of ``selfcal.head_errors`` (:func:`mount_on_head`)."""
    model = as_model(camera)
    if model.mount is None:
        raise InputError("the camera file has no mount (its position and orientation in the world): make one with "
                         "'ptzcal register'", source=model.source, key="mount")
    return model.replace(mount=mount_on_head(model))


def mount_on_head(model: PTZModel) -> Mount:
    """``model.mount`` with the model's head errors (``PTZModel.head_errors_rad``, from ``selfcal.head_errors``):
    the one place the world commands take them from. A mount that already carries other non-zero errors (built
    in Python) contradicts the file's: InputError naming both."""
    mount, errors = model.mount, model.head_errors_rad()
    if is_ideal_head(errors):
        return mount
    if model.mount_head_errors_differ():
        raise InputError(f"the mount's head errors {np.degrees(mount.head_errors).tolist()} deg contradict "
                         f"selfcal.head_errors {np.degrees(errors).tolist()} deg: give one", source=model.source,
                         key="selfcal.head_errors")
    return mount.with_head_errors(errors)


# ---------------------------------------------------------------------------------------------------- register

@dataclass(frozen=True)
class Observations:
    """Surveyed points seen at head poses: pan, tilt (N,) radians, pixels (N, 2), world (N, 3) m, and the
    intrinsics of each row (:class:`~ptzcal.geometry.mount_fit.Cameras`)."""

    pan: np.ndarray
    tilt: np.ndarray
    pixels: np.ndarray
    world: np.ndarray
    cameras: Cameras


def observations_from_table(table, model: PTZModel, units: str = "deg", zoom=None, source: str | None = None,
                            extrapolate: bool = False) -> Observations:
    """Rows ``pan tilt u v X Y Z [zoom]`` (N, 7 or 8) as :class:`Observations`.

    ``units``: ``deg`` or ``device`` (through the model's ``ptz.pan`` / ``ptz.tilt`` mappings). The zoom column
    needs the model's zoom table and picks each row's intrinsics; without it, ``zoom`` (or the model's
    reference intrinsics) holds for every row.
    """
    t = np.asarray(table, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] not in (7, 8):
        raise InputError(f"observations must be rows 'pan tilt u v X Y Z [zoom]' (7 or 8 columns), got shape "
                         f"{t.shape}", source=source)
    pan_u, tilt_u = t[:, 0], t[:, 1]
    if units == "device":
        if model.pan_units is None or model.tilt_units is None:
            raise InputError("--units device needs the pan and tilt unit mappings (ptz.pan, ptz.tilt) of a PTZ model "
                             "file", source=model.source)
        pan_u, tilt_u = model.pan_units.deg_from_device(pan_u), model.tilt_units.deg_from_device(tilt_u)
    if t.shape[1] == 8:
        if zoom is not None:
            raise InputError("the observations have a zoom column and --zoom was given: use one", source=source)
        zooms, group = np.unique(t[:, 7], return_inverse=True)
        cams = tuple(model.intrinsics_at(float(z), extrapolate=extrapolate) for z in zooms)  # one per zoom value
    else:
        cams, group = (model.intrinsics_at(zoom, extrapolate=extrapolate),), np.zeros(len(t), dtype=np.intp)
    return Observations(pan=np.radians(pan_u), tilt=np.radians(tilt_u), pixels=t[:, 2:4], world=t[:, 4:7],
                        cameras=Cameras(cameras=cams, group=group.astype(np.intp)))


@dataclass(frozen=True)
class Registration:
    """The model with its new ``mount``, and the fit (None for a registration from one camera matrix)."""

    model: PTZModel
    fit: MountFit | None

    def report(self) -> dict:
        """The summary ``ptzcal register`` prints: mount, standard errors, residuals, outliers."""
        from .io.mount_file import mapping_from_mount

        m = mapping_from_mount(self.model.mount)
        out = {"position": m["position"], "orientation": m["orientation"]}
        if "standard_errors" in m:
            out["standard_errors"] = m["standard_errors"]
        if self.fit is not None:
            f = self.fit
            norm = np.hypot(f.residuals_px[:, 0], f.residuals_px[:, 1])
            out.update(rms_px=f.rms_px, max_inlier_px=float(norm[f.inliers].max()), sigma_px=f.sigma_px,
                       sigma_estimated=f.sigma_estimated, threshold_px=f.threshold_px,
                       observations=len(norm), inliers=int(f.inliers.sum()),
                       outlier_rows=(np.flatnonzero(~f.inliers) + 1).tolist())
        return out


def register(observations, camera, *, units: str = "deg", zoom=None, threshold_px: float = DEFAULT_THRESHOLD_PX,
             sigma_px: float | None = None, origin=None, seed: int = 0, source: str | None = None) -> Registration:
    """Register the mount of ``camera`` (model, intrinsics or file) from observations: an array (N, 7 or 8) of
    rows ``pan_deg tilt_deg u v X Y Z [zoom]``, a path to such a table, or :class:`Observations`.

    ``origin``: (latitude_deg, longitude_deg, height_m) of the world origin when the world is a local east-north-up
    frame (for GeoJSON in longitude/latitude). The head's rotation includes the model's head errors
    (``selfcal.head_errors``), which the mount then carries, and with their standard errors the mount's
    ``head_error_jacobian`` (how the fit would move with them). Warns when the RMS exceeds :data:`RMS_WARNING_PX` or
    when more than a fifth of the observations are outliers.
    """
    model = as_model(camera)
    obs = _observations(observations, model, units, zoom, source)
    try:
        fit = fit_mount(None, obs.pan, obs.tilt, obs.pixels, obs.world, threshold_px=threshold_px, sigma_px=sigma_px,
                        seed=seed, cameras=obs.cameras, head_errors=model.head_errors_rad(),
                        head_error_sensitivity=any(model.head_error_se_rad()))
    except (InputError, DegenerateDataError) as exc:
        raise exc.with_source(source) if source else exc from None
    mount = _with_origin(fit.mount, origin)
    _warn_fit(fit, source)
    _warn_replaced(model)
    return Registration(model=model.replace(mount=mount), fit=fit)


def _warn_replaced(model: PTZModel) -> None:
    if model.mount is not None:
        old = np.round(model.mount.position, 3).tolist()
        warnings.warn(f"{model.source or 'the camera'}: its mount (position {old} m) is replaced by the new "
                      "registration", PtzcalWarning, stacklevel=3)


def _observations(observations, model, units, zoom, source) -> Observations:
    if isinstance(observations, Observations):
        return observations
    if isinstance(observations, (str, bytes)) or hasattr(observations, "__fspath__"):
        from .io.text import read_table, source_name

        source = source or source_name(observations)
        observations = read_table(observations, (7, 8), finite=True)
    return observations_from_table(observations, model, units, zoom, source)


def _with_origin(mount: Mount, origin) -> Mount:
    if origin is None:
        return mount
    lat, lon, h = (float(v) for v in origin)
    if not (-90 <= lat <= 90 and -540 <= lon <= 540 and np.isfinite(h)):
        raise InputError(f"origin must be latitude in [-90, 90], longitude in [-540, 540] degrees and a finite height, "
                         f"got {lat:g} {lon:g} {h:g}")
    return replace(mount, origin=(lat, lon, h))


def _warn_fit(fit: MountFit, source) -> None:
    where = f"{source}: " if source else ""
    if fit.rms_px > RMS_WARNING_PX:
        warnings.warn(f"{where}the mount fits with an RMS of {fit.rms_px:.3g} px (above {RMS_WARNING_PX:g}): check the "
                      "intrinsics (zoom), the head's units and the survey", PtzcalWarning, stacklevel=3)
    n_out = int((~fit.inliers).sum())
    if n_out > 0.2 * len(fit.inliers):
        warnings.warn(f"{where}{n_out} of {len(fit.inliers)} observations are outliers (beyond {fit.threshold_px:g} "
                      "px): the mount rests on the rest; check the outlier rows", PtzcalWarning, stacklevel=3)


def register_from_camera_matrix(matrix, camera, pan: float, tilt: float, points=None, origin=None,
                                source: str | None = None) -> Registration:
    """The mount from one 3x4 camera matrix (e.g. ``ptzcal estimate`` output) taken at head pose (pan, tilt).

    The matrix is decomposed (RQ; ``points`` in front of the camera choose its sign); its focal length is checked
    against the camera file's (a warning beyond 5 %). One matrix carries no covariance of the head: the mount has
    no standard errors (said in a warning).
    """
    from .geometry.decompose import decompose

    model = as_model(camera)
    d = decompose(matrix, method="rq", points=points)
    if d.handedness != "right":
        raise InputError("the camera matrix is mirrored (left-handed image axes): it cannot be a PTZ camera's",
                         source=source)
    cam = model.intrinsics_at(None) if model.intrinsics is not None or len(model.zoom_table) == 1 else None
    if cam is not None and abs(d.fx / cam.fx - 1) > 0.05:
        warnings.warn(f"{source or 'the camera matrix'}: its focal length ({d.fx:.6g} px) differs from the camera "
                      f"file's ({cam.fx:.6g} px) by {100 * abs(d.fx / cam.fx - 1):.1f} %: is it the same zoom?",
                      PtzcalWarning, stacklevel=2)
    warnings.warn("a mount from one camera matrix has no standard errors (register from observations at several "
                  "poses for them)", PtzcalWarning, stacklevel=2)
    mount = _with_origin(mount_from_camera_matrix(d.rotation, d.camera_center, pan, tilt, model.head_errors_rad()),
                         origin)
    _warn_replaced(model)
    return Registration(model=model.replace(mount=mount), fit=None)


# ------------------------------------------------------------------------------------------------------ locate

@dataclass(frozen=True)
class Located:
    """Pixels taken to the plane z = H: ``world`` (N, 3), ``range_m`` (N,) from the camera centre,
    ``ground_range_m`` (N,) from its foot, ``covariance_xy`` (N, 2, 2) m^2, and the 1-sigma ellipse
    ``semi_major_m``, ``semi_minor_m``, ``major_azimuth_deg`` (compass bearing of the major axis, [0, 180))."""

    world: np.ndarray
    range_m: np.ndarray
    ground_range_m: np.ndarray
    covariance_xy: np.ndarray
    semi_major_m: np.ndarray
    semi_minor_m: np.ndarray
    major_azimuth_deg: np.ndarray
    pixel_sigma_px: float


def _camera_at(model: PTZModel, zoom, extrapolate=False) -> Intrinsics:
    return model.intrinsics_at(zoom, extrapolate=extrapolate)


def locate(camera, pixels, pan: float, tilt: float, *, zoom=None, ground_z: float = 0.0, pixel_sigma_px: float = 1.0,
           extrapolate: bool = False) -> Located:
    """Where pixels (N, 2) seen at head pose (pan, tilt) radians meet the plane z = ``ground_z``, with the
    1-sigma uncertainty from pixel noise ``pixel_sigma_px`` and the mount's covariance (when it has one).

    ``cov = sigma^2 J_uv J_uv^T + J_m Sigma_m J_m^T + sum_e (J_e sigma_e)^2`` for the ground point's x, y, the
    Jacobians by central differences (1e-3 px; 1e-6 m and 1e-8 rad of the mount; 1e-3 SE of each head error
    of ``selfcal.head_errors``, through the registration when the mount has a ``head_error_jacobian``:
    :func:`~ptzcal.geometry.world.mount_with_head_error_step`). A ray at or above the horizon is refused
    (InputError with its elevation).
    """
    model = mounted(camera)
    cam = _camera_at(model, zoom, extrapolate)
    mount = model.mount
    px = np.asarray(pixels, dtype=np.float64)
    hit = ground_points(cam, mount, pan, tilt, px, ground_z)
    cov = _ground_covariance(cam, mount, pan, tilt, hit.world, px, ground_z, pixel_sigma_px, model.head_error_se_rad())
    w, v = np.linalg.eigh(cov)
    major = v[:, :, 1]
    az = np.mod(np.degrees(np.arctan2(major[:, 0], major[:, 1])), 180.0)
    return Located(world=hit.world, range_m=hit.range_m, ground_range_m=hit.ground_range_m, covariance_xy=cov,
                   semi_major_m=np.sqrt(np.clip(w[:, 1], 0, None)), semi_minor_m=np.sqrt(np.clip(w[:, 0], 0, None)),
                   major_azimuth_deg=az, pixel_sigma_px=float(pixel_sigma_px))


def _ground_xy(cam, mount, pan, tilt, px, ground_z) -> np.ndarray:
    return ground_points(cam, mount, pan, tilt, px, ground_z).world[:, :2]


def _ground_covariance(cam, mount, pan, tilt, world, px, ground_z, sigma, head_error_se=(0.0, 0.0)) -> np.ndarray:
    h = 1e-3
    J_uv = np.empty((len(px), 2, 2))
    for k in range(2):  # u, then v
        e = np.zeros(2)
        e[k] = h
        J_uv[:, :, k] = (_ground_xy(cam, mount, pan, tilt, px + e, ground_z)
                         - _ground_xy(cam, mount, pan, tilt, px - e, ground_z)) / (2 * h)
    cov = sigma ** 2 * np.einsum("nik,njk->nij", J_uv, J_uv)
    if mount.covariance is not None:
        J_m = np.empty((len(px), 2, 6))
        for k in range(6):  # the mount's six parameters
            p = np.zeros(6)
            p[k] = MOUNT_STEPS[k]
            J_m[:, :, k] = (_ground_xy(cam, mount.perturbed(p), pan, tilt, px, ground_z)
                            - _ground_xy(cam, mount.perturbed(-p), pan, tilt, px, ground_z)) / (2 * MOUNT_STEPS[k])
        cov = cov + np.einsum("nik,kl,njl->nij", J_m, mount.covariance, J_m)
    def diff(up, down):
        return _ground_xy(cam, up, pan, tilt, px, ground_z) - _ground_xy(cam, down, pan, tilt, px, ground_z)

    for j in head_error_sensitivities(mount, head_error_se, diff):
        cov = cov + np.einsum("ni,nj->nij", j, j)  # j: per standard error
    return cov


# ------------------------------------------------------------------------------------------------ center --world

def aim_at_world(camera, world, pan: float = 0.0, tilt: float = 0.0, tilt_range=None, pan_range=None,
                 clamp: bool = False):
    """The head pose that puts world points (N, 3) on the principal point, from the current pose (pan, tilt)
    radians, under the head's ranges: an :class:`ptzcal.geometry.aim.AimResult` (``aim``'s wrapping and ranges).

    Exact: ``d = world_from_base^T (X - C)`` and ``pan = atan2(d_x, d_z)``, ``tilt = atan2(-d_y, hypot(d_x, d_z))``
    for the ideal head; with head errors the closed-form inverse ``pose_from_direction(d, δ)``, so the point lands
    on the real head's optical axis.
    """
    from .geometry.aim import aim_directions
    from .geometry.validate import as_points

    model = camera if isinstance(camera, Mount) else None
    mount = model if model is not None else mounted(camera).mount
    X = as_points(world, 3, "world points")
    d = (X - mount.position) @ mount.world_from_base
    n = np.linalg.norm(d, axis=1)
    if not (n > 0).all():
        raise DegenerateDataError(f"world point {int(np.flatnonzero(~(n > 0))[0])} is at the camera centre: it has "
                                  "no direction")
    return aim_directions(d / n[:, None], pan, tilt, tilt_range=tilt_range, clamp=clamp, pan_range=pan_range,
                          tilt_axis_error=mount.head_errors[0])


@dataclass(frozen=True)
class WorldCenter:
    """:func:`center_on_world`: the inner :class:`ptzcal.aiming.CenterResult` (its ``pixels`` are the world
    points) and the world columns (world_x/y/z_m, range_m, and zoom, field_width_m with a field width)."""

    result: object
    world_columns: dict

    @property
    def trajectory(self):
        return self.result.trajectory

    @property
    def track_px(self):
        return self.result.track_px

    def columns(self) -> dict:
        inner = {k: v for k, v in self.result.columns().items() if k not in ("u", "v")}
        return {**self.world_columns, **inner}

    def unreachable_message(self, single: bool) -> str | None:
        return self.result.unreachable_message(single)


def center_on_world(camera, world, pan=0.0, tilt=0.0, *, zoom=None, extrapolate: bool = False, units: str = "deg",
                    tilt_range_deg=None, pan_range_deg=None, clamp: bool = False, max_rate_deg=None,
                    max_accel_deg=None, trajectory_dt=None, field_width_m=None, names=("pan", "tilt")) -> WorldCenter:
    """``ptzcal center --world``: the pose that puts world points (N, 3) on the principal point from the current
    pose (degrees or device units), with :mod:`ptzcal.aiming`'s pose rules, ranges, slew times and trajectory.

    ``field_width_m``: choose the zoom (:func:`zoom_for_field_width`, the first point's distance) instead of
    ``zoom``; a warning when the zoom table cannot reach it. With a mount covariance or a standard error of the
    head's errors, ``pan_se_deg`` and ``tilt_se_deg`` of the pose
    (:func:`ptzcal.geometry.world.aim_standard_errors`).
    """
    from .aiming import CenterResult, start_and_travel
    from .geometry.aim import pan_in_travel
    from .geometry.kinematics import plan_move, slew_time
    from .geometry.validate import as_points
    from .geometry.world import aim_standard_errors, project

    model = mounted(camera)
    X = as_points(world, 3, "world points")
    rng = np.linalg.norm(X - model.mount.position, axis=1)
    cols = {"world_x_m": X[:, 0], "world_y_m": X[:, 1], "world_z_m": X[:, 2], "range_m": rng}
    if field_width_m is not None:
        if zoom is not None:
            raise InputError("give a zoom or a field width, not both")
        z, reached = zoom_for_field_width(model, rng[:1], field_width_m)
        _warn_field(model, rng[0], field_width_m, reached[0])
        zoom = float(z[0])
        cols.update(zoom=np.full(len(X), zoom), field_width_m=rng * reached[0] / rng[0])
    head = model.head_at(zoom, extrapolate=extrapolate)
    pan_deg, tilt_deg, pan_rng, tilt_rng = start_and_travel(head, pan, tilt, units, names, pan_range_deg,
                                                            tilt_range_deg, clamp, max_rate_deg, max_accel_deg)
    pan0, tilt0 = np.radians(pan_deg), np.radians(tilt_deg)
    t_rng = None if tilt_rng is None else np.radians(tilt_rng)
    p_rng = None if pan_rng is None else np.radians(pan_rng)
    exact = aim_at_world(model, X, pan0, tilt0, tilt_range=t_rng, pan_range=p_rng)
    r = aim_at_world(model, X, pan0, tilt0, tilt_range=t_rng, pan_range=p_rng, clamp=True) if clamp else exact
    slew = traj = track = None
    if max_rate_deg is not None:
        v, a = np.radians(max_rate_deg), np.radians(max_accel_deg)
        slew = slew_time(r.delta_pan, r.delta_tilt, v, a, wrap_pan=False)
        if trajectory_dt is not None and (r.reachable[0] or r.clamped):  # no trajectory to an unreachable pose
            traj = plan_move((pan0, tilt0), (pan0 + r.delta_pan[0], r.tilt[0]), v, a, trajectory_dt, wrap_pan=False)
            track = project(head.intrinsics, model.mount, traj.pan, traj.tilt, np.repeat(X[:1], len(traj.pan),
                                                                                          axis=0)).pixels
    pan_from = pan_deg if pan_rng is None else float(pan_in_travel(pan_deg, pan_rng, 360.0))
    pose_se = None
    if model.mount.covariance is not None or any(head.head_error_se):
        pose_se = tuple(np.degrees(aim_standard_errors(model.mount, X, head.head_error_se)))
    inner = CenterResult(head=head, pixels=X, aim=r, exact=exact, pan_from_deg=pan_from, tilt_from_deg=tilt_deg,
                         pan_range_deg=pan_rng, tilt_range_deg=tilt_rng, device=units == "device", slew=slew,
                         trajectory=traj, track_px=track, pose_se_deg=pose_se)
    return WorldCenter(result=inner, world_columns=cols)


def _warn_field(model, distance, wanted, reached) -> None:
    if not np.isclose(reached, wanted, rtol=1e-3):
        lo, hi = model.zoom_range
        end = "widest" if reached < wanted else "longest"
        warnings.warn(f"a field {wanted:g} m wide at {distance:.4g} m is beyond the zoom table ({lo:g}..{hi:g}): "
                      f"the {end} zoom gives {reached:.4g} m", PtzcalWarning, stacklevel=3)


def zoom_for_field_width(model: PTZModel, distance_m, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Zoom values (N,) at which the image is ``width_m`` metres across at ``distance_m`` (N,) along the optical
    axis, and the width reached (the table's end where the wish is beyond it).

    The width across the image through the principal point: ``distance (x_right - x_left)`` of the undistorted
    normalized coordinates of the left and right image edges on the principal point's row. Found on a dense
    sampling of the zoom table (4096 values, 512 with distortion, then linear interpolation of the width curve).
    """
    from .geometry.aim import rays_from_pixels

    if not model.zoom_table or len(model.zoom_table) < 2:
        raise InputError("--field-width needs a zoom table (ptz.zoom with at least two steps) to pick a zoom from",
                         source=model.source, key="ptz.zoom")
    if model.image_width is None:
        raise InputError("--field-width needs the image size", source=model.source, key="image_width")
    lo, hi = model.zoom_range
    values = model.evaluate(np.linspace(lo, hi, 4096))
    zs = np.linspace(lo, hi, 4096)
    w = model.image_width
    span = w / values["fx"]  # pinhole: (w - 0.5 - ox) / fx - (-0.5 - ox) / fx on the principal point's row
    if values["distortion"].shape[-1] and np.any(values["distortion"]):
        zs = np.linspace(lo, hi, 512)
        values = model.evaluate(zs)
        span = np.empty(len(zs))
        for i in range(len(zs)):  # 512 zoom samples, two rays each (each zoom's own distortion)
            cam = Intrinsics(fx=float(values["fx"][i]), fy=float(values["fy"][i]), ox=float(values["ox"][i]),
                             oy=float(values["oy"][i]), skew=float(values["skew"][i]),
                             distortion_model=values["distortion_model"], distortion=tuple(values["distortion"][i]))
            r = rays_from_pixels(cam, [[-0.5, cam.oy], [w - 0.5, cam.oy]])
            span[i] = r[1, 0] - r[0, 0]
    d = np.atleast_1d(np.asarray(distance_m, dtype=np.float64))
    want = width_m / d  # the span of normalized coordinates that gives width_m at distance d
    order = np.argsort(span)
    z = np.interp(want, span[order], zs[order])
    reached = d * np.interp(z, zs, span)
    return z, reached


# --------------------------------------------------------------------------------------------------- footprint

def footprint_of(camera, pan: float, tilt: float, *, zoom=None, ground_z: float = 0.0,
                 max_range: float = DEFAULT_MAX_RANGE_M, samples_per_edge: int = DEFAULT_EDGE_SAMPLES,
                 extrapolate: bool = False) -> Footprint:
    """The ground polygon the mounted camera sees at head pose (pan, tilt) radians
    (:func:`ptzcal.geometry.world.footprint`)."""
    model = mounted(camera)
    cam = _camera_at(model, zoom, extrapolate)
    try:
        return footprint(cam, model.mount, pan, tilt, ground_z, max_range, samples_per_edge)
    except InputError as exc:
        raise exc.with_source(model.source) if model.source else exc from None


def targets_in_view(camera, targets, pan: float, tilt: float, *, zoom=None, extrapolate: bool = False):
    """(in_view (N,) bool, pixels (N, 2)) of world targets (N, 3) at head pose (pan, tilt)."""
    model = mounted(camera)
    cam = _camera_at(model, zoom, extrapolate)
    p = project(cam, model.mount, pan, tilt, targets)
    return p.in_view, p.pixels


def lonlat_from_world(origin, world) -> np.ndarray:
    """Longitude, latitude (degrees) and ellipsoidal height (m) of world points (N, 3) in the east-north-up frame at
    ``origin`` = (latitude_deg, longitude_deg, height_m) on WGS 84, through pyproj's topocentric conversion (the
    optional extra ``geo``; InputError saying how to install it when missing)."""
    try:
        from pyproj import Transformer
    except ImportError:
        raise InputError("longitude/latitude output needs pyproj: pip install 'ptzcal[geo]' (or give --world-frame "
                         "to write world metres)") from None
    lat0, lon0, h0 = origin
    pipeline = (f"+proj=pipeline +step +proj=cart +ellps=WGS84 +step +proj=topocentric +ellps=WGS84 "
                f"+lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}")
    t = Transformer.from_pipeline(pipeline)
    X = np.asarray(world, dtype=np.float64)
    lon, lat, h = t.transform(X[:, 0], X[:, 1], X[:, 2], direction="INVERSE")
    return np.column_stack([lon, lat, h])


def footprint_geojson(fp: Footprint, model: PTZModel, pan: float, tilt: float, *, zoom=None, targets=None,
                      world_frame: bool = False) -> dict:
    """The footprint as a GeoJSON FeatureCollection: the polygon (closed, counter-clockwise), the camera's foot
    as a point and the ``targets`` (N, 3) with ``in_view``. Coordinates are longitude/latitude (RFC 7946) when the
    mount has a geographic ``origin`` (unless ``world_frame``), else world metres (x, y; "crs": world metres)."""
    mount = model.mount
    geographic = mount.origin is not None and not world_frame

    def coords(P):
        P = np.atleast_2d(P)
        return (lonlat_from_world(mount.origin, P)[:, :2] if geographic else P[:, :2]).tolist()

    ring = coords(np.vstack([fp.vertices, fp.vertices[:1]]))
    props = {"camera": model.camera_name, "pan_deg": float(np.degrees(pan)), "tilt_deg": float(np.degrees(tilt)),
             "zoom": None if zoom is None else float(zoom), "ground_z_m": fp.ground_z, "max_range_m": fp.max_range_m,
             "clipped": fp.clipped, "area_m2": fp.area_m2, "vertices": len(fp.vertices),
             "vertices_on_border": int(fp.on_border.sum())}
    features = [{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}, "properties": props},
                {"type": "Feature", "geometry": {"type": "Point", "coordinates": coords(mount.position)[0]},
                 "properties": {"role": "camera", "height_m": float(mount.position[2] - fp.ground_z)}}]
    if targets is not None:
        seen, px = targets_in_view(model, targets, pan, tilt, zoom=zoom)
        T = np.atleast_2d(targets)
        ground = np.hypot(T[:, 0] - mount.position[0], T[:, 1] - mount.position[1])
        for i, (X, ok) in enumerate(zip(T, seen, strict=True)):  # one feature per target
            features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": coords(X)[0]},
                             "properties": {"role": "target", "row": i + 1, "in_view": bool(ok),
                                            "ground_range_m": float(ground[i]),
                                            "within_max_range": bool(ground[i] <= fp.max_range_m),
                                            "u": None if not np.isfinite(px[i, 0]) else float(px[i, 0]),
                                            "v": None if not np.isfinite(px[i, 1]) else float(px[i, 1])}})
    out = {"type": "FeatureCollection", "features": features}
    if not geographic:
        out["crs_note"] = "world metres (x east, y north) of the mount's frame; no geographic origin"
    return out


# ------------------------------------------------------------------------------------------------------ follow

def follow_track(camera, track, max_rate, max_accel, *, dt: float = 0.02, start=(0.0, 0.0), zoom=None,
                 ground_z: float = 0.0, tilt_range=None, extrapolate: bool = False):
    """:func:`ptzcal.geometry.follow.follow` for a mounted camera and a track (M, 3 or 4) of rows ``t X Y [Z]``
    (seconds, metres; Z defaults to ``ground_z``). Limits in rad/s and rad/s^2, the start pose in radians."""
    from .geometry.follow import follow

    model = mounted(camera)
    T = np.asarray(track, dtype=np.float64)
    if T.ndim != 2 or T.shape[1] not in (3, 4) or len(T) < 2:
        raise InputError(f"a track needs at least two rows 't X Y [Z]' (3 or 4 columns), got shape {T.shape}")
    X = T[:, 1:4] if T.shape[1] == 4 else np.column_stack([T[:, 1:3], np.full(len(T), float(ground_z))])
    return follow(_camera_at(model, zoom, extrapolate), model.mount, T[:, 0], X, max_rate, max_accel, dt=dt,
                  start=start, tilt_range=tilt_range)


def follow_summary(r, tolerance_px: float = 1.0) -> dict:
    """The summary ``ptzcal follow`` prints: when the target is first centred, how well it stays there, the limits
    and the largest rate and acceleration used (degrees)."""
    t0 = r.first_centred(tolerance_px)
    after = r.t >= t0 if t0 is not None else np.zeros(len(r.t), bool)
    acc = np.abs(np.diff(np.column_stack([r.pan_rate, r.tilt_rate]), axis=0)) / r.dt if len(r.t) > 1 else \
        np.zeros((1, 2))
    return {"steps": len(r.t), "dt_s": r.dt, "duration_s": float(r.t[-1] - r.t[0]),
            "first_centred_s": None if t0 is None else float(t0 - r.t[0]), "centred_tolerance_px": tolerance_px,
            "max_error_after_centred_px": float(r.error_px[after].max()) if after.any() else None,
            "centred_fraction_after": float(np.mean(r.error_px[after] <= tolerance_px)) if after.any() else None,
            "in_view_fraction": float(np.mean(r.in_view)),
            "max_rate_deg_s": np.degrees(r.max_rate).tolist(), "max_accel_deg_s2": np.degrees(r.max_accel).tolist(),
            "peak_rate_deg_s": np.degrees(np.abs([r.pan_rate, r.tilt_rate]).max(axis=1)).tolist(),
            "peak_accel_deg_s2": np.degrees(acc.max(axis=0)).tolist()}
