"""The pinhole intrinsics shared by every command.

``K = [[fx, skew, ox], [0, fy, oy], [0, 0, 1]]`` in pixels (OpenCV). Distortion follows OpenCV's
coefficient order ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])`` under the model name ``plumb_bob`` /
``rational_polynomial`` (ROS names), or none.

Example
-------
>>> cam = Intrinsics(fx=1000, fy=1000, ox=640, oy=480)
>>> float(cam.K[0, 2])
640.0
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from .validate import as_finite, as_image_size, as_matrix, as_positive, finite_number

#: THE distortion-model table (one home): model name (ROS names) -> allowed OpenCV coefficient counts, in OpenCV's
#: order k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]
DISTORTION_MODELS = {"none": (0,), "plumb_bob": (4, 5), "rational_polynomial": (8, 12, 14)}
#: every coefficient count OpenCV's distortion model accepts
DISTORTION_COUNTS = tuple(sorted({n for counts in DISTORTION_MODELS.values() for n in counts}))
#: |each distortion coefficient| beyond this is a broken file (it overflows downstream)
MAX_DISTORTION = 1e6


def distortion_model_for(n: int) -> str:
    """The distortion model name for ``n`` OpenCV coefficients: none (0), plumb_bob (4, 5), else rational_polynomial.

    >>> distortion_model_for(5), distortion_model_for(8)
    ('plumb_bob', 'rational_polynomial')
    """
    return next((name for name, counts in DISTORTION_MODELS.items() if n in counts),
                "plumb_bob" if n <= 5 else "rational_polynomial")


def check_distortion(model, coeffs) -> None:
    """InputError (key ``distortion.model`` or ``distortion.coefficients``) unless ``model`` is a name of
    :data:`DISTORTION_MODELS`, ``coeffs`` one of its counts, each finite and at most :data:`MAX_DISTORTION`."""
    if not isinstance(model, str) or model not in DISTORTION_MODELS:
        raise InputError(f"unknown distortion model {model!r} (expected one of {', '.join(DISTORTION_MODELS)})",
                         key="distortion.model")
    if len(coeffs) not in DISTORTION_MODELS[model]:
        want = " or ".join(str(n) for n in DISTORTION_MODELS[model])
        raise InputError(f"distortion model {model} needs {want} coefficients, got {len(coeffs)}",
                         key="distortion.coefficients")
    c = np.asarray(coeffs, dtype=np.float64)
    if not (np.all(np.isfinite(c)) and np.all(np.abs(c) <= MAX_DISTORTION)):
        raise InputError(f"distortion coefficients must be finite and at most {MAX_DISTORTION:g} in magnitude, "
                         f"got {[float(v) for v in c]}", key="distortion.coefficients")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, with optional image size and distortion.

    Validated on construction: finite values, fx and fy non-zero (negative fy is a mirrored
    image axis, as :func:`ptzcal.geometry.decompose.decompose` reports it), a distortion of 0, 4, 5, 8, 12 or 14
    finite OpenCV coefficients, image sizes positive integers.
    """

    fx: float
    fy: float
    ox: float
    oy: float
    skew: float = 0.0
    image_width: int | None = None
    image_height: int | None = None
    distortion_model: str = "none"
    distortion: tuple[float, ...] = field(default_factory=tuple)

    def __post_init__(self):
        for name in ("fx", "fy", "ox", "oy", "skew"):  # the one check of these values (file readers add file and key)
            v = getattr(self, name)
            if isinstance(v, np.ndarray) and v.ndim == 0:  # a 0-d array is its number
                v = v[()]
            object.__setattr__(self, name, finite_number(v, name))
        if self.fx == 0 or self.fy == 0:
            raise InputError(f"focal lengths must be non-zero, got fx={self.fx}, fy={self.fy}",
                             key="fx" if self.fx == 0 else "fy")
        if not isinstance(self.distortion_model, str):
            raise InputError(f"distortion model must be a name, got {self.distortion_model!r}")
        coeffs = as_finite(() if self.distortion is None else self.distortion, "distortion coefficients")
        if coeffs.ndim != 1 or coeffs.size not in DISTORTION_COUNTS:
            raise InputError(f"distortion must be {', '.join(map(str, DISTORTION_COUNTS))} coefficients (OpenCV order "
                             f"k1, k2, p1, p2[, k3[, k4, k5, k6...]]), got {coeffs.size}")
        if coeffs.size == 0 and self.distortion_model in DISTORTION_MODELS:  # no coefficients: no distortion
            object.__setattr__(self, "distortion_model", "none")
        check_distortion(self.distortion_model, coeffs)
        object.__setattr__(self, "distortion", tuple(float(c) for c in coeffs))
        for name in ("image_width", "image_height"):
            v = getattr(self, name)
            if v is not None:
                try:
                    ok = not isinstance(v, (bool, np.bool_, str, bytes)) and int(v) == v and int(v) > 0
                except (TypeError, ValueError, OverflowError):
                    ok = False
                if not ok:
                    raise InputError(f"{name} must be a positive integer, got {v!r}")
                object.__setattr__(self, name, int(v))

    @classmethod
    def from_K(cls, K, **kw) -> Intrinsics:
        """Build from a 3x3 camera matrix (normalized so K[2, 2] = 1)."""
        K = as_matrix(K, (3, 3), "camera matrix K")
        if K[2, 2] == 0:
            raise InputError("camera matrix K must be finite with K[2, 2] != 0")
        with np.errstate(over="ignore"):  # a tiny K[2, 2]: the entries overflow and are refused as non-finite
            K = K / K[2, 2]
        return cls(fx=K[0, 0], fy=K[1, 1], ox=K[0, 2], oy=K[1, 2], skew=K[0, 1], **kw)

    @classmethod
    def from_focal(cls, focal_px: float, image_width: int, image_height: int) -> Intrinsics:
        """Square pixels, principal point at the image centre ``((w - 1) / 2, (h - 1) / 2)``; the focal length
        must be positive."""
        focal_px = as_positive(focal_px, "focal length", "pixels")
        image_width, image_height = as_image_size((image_width, image_height))
        return cls(fx=focal_px, fy=focal_px, ox=(image_width - 1) / 2.0, oy=(image_height - 1) / 2.0,
                   image_width=image_width, image_height=image_height)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, self.skew, self.ox], [0.0, self.fy, self.oy], [0.0, 0.0, 1.0]])

    @property
    def K_inv(self) -> np.ndarray:
        return np.linalg.inv(self.K)

    @property
    def image_size(self) -> tuple[int, int] | None:
        """(width, height) when known."""
        if self.image_width is None or self.image_height is None:
            return None
        return (self.image_width, self.image_height)

    def replace(self, **kw) -> Intrinsics:
        return replace(self, **kw)

    def as_dict(self) -> dict:
        """The ``intrinsics`` mapping as written to YAML: fx, fy, ox, oy, skew."""
        return {"fx": self.fx, "fy": self.fy, "ox": self.ox, "oy": self.oy, "skew": self.skew}
