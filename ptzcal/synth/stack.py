"""Stacks of random camera matrices with known parts: the fixtures of ``ptzcal.decompose``'s tests and benchmark.

>>> P, K, R, C = make_stack(3, seed=1)
>>> P.shape, K.shape, R.shape, C.shape
((3, 3, 4), (3, 3, 3), (3, 3, 3), (3, 3))
>>> bool(np.all(np.einsum("nij,nj->ni", R, -C)[:, 2] > 0))  # the world origin is in front of every camera
True
"""

from __future__ import annotations

import numpy as np


def make_stack(n: int, seed: int = 0, skew: bool = False):
    """``n`` random cameras ``P = s K [R | -R C]`` (``(n, 3, 4)``) with random non-zero scales ``s`` of both signs;
    returns ``(P, K (n, 3, 3), R (n, 3, 3) proper rotations, C (n, 3) camera centres)``.

    K: fx uniform in 300..5000 px, fy within 10 % of it, principal point in 200..2000 x 150..1500 px, with ``skew``
    a skew of up to 2 % of fx; the centre 2..50 units from the world origin, which is in front of the camera
    (within about 60 degrees of its optical axis); ``|s|`` in 0.01..100."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    R = Rotation.random(n, random_state=seed).as_matrix()
    K = np.zeros((n, 3, 3))
    K[:, 0, 0] = rng.uniform(300, 5000, n)
    K[:, 1, 1] = K[:, 0, 0] * rng.uniform(0.9, 1.1, n)
    K[:, 0, 2] = rng.uniform(200, 2000, n)
    K[:, 1, 2] = rng.uniform(150, 1500, n)
    K[:, 2, 2] = 1.0
    if skew:
        K[:, 0, 1] = rng.uniform(-0.02, 0.02, n) * K[:, 0, 0]
    dist = rng.uniform(2, 50, n)
    side = np.clip(0.3 * rng.normal(size=(n, 3)), -0.5, 0.5)  # |r3 . side| < 0.87: the world origin is in front
    C = -(R[:, 2, :] + side) * dist[:, None]
    T = -np.einsum("nij,nj->ni", R, C)
    P = K @ np.concatenate([R, T[..., None]], axis=-1)
    s = rng.uniform(0.01, 100, n) * rng.choice([-1.0, 1.0], n)
    return P * s[:, None, None], K, R, C


__all__ = ["make_stack"]
