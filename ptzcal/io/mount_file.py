"""The ``mount`` block of a camera or model file (docs/world.md): read, validate, write.

::

    mount:
      position: [x, y, z]                 # camera centre, world metres (east, north, up for geographic data)
      orientation: {heading_deg: .., elevation_deg: .., roll_deg: ..}   # how the camera looks at pan 0, tilt 0
      world_from_base: [[..], [..], [..]] # written for other tools; when read it must agree with orientation
      origin: {latitude_deg: .., longitude_deg: .., height_m: ..}      # optional: the world is ENU there
      standard_errors: {x_m, y_m, z_m, heading_deg, elevation_deg, roll_deg}
      covariance: 6x6                     # of (x, y, z) m and the base's small rotation (rx, ry, rz) deg
      rms_px: ..                          # the registration's reprojection RMS
      observations: .., inliers: ..       # how many the registration used (informative)

Every key is validated (InputError naming ``mount.<key>`` and the file); unknown keys are refused, never
dropped. Conventions: docs/conventions.md, "The mount".
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.world import Mount, mount_angles, mount_rotation

_KEYS = ("position", "orientation", "world_from_base", "origin", "standard_errors", "covariance", "rms_px",
         "observations", "inliers", "provenance", "head_error_jacobian")

#: rows of ``head_error_jacobian`` in the file per radian inside: x, y, z in m per deg, rx, ry, rz in deg per deg
_HEAD_JACOBIAN_ROWS = np.array([np.radians(1.0)] * 3 + [1.0] * 3)
_ORIENTATION = ("heading_deg", "elevation_deg", "roll_deg")
_ORIGIN = ("latitude_deg", "longitude_deg", "height_m")
_SE = ("x_m", "y_m", "z_m", "heading_deg", "elevation_deg", "roll_deg")

#: positions beyond this many metres from the world origin are a broken file (the Earth is 1.3e7 m across)
MAX_POSITION_M = 1e8

#: world_from_base and orientation may differ by this much (max entry) when both are given
MATRIX_TOL = 1e-6


def _err(reason: str, key: str, source: str | None) -> InputError:
    return InputError(reason, source=source, key=f"mount.{key}" if key else "mount")


def _num(v, key: str, source, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise _err(f"must be a finite number, got {v!r:.40}", key, source)
    if nonneg and v < 0:
        raise _err(f"must be >= 0, got {v!r}", key, source)
    return float(v)


def _nums(v, n: int, key: str, source) -> np.ndarray:
    if isinstance(v, np.ndarray):
        v = v.ravel().tolist()
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise _err(f"must be a list of {n} numbers, got {v!r:.60}", key, source)
    return np.array([_num(x, f"{key}[{i}]", source) for i, x in enumerate(v)])


def _block(v, names, key: str, source, required=True) -> dict:
    if not isinstance(v, dict):
        raise _err(f"must be a mapping with {', '.join(names)}, got {type(v).__name__}", key, source)
    unknown = [k for k in v if k not in names]
    if unknown:
        raise _err(f"unknown key {unknown[0]!r} (expected {', '.join(names)})", key, source)
    missing = [k for k in names if k not in v]
    if required and missing:
        raise _err(f"missing {', '.join(missing)}", key, source)
    return {k: _num(v[k], f"{key}.{k}", source) for k in names if k in v and v[k] is not None}


def _rotation(d: dict, source) -> np.ndarray:
    """world_from_base from orientation and/or the matrix; both given must agree."""
    R_or = R_mat = None
    if d.get("orientation") is not None:
        o = _block(d["orientation"], _ORIENTATION, "orientation", source)
        R_or = mount_rotation(*np.radians([o[k] for k in _ORIENTATION]))
    if d.get("world_from_base") is not None:
        v = d["world_from_base"]
        if not (isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) and len(r) == 3 for r in v)):
            raise _err(f"must be a 3x3 list of lists, got {v!r:.60}", "world_from_base", source)
        R_mat = np.array([[_num(x, f"world_from_base[{i}][{j}]", source) for j, x in enumerate(r)]
                          for i, r in enumerate(v)])
        if not (np.abs(R_mat.T @ R_mat - np.eye(3)).max() < MATRIX_TOL and np.linalg.det(R_mat) > 0):
            raise _err("must be a proper rotation (orthonormal rows, determinant +1)", "world_from_base", source)
    if R_or is None and R_mat is None:
        raise _err("missing orientation (heading_deg, elevation_deg, roll_deg) or world_from_base", "", source)
    if R_or is not None and R_mat is not None and np.abs(R_or - R_mat).max() > MATRIX_TOL:
        raise _err(f"mount.orientation and mount.world_from_base disagree (by {np.abs(R_or - R_mat).max():.3g} in "
                   "an entry): give one, or make them the same rotation", "world_from_base", source)
    return R_or if R_or is not None else R_mat


def _covariance(v, source) -> np.ndarray | None:
    if v is None:
        return None
    rows = v if isinstance(v, list) else None
    if rows is None or len(rows) != 6 or not all(isinstance(r, list) and len(r) == 6 for r in rows):
        raise _err("must be a 6x6 list of lists (x, y, z in m; rx, ry, rz in deg)", "covariance", source)
    C = np.array([[_num(x, f"covariance[{i}][{j}]", source) for j, x in enumerate(r)] for i, r in enumerate(rows)])
    scale = np.array([1, 1, 1, *(np.radians([1.0, 1.0, 1.0]))])
    C = C * np.outer(scale, scale)  # deg -> rad
    if not np.allclose(C, C.T, rtol=1e-9, atol=0) or np.linalg.eigvalsh(0.5 * (C + C.T)).min() < \
            -1e-9 * max(np.abs(C).max(), 1e-300):
        raise _err("must be symmetric positive semi-definite", "covariance", source)
    return C


def _head_error_jacobian(v, source) -> np.ndarray | None:
    """``mount.head_error_jacobian``: 6 rows (x, y, z in m; rx, ry, rz in deg) of 2 (per deg of the tilt-axis error
    and of the base roll): how the registration moves with the head's errors (docs/world.md)."""
    if v is None:
        return None
    if not isinstance(v, list) or len(v) != 6 or not all(isinstance(r, list) and len(r) == 2 for r in v):
        raise _err("must be a 6x2 list of lists (x, y, z in m; rx, ry, rz in deg; per deg of the tilt-axis error "
                   "and of the base roll)", "head_error_jacobian", source)
    J = np.array([[_num(x, f"head_error_jacobian[{i}][{j}]", source) for j, x in enumerate(r)]
                  for i, r in enumerate(v)])
    return J / _HEAD_JACOBIAN_ROWS[:, None]


