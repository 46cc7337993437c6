"""The PTZ camera model: intrinsics per zoom step, device pan/tilt units, evaluation at a zoom value.

A PTZ camera is not one pinhole camera: its focal length (and a little its principal point and
distortion) changes with zoom, and pan/tilt are commanded in device units that map to degrees.
This module holds that model in memory; reading and writing files is :mod:`ptzcal.io.camera_files`
(the schema is in ``docs/model-file.md``).

Device units (docs/conventions.md, "Device units"): ``angle_deg = offset_deg + direction *
scale_deg_per_unit * device``, with ``scale_deg_per_unit > 0`` and ``direction`` +1 or -1, so the
sign lives only in ``direction``. Angles follow ptzcal's pan/tilt signs (pan positive to the
right, tilt positive up).

Zoom: each intrinsic quantity (fx, fy, ox, oy, skew, and each distortion coefficient) is
interpolated over the zoom table with a monotone piecewise-cubic Hermite interpolant
(``scipy.interpolate.PchipInterpolator``, Fritsch-Carlson): between two steps the value stays
between their values, so a monotone focal-vs-zoom table gives a monotone curve. A zoom value
outside the table is refused unless ``extrapolate=True``.

Example
-------
>>> from ptzcal.geometry.camera import Intrinsics
>>> m = PTZModel(image_width=1920, image_height=1080,
...              zoom_table=(ZoomStep(0, 1400, 1400, 960, 540), ZoomStep(1, 4200, 4200, 960, 540)))
>>> round(m.intrinsics_at(0.5).fx) > 1400
True
>>> float(UnitMapping(scale_deg_per_unit=180.0, offset_deg=0.0, direction=-1).deg_from_device(0.5))
-90.0
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import PchipInterpolator

from .errors import InputError, PtzcalWarning
from .geometry.camera import (  # the distortion table and its check live with Intrinsics (one home)
    DISTORTION_MODELS,
    Intrinsics,
    check_distortion,
    distortion_model_for,
)
from .geometry.head import is_ideal_head
from .geometry.limits import MAX_HEAD_ERROR_DEG, MAX_PIXEL_PX, MIN_FOCAL_PX
from .geometry.validate import (
    MAX_IMAGE_SIDE,  # image width / height in pixels: one limit for model and geometry
    finite_number,  # the one number check (also of Intrinsics)
)
from .geometry.world import Mount

__all__ = ["DISTORTION_MODELS", "MAX_IMAGE_SIDE", "PTZModel", "UnitMapping", "ZoomStep", "check_camera_values",
           "distortion_model_for", "model_from_intrinsics"]

SCHEMA_VERSION = 1

#: limits on what a camera model may hold: beyond them the numbers are a broken file, and they overflow or lose
#: all precision downstream (1 / 5e-324 is inf; a 1e308 principal point squares to inf)
MAX_PIXEL_VALUE = MAX_PIXEL_PX  # |fx|, |fy|, |ox|, |oy|, |skew| in pixels (geometry/limits.py)
SCALE_LIMITS_DEG_PER_UNIT = (1e-12, 1e12)  # device units
MAX_ZOOM = 1e9  # |zoom value| (device zoom units: 0..1, 0..65535, focal length in mm x 100, ...)
#: an extrapolated focal length must stay within this factor of the zoom table's focal range (and keep its sign)
EXTRAPOLATION_FOCAL_FACTOR = 2.0


def check_camera_values(values: dict, prefix: str = "") -> None:
    """InputError (naming ``prefix + name``) unless fx, fy, ox, oy, skew in ``values`` are within the limits above:
    |value| <= MAX_PIXEL_VALUE px, and MIN_FOCAL_PX <= |fx|, |fy| (a negative focal length is allowed: the image axes
    of a left-handed camera, as ``decompose`` reports)."""
    for name, v in values.items():
        if name in ("fx", "fy") and not MIN_FOCAL_PX <= abs(v) <= MAX_PIXEL_VALUE:
            raise InputError(f"focal length must be between {MIN_FOCAL_PX:g} and {MAX_PIXEL_VALUE:g} px in magnitude, "
                             f"got {v!r}", key=f"{prefix}{name}")
        if name in ("ox", "oy", "skew") and not abs(v) <= MAX_PIXEL_VALUE:
            raise InputError(f"must be at most {MAX_PIXEL_VALUE:g} px in magnitude, got {v!r}", key=f"{prefix}{name}")


@dataclass(frozen=True)
class UnitMapping:
    """Device units <-> degrees for one axis: ``deg = offset_deg + direction * scale_deg_per_unit * device``.

    ``scale_deg_per_unit`` > 0 (degrees per device unit), ``direction`` +1 when increasing the
    device value increases the ptzcal angle (pan right / tilt up), -1 otherwise. ``range`` is the
    (min, max) of the device values the head accepts, or None. ``standard_errors`` (optional) holds
    ``scale_deg_per_unit`` and ``offset_deg`` standard errors in degrees from ``model fit-units``.

    ``continuous`` (a pan head that turns without end): device values wrap modulo one turn
    (:attr:`turn_units` = 360 / scale device units) into ``[range[0], range[0] + one turn)`` (``[0, one turn)``
    without a range), so :meth:`device_from_deg` of any angle is a value the head accepts; the range then spans
    one turn (within 1 %), e.g. 0..35999 at 0.01 deg per unit. :meth:`shortest_device_delta` is the move the
    shortest way round.

    >>> m = UnitMapping(scale_deg_per_unit=170.0, offset_deg=5.0, range=(-1.0, 1.0))
    >>> float(m.deg_from_device(1.0)), float(m.device_from_deg(5.0))
    (175.0, 0.0)
    >>> c = UnitMapping(scale_deg_per_unit=0.01, range=(0, 35999), continuous=True)
    >>> float(c.device_from_deg(390.42)), float(c.device_from_deg(-1.0)), float(c.shortest_device_delta(35900, 3042))
    (3042.0, 35900.0, 3142.0)
    """

    scale_deg_per_unit: float = 1.0
    offset_deg: float = 0.0
    direction: int = 1
    range: tuple[float, float] | None = None
    standard_errors: dict | None = None
    rms_deg: float | None = None
    continuous: bool = False

    def __post_init__(self):
        for name in ("scale_deg_per_unit", "offset_deg"):
            object.__setattr__(self, name, finite_number(getattr(self, name), name))
        if self.rms_deg is not None:
            object.__setattr__(self, "rms_deg", finite_number(self.rms_deg, "rms_deg"))
            if self.rms_deg < 0:
                raise InputError(f"must be >= 0, got {self.rms_deg!r}", key="rms_deg")
        if self.scale_deg_per_unit <= 0:
            raise InputError(f"must be > 0 (put the sign in 'direction: -1'), got {self.scale_deg_per_unit}",
                             key="scale_deg_per_unit")
        lo, hi = SCALE_LIMITS_DEG_PER_UNIT
        if not lo <= self.scale_deg_per_unit <= hi:
            raise InputError(f"must be between {lo:g} and {hi:g} degrees per device unit, "
                             f"got {self.scale_deg_per_unit!r}", key="scale_deg_per_unit")
        if self.direction not in (1, -1) or isinstance(self.direction, bool):
            raise InputError(f"must be 1 or -1, got {self.direction!r}", key="direction")
        object.__setattr__(self, "direction", int(self.direction))
        if self.range is not None:
            r = np.asarray(self.range, dtype=np.float64) if _numeric_list(self.range) else None
            if r is None or r.shape != (2,) or not np.all(np.isfinite(r)) or not r[0] < r[1]:
                raise InputError(f"must be [min, max] with min < max, got {self.range!r}", key="range")
            object.__setattr__(self, "range", (float(r[0]), float(r[1])))
        self._check_continuous()

    def _check_continuous(self) -> None:
        """``continuous`` is a bool, and with a range that range spans one turn (within 1 %)."""
        if not isinstance(self.continuous, (bool, np.bool_)):
            raise InputError(f"must be true or false, got {self.continuous!r}", key="continuous")
        object.__setattr__(self, "continuous", bool(self.continuous))
        if self.continuous and self.range is not None:
            span, turn = self.range[1] - self.range[0], self.turn_units
            if not 0.99 * turn <= span <= 1.01 * turn:
                raise InputError(f"a continuous axis wraps after one turn (360 deg = {turn:g} device units at "
                                 f"{self.scale_deg_per_unit:g} deg per unit), but range {list(self.range)} spans "
                                 f"{span:g} units ({span * self.scale_deg_per_unit:g} deg): fix range or "
                                 "scale_deg_per_unit, or drop 'continuous'", key="range")

    @property
    def turn_units(self) -> float:
        """Device units in one turn (360 degrees)."""
        return 360.0 / self.scale_deg_per_unit

    def wrap_device(self, x):
        """Device value(s) ``x`` wrapped modulo one turn into ``[range[0], range[0] + one turn)`` for a
        continuous axis (``[0, one turn)`` without a range); unchanged otherwise."""
        x = np.asarray(x, dtype=np.float64)
        if not self.continuous:
            return x
        lo, turn = (self.range[0] if self.range is not None else 0.0), self.turn_units
        w = np.mod(x - lo, turn)
        return lo + np.where(w >= turn, w - turn, w)  # np.mod(-1e-17, turn) rounds to turn

    def shortest_device_delta(self, from_device, to_device):
        """The device change from ``from_device`` to ``to_device``: for a continuous axis the shortest way round
        (in ``[-half a turn, half a turn)``), else the plain difference."""
        d = np.asarray(to_device, dtype=np.float64) - np.asarray(from_device, dtype=np.float64)
        if not self.continuous:
            return d
        turn = self.turn_units
        return np.mod(d + turn / 2.0, turn) - turn / 2.0

    @classmethod
    def from_fit(cls, fit, range=None, continuous: bool = False) -> UnitMapping:  # noqa: A002 - the schema's key
        """The mapping of a :class:`ptzcal.geometry.fit_units.UnitFit` (its scale, direction, offset, standard
        errors and RMS); ``range`` = device (min, max) or None."""
        return cls(scale_deg_per_unit=fit.scale_deg_per_unit, offset_deg=fit.offset_deg, direction=fit.direction,
                   range=range, continuous=continuous, rms_deg=fit.rms_deg,
                   standard_errors={"scale_deg_per_unit": fit.slope_se, "offset_deg": fit.offset_se})

    @property
    def slope_deg_per_unit(self) -> float:
        """Signed degrees per device unit: ``direction * scale_deg_per_unit``."""
        return self.direction * self.scale_deg_per_unit

    def deg_from_device(self, x):
        """Angle(s) in degrees for device value(s) ``x`` (any shape, vectorized)."""
        return self.offset_deg + self.slope_deg_per_unit * np.asarray(x, dtype=np.float64)

    def device_from_deg(self, a):
        """Device value(s) for angle(s) ``a`` in degrees (any shape), wrapped into one turn for a continuous axis
        (:meth:`wrap_device`); see :meth:`in_range` for limits."""
        return self.wrap_device((np.asarray(a, dtype=np.float64) - self.offset_deg) / self.slope_deg_per_unit)

    def deg_se_from_device(self, x):
        """Standard error(s) in degrees of :meth:`deg_from_device` ``x`` from :attr:`standard_errors` (0 without):
        ``sqrt(offset_se^2 + (x scale_se)^2)``, the two taken as independent (the mapping stores no covariance)."""
        se = self.standard_errors or {}
        return np.hypot(float(se.get("offset_deg") or 0.0),
                        np.asarray(x, dtype=np.float64) * float(se.get("scale_deg_per_unit") or 0.0))

    def device_delta_from_deg(self, d):
        """Change of device value for a change of angle ``d`` degrees (no offset)."""
        return np.asarray(d, dtype=np.float64) / self.slope_deg_per_unit

    def deg_delta_from_device(self, dx):
        """Change of angle in degrees for a change of device value ``dx`` (no offset)."""
        return self.slope_deg_per_unit * np.asarray(dx, dtype=np.float64)

    def in_range(self, x):
        """Boolean array: device value(s) within ``range`` (all True when no range is known; for a continuous axis
        ``[range[0], range[0] + one turn)`` too)."""
        x = np.asarray(x, dtype=np.float64)
        if self.range is None:
            return np.ones(x.shape, dtype=bool)
        if self.continuous:  # what wrap_device gives: [lo, lo + one turn), also when the range ends a little short
            return (x >= self.range[0]) & ((x <= self.range[1]) | (x < self.range[0] + self.turn_units))
        return (x >= self.range[0]) & (x <= self.range[1])

    @property
    def range_deg(self) -> tuple[float, float] | None:
        """The device range expressed in degrees, as (min, max): the limits of the angles the head reaches, or None
        when it has none (no range, or a continuous axis, which reaches every angle)."""
        if self.range is None or self.continuous:
            return None
        a = self.deg_from_device(np.asarray(self.range))
        return (float(a.min()), float(a.max()))

    def as_dict(self) -> dict:
        d = {"scale_deg_per_unit": self.scale_deg_per_unit, "offset_deg": self.offset_deg,
             "direction": self.direction}
        if self.range is not None:
            d["range"] = list(self.range)
        if self.standard_errors:
            d["standard_errors"] = dict(self.standard_errors)
        if self.rms_deg is not None:
            d["rms_deg"] = float(self.rms_deg)
        if self.continuous:
            d["continuous"] = True
        return d


def _numeric_list(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray)) and all(
        isinstance(c, (int, float, np.floating, np.integer)) and not isinstance(c, bool) for c in v)


#: the keys of ``selfcal.head_errors`` (what ``ptzcal selfcal`` writes): the two errors, their SEs and a note
HEAD_ERROR_KEYS = ("tilt_axis_error_deg", "tilt_axis_error_deg_se", "base_roll_deg", "base_roll_deg_se", "note")

#: the quantities interpolated over zoom, besides distortion
ZOOM_QUANTITIES = ("fx", "fy", "ox", "oy", "skew")

#: distortion coefficients whose standard errors (``standard_errors.k1``, ``.k2``) aiming propagates: indices 0, 1
DISTORTION_SE_KEYS = ("k1", "k2")


def check_zoom_value(zoom) -> None:
    """InputError (key ``zoom``) unless ``zoom`` is a finite number of at most :data:`MAX_ZOOM` in magnitude."""
    if isinstance(zoom, bool) or not isinstance(zoom, (int, float, np.floating, np.integer)) \
            or not abs(zoom) <= MAX_ZOOM:
        raise InputError(f"zoom must be a finite number of at most {MAX_ZOOM:g} in magnitude, got {zoom!r}",
                         key="zoom")


@dataclass(frozen=True)
class ZoomStep:
    """The intrinsics at one zoom value (pixels). ``distortion`` None means "the model's distortion".

    ``extra`` keeps per-step information that is not interpolated (standard_errors,
    reprojection_rms_px, provenance of this step) so that it survives a read/write round trip.
    """

    zoom: float
    fx: float
    fy: float
    ox: float
    oy: float
    skew: float = 0.0
    distortion_model: str | None = None
    distortion: tuple[float, ...] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("zoom", *ZOOM_QUANTITIES):
            object.__setattr__(self, name, finite_number(getattr(self, name), name))
        check_zoom_value(self.zoom)
        for name in ("fx", "fy"):
            if getattr(self, name) == 0:
                raise InputError("must be non-zero", key=name)
        check_camera_values({q: getattr(self, q) for q in ZOOM_QUANTITIES})
        if self.distortion is not None:
            object.__setattr__(self, "distortion", tuple(float(c) for c in self.distortion))
            check_distortion(self.distortion_model or "none", self.distortion)

    @classmethod
    def from_intrinsics(cls, zoom: float, intr: Intrinsics, extra: dict | None = None) -> ZoomStep:
        """A step holding ``intr`` (its distortion too) at ``zoom``."""
        return cls(zoom=zoom, fx=intr.fx, fy=intr.fy, ox=intr.ox, oy=intr.oy, skew=intr.skew,
                   distortion_model=intr.distortion_model, distortion=tuple(intr.distortion),
                   extra=dict(extra or {}))


def _check_mount(mount, source) -> None:
    """InputError unless ``mount`` is None or a :class:`ptzcal.geometry.world.Mount`."""
    if mount is not None and not isinstance(mount, Mount):
        raise InputError(f"mount must be a Mount, got {type(mount).__name__}", source=source, key="mount")


@dataclass(frozen=True)
class PTZModel:
    """One PTZ camera: image size, reference intrinsics, device units and a zoom table.

    ``intrinsics`` is the camera at its reference (or only) zoom; it may be None when a zoom table
    is given. ``zoom_table`` is sorted by zoom, with distinct zoom values; a step without its own
    distortion uses the model's. ``source`` names the file it came from (for messages).
    """

    camera_name: str = "camera"
    image_width: int | None = None
    image_height: int | None = None
    intrinsics: Intrinsics | None = None
    pan_units: UnitMapping | None = None
    tilt_units: UnitMapping | None = None
    zoom_table: tuple[ZoomStep, ...] = ()
    standard_errors: dict | None = None
    reprojection_rms_px: float | None = None
    provenance: dict | None = None
    extra: dict = field(default_factory=dict)
    source: str | None = None
    #: where the camera is in the world (:class:`ptzcal.geometry.world.Mount`, from ``ptzcal register``), or None
    mount: object | None = None

    def __post_init__(self):
        _check_mount(self.mount, self.source)
        steps = tuple(sorted(self.zoom_table, key=lambda s: s.zoom))
        zooms = [s.zoom for s in steps]
        if len(set(zooms)) != len(zooms):
            dup = next(z for z in zooms if zooms.count(z) > 1)
            raise InputError(f"zoom value {dup:g} appears twice in the zoom table", source=self.source,
                             key="ptz.zoom")
        object.__setattr__(self, "zoom_table", steps)
        if len(steps) > 1:  # interpolation divides by the gaps: steps closer than 1e-9 of the range are one step
            zooms_sorted = [s.zoom for s in steps]
            gaps = np.diff(zooms_sorted)
            span = max(abs(zooms_sorted[0]), abs(zooms_sorted[-1]), 1e-300)
            k = int(np.argmin(gaps))
            if not gaps[k] > 1e-9 * span:
                raise InputError(f"zoom values {zooms_sorted[k]:g} and {zooms_sorted[k + 1]:g} are too close together "
                                 "to interpolate between (merge them into one step)", source=self.source,
                                 key=f"ptz.zoom[{k + 1}].zoom")
        for q in ("fx", "fy"):  # a sign change would interpolate through a focal length of zero
            signs = {bool(getattr(s, q) > 0) for s in steps}
            if len(signs) > 1:
                bad = next(i for i, s in enumerate(steps) if (getattr(s, q) > 0) != (getattr(steps[0], q) > 0))
                raise InputError(f"{q} changes sign along the zoom table ({getattr(steps[0], q):g} px at zoom "
                                 f"{steps[0].zoom:g}, {getattr(steps[bad], q):g} px at zoom {steps[bad].zoom:g}): "
                                 "one camera has one handedness at every zoom", source=self.source,
                                 key=f"ptz.zoom[{bad}].{q}")
        fx_steps = np.diff([s.fx for s in steps])
        if (fx_steps > 0).any() and (fx_steps < 0).any():  # real zoom lenses: fx monotone in zoom
            where = f"{self.source}: " if self.source else ""
            warnings.warn(f"{where}ptz.zoom: fx rises and falls with zoom ({', '.join(f'{s.fx:g}' for s in steps)} "
                          f"px at zoom {', '.join(f'{s.zoom:g}' for s in steps)}); interpolation follows the steps, "
                          "but check their zoom values", PtzcalWarning, stacklevel=3)
        if self.intrinsics is None and not steps:
            raise InputError("a model needs intrinsics or a zoom table", source=self.source, key="intrinsics")
        if self.intrinsics is not None:
            try:
                check_camera_values({q: getattr(self.intrinsics, q) for q in ZOOM_QUANTITIES}, "intrinsics.")
                if self.intrinsics.distortion:
                    check_distortion(self.intrinsics.distortion_model, self.intrinsics.distortion)
            except InputError as exc:
                raise exc.with_source(self.source) if self.source else exc from None
        for name in ("image_width", "image_height"):
            v = getattr(self, name)
            if v is None and self.intrinsics is not None:
                object.__setattr__(self, name, getattr(self.intrinsics, name))
            elif v is not None:
                if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or not np.isfinite(v) \
                        or int(v) != v or not 0 < v <= MAX_IMAGE_SIDE:
                    raise InputError(f"must be a positive integer (at most {MAX_IMAGE_SIDE}), got {v!r}",
                                     source=self.source, key=name)
                object.__setattr__(self, name, int(v))

    @property
    def zoom_range(self) -> tuple[float, float] | None:
        """(min, max) zoom value of the table, or None without a table."""
        if not self.zoom_table:
            return None
        return (self.zoom_table[0].zoom, self.zoom_table[-1].zoom)

    def _distortion_of_table(self) -> tuple[str, np.ndarray]:
        """Each step's distortion (its own, else the model's), padded with zeros to one length.

        Padding is exact: OpenCV's rational model with k4 = k5 = k6 = 0 is plumb_bob, and plumb_bob
        with zero coefficients is no distortion.
        """
        base = tuple(self.intrinsics.distortion) if self.intrinsics is not None else ()
        rows = [s.distortion if s.distortion is not None else base for s in self.zoom_table]
        n = max(len(r) for r in rows)
        dist = np.zeros((len(rows), n))
        for i, r in enumerate(rows):  # one short row per zoom step (a handful), not per point
            dist[i, :len(r)] = r
        return distortion_model_for(n), dist

    def evaluate(self, zoom, extrapolate: bool = False) -> dict:
        """Interpolated zoom-table quantities at zoom value(s) ``zoom`` (vectorized).

        Returns a dict of arrays shaped like ``zoom``: fx, fy, ox, oy, skew, and ``distortion``
        (..., n_coefficients). PCHIP per quantity; a 1-step table is constant. Raises InputError for
        a zoom outside the table unless ``extrapolate``.
        """
        if not self.zoom_table:
            raise InputError("a zoom value was given but this model has no zoom table (ptz.zoom)",
                             source=self.source, key="ptz.zoom")
        z = np.asarray(zoom, dtype=np.float64)
        if not np.all(np.isfinite(z)):
            raise InputError(f"zoom must be finite, got {zoom!r}", source=self.source)
        lo, hi = self.zoom_range
        tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        outside = (z < lo - tol) | (z > hi + tol)
        if outside.any() and not extrapolate:
            bad = float(z[outside].flat[0])
            raise InputError(f"zoom {bad:g} is outside the zoom table {lo:g}..{hi:g} "
                             "(use --extrapolate / extrapolate=True to allow it)", source=self.source, key="ptz.zoom")
        zt = np.array([s.zoom for s in self.zoom_table])
        table = np.array([[getattr(s, q) for q in ZOOM_QUANTITIES] for s in self.zoom_table])
        model, dist = self._distortion_of_table()
        values = np.concatenate([table, dist], axis=1)  # (steps, 5 + n_dist)
        if len(zt) == 1:
            out = np.broadcast_to(values[0], z.shape + values.shape[1:]).copy()
        else:
            try:
                with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # checked just below
                    out = PchipInterpolator(zt, values, axis=0, extrapolate=True)(np.clip(z, lo, hi)
                                                                                   if not extrapolate else z)
            except ValueError:  # scipy refuses non-finite slopes
                out = np.full(z.shape + values.shape[1:], np.nan)
            if not np.all(np.isfinite(out)):
                raise InputError(f"the zoom table cannot be interpolated at zoom {float(z.flat[0]):g}: its steps are "
                                 "too close together or its values too large for a finite result",
                                 source=self.source, key="ptz.zoom")
            if outside.any():
                self._check_extrapolated_focal(z, out)
        res = {q: out[..., i] for i, q in enumerate(ZOOM_QUANTITIES)}
        res["distortion"] = out[..., len(ZOOM_QUANTITIES):]
        res["distortion_model"] = model
        return res

    def _check_extrapolated_focal(self, z: np.ndarray, out: np.ndarray) -> None:
        """Refuse an extrapolated focal length that crossed zero or left the table's focal range by more than a
        factor of :data:`EXTRAPOLATION_FOCAL_FACTOR` (the end cubic, continued, says nothing about the lens there)."""
        for i, q in enumerate(("fx", "fy")):
            table = np.array([getattr(s, q) for s in self.zoom_table])
            sign = 1.0 if table[0] > 0 else -1.0
            lo, hi = np.abs(table).min() / EXTRAPOLATION_FOCAL_FACTOR, np.abs(table).max() * EXTRAPOLATION_FOCAL_FACTOR
            signed = out[..., i] * sign
            bad = ~((signed >= lo) & (signed <= hi))
            if bad.any():
                k = np.argwhere(bad)[0]
                v, zk = float(out[..., i][tuple(k)]), float(z[tuple(k)] if z.ndim else z)
                how = "through zero" if signed[tuple(k)] <= 0 else "far beyond the table's range"
                raise InputError(f"extrapolated to zoom {zk:g}, {q} is {v:g} px: {how} ({q} "
                                 f"{np.abs(table).min():g}..{np.abs(table).max():g} px over zoom "
                                 f"{self.zoom_table[0].zoom:g}..{self.zoom_table[-1].zoom:g}; extrapolation is "
                                 f"refused beyond a factor of {EXTRAPOLATION_FOCAL_FACTOR:g}): measure a zoom step "
                                 "there", source=self.source, key="ptz.zoom")

    def intrinsics_at(self, zoom=None, extrapolate: bool = False) -> Intrinsics:
        """The pinhole intrinsics at ``zoom`` (None: the reference intrinsics).

        With ``zoom=None`` and no reference intrinsics, a 1-step table gives its step; a longer
        table needs a zoom value (InputError).
        """
        if zoom is None:
            if self.intrinsics is not None:
                return self.intrinsics
            if len(self.zoom_table) == 1:
                zoom = self.zoom_table[0].zoom
            else:
                lo, hi = self.zoom_range
                raise InputError(f"this model has a zoom table ({lo:g}..{hi:g}) and no reference intrinsics: "
                                 "give a zoom value (--zoom)", source=self.source, key="ptz.zoom")
        if np.ndim(zoom) != 0:
            raise InputError(f"zoom must be one number, got shape {np.shape(zoom)}", source=self.source)
        v = self.evaluate(float(zoom), extrapolate=extrapolate)
        coeffs = tuple(float(c) for c in v["distortion"])
        model = v["distortion_model"] if coeffs else "none"
        try:
            return Intrinsics(fx=float(v["fx"]), fy=float(v["fy"]), ox=float(v["ox"]), oy=float(v["oy"]),
                              skew=float(v["skew"]), image_width=self.image_width, image_height=self.image_height,
                              distortion_model=model, distortion=coeffs)
        except InputError as exc:  # e.g. extrapolated focal length through zero
            raise InputError(f"at zoom {float(zoom):g}: {exc.reason}", source=self.source) from None

    def with_zoom_step(self, step: ZoomStep, replace_existing: bool = False) -> PTZModel:
        """A copy with ``step`` added (or replacing the step at the same zoom if ``replace_existing``); an InputError
        with key ``zoom`` blames the step's zoom value."""
        others = [s for s in self.zoom_table if s.zoom != step.zoom]
        if len(others) != len(self.zoom_table) and not replace_existing:
            raise InputError(f"the model already has a zoom step at {step.zoom:g} (use --replace)",
                             source=self.source, key="ptz.zoom")
        zooms = sorted(s.zoom for s in others)
        span = max([abs(step.zoom)] + [abs(z) for z in zooms])
        if len(zooms) > 1 and not np.diff(zooms).min() > 1e-9 * span:  # the old steps were fine without it
            raise InputError(f"zoom {step.zoom:g} is so far from the table's zoom values {zooms[0]:g}..{zooms[-1]:g} "
                             "that their steps are too close together, relative to it, to interpolate between",
                             key="zoom")
        return replace(self, zoom_table=tuple(others) + (step,))

    def with_units(self, axis: str, mapping: UnitMapping) -> PTZModel:
        """A copy with the pan or tilt unit mapping replaced (``axis`` 'pan' or 'tilt')."""
        if axis not in ("pan", "tilt"):
            raise InputError(f"axis must be 'pan' or 'tilt', got {axis!r}")
        return replace(self, **{f"{axis}_units": mapping})

    def replace(self, **kw) -> PTZModel:
        return replace(self, **kw)

    def head_at(self, zoom=None, extrapolate: bool = False) -> Head:
        """The head at ``zoom`` as the aiming commands use it: :meth:`intrinsics_at`, the unit mappings and
        :meth:`standard_errors_at`.

        A selfcal model's fitted head errors (``selfcal.head_errors``: tilt-axis error and base roll) go into
        ``Head.head_errors``, which ``center`` and ``predict`` apply, and their standard errors into
        ``Head.head_error_se``, which they propagate into the pose's and the pixel's.
        """
        return Head(intrinsics=self.intrinsics_at(zoom, extrapolate=extrapolate), pan_units=self.pan_units,
                    tilt_units=self.tilt_units, source=self.source,
                    standard_errors=self.standard_errors_at(zoom, extrapolate=extrapolate),
                    head_errors=self.head_errors_rad(), head_error_se=self.head_error_se_rad())

    def _head_error_block(self) -> dict:
        """``selfcal.head_errors`` ({} when absent); InputError naming the file and the key for a block that is not
        a mapping or a key it does not hold (:data:`HEAD_ERROR_KEYS`): a misspelled error is never read as 0."""
        block = self.extra.get("selfcal")
        if block is None:
            return {}
        if not isinstance(block, dict):
            raise InputError(f"must be a mapping, got {type(block).__name__}", source=self.source, key="selfcal")
        found = block.get("head_errors")
        if found is None:
            return {}
        if not isinstance(found, dict):
            raise InputError(f"must be a mapping of {', '.join(HEAD_ERROR_KEYS[:4])}, got {type(found).__name__}",
                             source=self.source, key="selfcal.head_errors")
        unknown = [k for k in found if k not in HEAD_ERROR_KEYS]
        if unknown:
            raise InputError(f"unknown key {unknown[0]!r} (selfcal.head_errors holds {', '.join(HEAD_ERROR_KEYS)})",
                             source=self.source, key=f"selfcal.head_errors.{unknown[0]}")
        return found

    def head_errors_rad(self) -> tuple[float, float]:
        """(tilt-axis error, base roll) in radians from ``selfcal.head_errors``, (0, 0) when the file has none.
        InputError naming the key for a value that is not a finite number of degrees below
        :data:`~ptzcal.geometry.limits.MAX_HEAD_ERROR_DEG` (10) in size."""
        limit = MAX_HEAD_ERROR_DEG
        return self._head_error_values(("tilt_axis_error_deg", "base_roll_deg"), f"a number of degrees below "
                                       f"{limit:g} in size", lambda v: abs(v) < limit)

    def head_error_se_rad(self) -> tuple[float, float]:
        """Standard errors (radians) of the head errors from ``selfcal.head_errors`` (``tilt_axis_error_deg_se``,
        ``base_roll_deg_se``), 0 where the file has none. InputError naming the key for a value that is not a
        finite number of degrees in [0, :data:`~ptzcal.geometry.limits.MAX_HEAD_ERROR_DEG`)."""
        limit = MAX_HEAD_ERROR_DEG
        return self._head_error_values(("tilt_axis_error_deg_se", "base_roll_deg_se"), f"a number of degrees in "
                                       f"[0, {limit:g})", lambda v: 0.0 <= v < limit)

    def _head_error_values(self, keys, wanted: str, ok) -> tuple[float, float]:
        found, out = self._head_error_block(), []
        for key in keys:
            name = f"selfcal.head_errors.{key}"
            try:
                value = finite_number(found.get(key, 0.0), name)
            except InputError as exc:
                raise exc.with_source(self.source) from None
            if not ok(value):
                raise InputError(f"must be {wanted}, got {value!r}", source=self.source, key=name)
            out.append(float(np.radians(value)))
        return out[0], out[1]

    def mount_head_errors_differ(self) -> bool:
        """The mount carries non-zero head errors (set in Python, ``Mount.head_errors``) other than the model's
        ``selfcal.head_errors`` (:meth:`head_errors_rad`): the one test of that contradiction."""
        if self.mount is None or is_ideal_head(self.mount.head_errors):
            return False
        return not np.allclose(self.mount.head_errors, self.head_errors_rad(), rtol=0, atol=1e-15)

    def head_errors_significant(self) -> list[str]:
        """The head errors of ``selfcal.head_errors`` beyond 3 standard errors (and 0.001 deg), named with their
        values, e.g. ``['tilt-axis error 0.297 deg (+-0.012)']``; empty when none is."""
        values, ses = np.degrees(self.head_errors_rad()), np.degrees(self.head_error_se_rad())
        return [f"{label} {v:.3g} deg (+-{se:.2g})" for v, se, label in
                zip(values, ses, ("tilt-axis error", "base roll"), strict=True) if abs(v) > max(3 * se, 1e-3)]

    def warn_ideal_head(self, what: str, give: str) -> None:
        """Warn when ``selfcal.head_errors`` holds a tilt-axis error or a base roll beyond 3 standard errors (and
        above 0.001 deg) that ``what`` cannot apply because it does not know the head's readings (``give``: the
        option that would tell it). It then reads the camera's rotations as an ideal head's B = Ry(pan) Rx(tilt),
        so an angle ``what`` gives after a pan by ψ from a first view at tilt τ is off the head's by about
        (tilt-axis error + base roll x cos τ) x sin ψ in tilt. center, predict and the world commands apply the
        errors, and pan and track do when given the readings."""
        seen = self.head_errors_significant()
        if seen:
            warnings.warn(f"{self.source or 'the model'}: selfcal.head_errors: {' and '.join(seen)} not applied: "
                          f"{what} does not know the head's readings, so it reads rotations as an ideal head's (after "
                          "a pan by p its tilt is off by about (tilt-axis error + base roll x cos(tilt)) x sin(p)); "
                          f"give {give} to apply them", PtzcalWarning, stacklevel=3)

    def head_errors_to_apply(self, readings_known: bool, what: str, give: str):
        """``(head errors, their standard errors)`` radians (:meth:`head_errors_rad`, :meth:`head_error_se_rad`) for
        a command ``what`` that applies them when it knows the head's readings, or None: for the ideal head, and
        without the readings, with :meth:`warn_ideal_head` (``give``: the option that gives them)."""
        errors = self.head_errors_rad()
        if is_ideal_head(errors):
            return None
        if not readings_known:
            self.warn_ideal_head(what, give)
            return None
        return errors, self.head_error_se_rad()

    def standard_errors_at(self, zoom=None, extrapolate: bool = False) -> dict | None:
        """Standard errors of fx, fy, ox, oy, skew (px) and of the distortion's k1, k2 (:data:`DISTORTION_SE_KEYS`)
        of :meth:`intrinsics_at` ``zoom``, or None when the file has none.

        The reference intrinsics (``zoom=None``): the model's ``standard_errors``. At a zoom: the steps'
        ``standard_errors`` carried through the table's interpolation to first order (central differences of
        :meth:`evaluate` in each step's value; the steps' errors taken as independent); a quantity is left out
        unless every step gives its error (and, for k1, k2, has that coefficient).
        """
        if zoom is None and (self.intrinsics is not None or len(self.zoom_table) != 1):
            errors = {q: self.standard_errors[q] for q in ZOOM_QUANTITIES + DISTORTION_SE_KEYS
                      if self.standard_errors and self.standard_errors.get(q) is not None}
            return errors or None
        if zoom is None:
            zoom = self.zoom_table[0].zoom
        step_errors = [s.extra.get("standard_errors") or {} for s in self.zoom_table]
        out = {}
        for q in ZOOM_QUANTITIES + DISTORTION_SE_KEYS:
            sigma = [e.get(q) for e in step_errors]
            if any(v is None for v in sigma) or (q in DISTORTION_SE_KEYS and not self._has_coefficient(q)):
                continue
            var = 0.0
            for k, sd in enumerate(sigma):  # a few steps, not data
                if sd > 0:
                    h = 1e-3 * sd
                    ends = [self._moved_step_value(k, q, d, zoom, extrapolate) for d in (h, -h)]
                    var += float((ends[0] - ends[1]) / (2 * h) * sd) ** 2
            out[q] = var ** 0.5
        return out or None

    def _has_coefficient(self, q: str) -> bool:
        """Every zoom step has its own distortion with the coefficient ``q`` (k1, k2)."""
        i = DISTORTION_SE_KEYS.index(q)
        return all(s.distortion is not None and len(s.distortion) > i for s in self.zoom_table)

    def _moved_step_value(self, k: int, q: str, step: float, zoom, extrapolate: bool) -> float:
        """Quantity ``q`` at ``zoom`` of the table whose step ``k`` has ``q`` moved by ``step``."""
        s = self.zoom_table[k]
        if q in DISTORTION_SE_KEYS:
            i = DISTORTION_SE_KEYS.index(q)
            coeffs = list(s.distortion)
            coeffs[i] += step
            moved = replace(s, distortion=tuple(coeffs))
        else:
            moved = replace(s, **{q: getattr(s, q) + step})
        values = self.replace(zoom_table=self.zoom_table[:k] + (moved,) + self.zoom_table[k + 1:]).evaluate(
            zoom, extrapolate=extrapolate)
        return values["distortion"][..., DISTORTION_SE_KEYS.index(q)] if q in DISTORTION_SE_KEYS else values[q]


