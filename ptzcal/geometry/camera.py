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


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, with optional image size and distortion.

    Validated on construction: finite values, fx and fy non-zero.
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
        for name in ("fx", "fy", "ox", "oy", "skew"):
            v = getattr(self, name)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise InputError(f"intrinsics {name} must be a number, got {v!r}") from None
            if not np.isfinite(fv):
                raise InputError(f"intrinsics {name} must be finite, got {v!r}")
            object.__setattr__(self, name, fv)
        if self.fx == 0 or self.fy == 0:
            raise InputError(f"intrinsics focal lengths must be non-zero, got fx={self.fx}, fy={self.fy}")
        object.__setattr__(self, "distortion", tuple(float(c) for c in self.distortion))
        for name in ("image_width", "image_height"):
            v = getattr(self, name)
            if v is not None:
                if int(v) != v or int(v) <= 0:
                    raise InputError(f"{name} must be a positive integer, got {v!r}")
                object.__setattr__(self, name, int(v))

    @classmethod
    def from_K(cls, K, **kw) -> Intrinsics:
        """Build from a 3x3 camera matrix (normalized so K[2, 2] = 1)."""
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise InputError(f"camera matrix K must have shape (3, 3), got {K.shape}")
        if not np.all(np.isfinite(K)) or K[2, 2] == 0:
            raise InputError("camera matrix K must be finite with K[2, 2] != 0")
        K = K / K[2, 2]
        return cls(fx=K[0, 0], fy=K[1, 1], ox=K[0, 2], oy=K[1, 2], skew=K[0, 1], **kw)

    @classmethod
    def from_focal(cls, focal_px: float, image_width: int, image_height: int) -> Intrinsics:
        """Square pixels, principal point at the image centre ``((w - 1) / 2, (h - 1) / 2)``."""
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