def mount_from_mapping(value, source: str | None) -> Mount | None:
    """A :class:`Mount` from a file's ``mount`` value (None when absent); InputError naming the key when malformed."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise _err(f"must be a mapping (position, orientation, ...), got {type(value).__name__}", "", source)
    unknown = [k for k in value if k not in _KEYS]
    if unknown:
        raise _err(f"unknown key {unknown[0]!r} (a mount holds {', '.join(_KEYS)})", "", source)
    if value.get("position") is None:
        raise _err("missing position [x, y, z] (metres)", "position", source)
    pos = _nums(value["position"], 3, "position", source)
    if np.abs(pos).max() > MAX_POSITION_M:
        raise _err(f"must be within {MAX_POSITION_M:g} m of the world origin, got {pos.tolist()}", "position", source)
    R = _rotation(value, source)
    origin = None
    if value.get("origin") is not None:
        o = _block(value["origin"], _ORIGIN, "origin", source)
        if not (-90 <= o["latitude_deg"] <= 90 and -540 <= o["longitude_deg"] <= 540):
            raise _err(f"latitude must be within [-90, 90] and longitude within [-540, 540] degrees, got "
                       f"{o['latitude_deg']:g}, {o['longitude_deg']:g}", "origin", source)
        origin = tuple(o[k] for k in _ORIGIN)
    if value.get("standard_errors") is not None:
        se = _block(value["standard_errors"], _SE, "standard_errors", source, required=False)
        bad = [k for k, x in se.items() if x < 0]
        if bad:
            raise _err(f"must be >= 0, got {se[bad[0]]!r}", f"standard_errors.{bad[0]}", source)
    rms = None if value.get("rms_px") is None else _num(value["rms_px"], "rms_px", source, nonneg=True)
    for k in ("observations", "inliers"):
        v = value.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise _err(f"must be a count (an integer >= 0), got {v!r:.40}", k, source)
    extra = {k: value[k] for k in ("observations", "inliers", "provenance") if value.get(k) is not None}
    return Mount(position=pos, world_from_base=R, covariance=_covariance(value.get("covariance"), source),
                 rms_px=rms, origin=origin, extra=extra,
                 head_error_jacobian=_head_error_jacobian(value.get("head_error_jacobian"), source))


def mount_standard_errors(mount: Mount) -> dict | None:
    """Standard errors of x, y, z (m) and heading, elevation, roll (deg) from the mount's covariance, or None.

    The angles' errors come from the covariance of the small rotation through the derivative of
    (heading, elevation, roll) (central differences, 1e-6 rad).
    """
    if mount.covariance is None:
        return None
    J = np.zeros((6, 6))
    J[:3, :3] = np.eye(3)
    h = 1e-6
    for k in range(3):  # three derivatives, each of one small rotation
        p = np.zeros(6)
        p[3 + k] = h
        a_plus = np.array(mount_angles(mount.perturbed(p).world_from_base))
        a_minus = np.array(mount_angles(mount.perturbed(-p).world_from_base))
        J[3:, 3 + k] = np.angle(np.exp(1j * (a_plus - a_minus))) / (2 * h)
    C = J @ mount.covariance @ J.T
    se = np.sqrt(np.clip(np.diag(C), 0, None))
    se[3:] = np.degrees(se[3:])
    return dict(zip(_SE, se.tolist(), strict=True))


def mapping_from_mount(mount: Mount) -> dict:
    """The ``mount`` block (builtin types) of a :class:`Mount`."""
    h, e, r = np.degrees(mount.angles)
    out: dict = {"position": mount.position.tolist(),
                 "orientation": {"heading_deg": float(h), "elevation_deg": float(e), "roll_deg": float(r)},
                 "world_from_base": mount.world_from_base.tolist()}
    if mount.origin is not None:
        out["origin"] = dict(zip(_ORIGIN, map(float, mount.origin), strict=True))
    se = mount_standard_errors(mount)
    if se is not None:
        out["standard_errors"] = se
        scale = np.array([1, 1, 1, *np.degrees([1.0, 1.0, 1.0])])
        out["covariance"] = (mount.covariance * np.outer(scale, scale)).tolist()
    if mount.rms_px is not None:
        out["rms_px"] = float(mount.rms_px)
    if mount.head_error_jacobian is not None:
        out["head_error_jacobian"] = (mount.head_error_jacobian * _HEAD_JACOBIAN_ROWS[:, None]).tolist()
    out.update(mount.extra)
    return out