def model_from_intrinsics(intr: Intrinsics, camera_name: str = "camera", **kw) -> PTZModel:
    """A model holding only ``intr`` (no zoom table, no device units)."""
    return PTZModel(camera_name=camera_name, image_width=intr.image_width, image_height=intr.image_height,
                    intrinsics=intr, **kw)


@dataclass(frozen=True)
class Head:
    """A PTZ head at one zoom (:meth:`PTZModel.head_at`): the camera's intrinsics there, the pan and tilt unit
    mappings (None when the file has none), the file it came from (``source``, for messages) and the standard
    errors of the intrinsics there (``standard_errors``: fx, fy, ox, oy, skew in px, or None), the head's own
    errors (``head_errors``: tilt-axis error δ and base roll ρ, radians; :mod:`ptzcal.geometry.head`) and their
    standard errors (``head_error_se``, radians; 0 when unknown).

    >>> from ptzcal.geometry.camera import Intrinsics
    >>> h = Head(Intrinsics(fx=800, fy=800, ox=320, oy=240), pan_units=UnitMapping(0.01, range=(-17000, 17000)),
    ...          tilt_units=UnitMapping(0.01, range=(-9000, 9000)))
    >>> h.deg_from_device(1000, -500), h.range_deg("pan")
    ((10.0, -5.0), (-170.0, 170.0))
    """

    intrinsics: Intrinsics
    pan_units: UnitMapping | None = None
    tilt_units: UnitMapping | None = None
    source: str | None = None
    standard_errors: dict | None = None
    head_errors: tuple[float, float] = (0.0, 0.0)
    head_error_se: tuple[float, float] = (0.0, 0.0)

    @property
    def has_standard_errors(self) -> bool:
        """The head carries standard errors to propagate (of the intrinsics or of its own errors)."""
        return bool(self.standard_errors) or any(self.head_error_se)

    @property
    def pan_continuous(self) -> bool:
        """The pan axis turns without end (``ptz.pan.continuous: true``): no travel limits, device values wrap."""
        return self.pan_units is not None and self.pan_units.continuous

    @property
    def has_device_units(self) -> bool:
        """Both axes have a unit mapping (ptz.pan and ptz.tilt)."""
        return self.pan_units is not None and self.tilt_units is not None

    def units(self, axis: str) -> UnitMapping | None:
        """The unit mapping of ``axis`` ('pan' or 'tilt')."""
        if axis not in ("pan", "tilt"):
            raise InputError(f"axis must be 'pan' or 'tilt', got {axis!r}")
        return self.pan_units if axis == "pan" else self.tilt_units

    def deg_from_device(self, pan, tilt, names=("pan", "tilt")) -> tuple[float, float]:
        """A pose in device units, in degrees. A value outside an axis's device range (a command the head would
        refuse) or an axis without a mapping is an InputError naming the argument (``names``) and the key."""
        if not self.has_device_units:
            raise InputError("device units need the pan and tilt unit mappings (ptz.pan, ptz.tilt) of a PTZ model "
                             "file", source=self.source, key="ptz.pan" if self.pan_units is None else "ptz.tilt")
        out = []
        for axis, value, name in (("pan", pan, names[0]), ("tilt", tilt, names[1])):
            units = self.units(axis)
            if not units.in_range(value):
                lo, hi = units.range
                raise InputError(f"{name}: device {axis} {value:g} is outside the head's device range {lo:g}..{hi:g}",
                                 source=self.source, key=f"ptz.{axis}.range")
            out.append(float(units.deg_from_device(value)))
        return out[0], out[1]

    def range_deg(self, axis: str) -> tuple[float, float] | None:
        """The head's range on ``axis`` in degrees from the model file's device range, or None."""
        units = self.units(axis)
        return None if units is None else units.range_deg
