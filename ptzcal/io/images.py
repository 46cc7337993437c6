"""Reading images (OpenCV) and match files for ``ptzcal pan``.

>>> import numpy as np, tempfile, os
>>> d = tempfile.mkdtemp(); p = os.path.join(d, "m.txt")
>>> _ = open(p, "w").write("u1 v1 u2 v2\\n" + "\\n".join("1 2 3 4" for _ in range(8)))
>>> pts1, pts2 = read_matches(p)
>>> pts1.shape, pts2[0].tolist()
((8, 2), [3.0, 4.0])
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from .text import read_table, source_name


def read_image(path, gray: bool = True) -> np.ndarray:
    """Read an image file with OpenCV (grayscale uint8 by default, else BGR).

    InputError naming the file when it is missing, a folder, or not an image OpenCV can decode.
    """
    import cv2

    p = os.fspath(path)
    if not os.path.exists(p):
        raise InputError("image file not found", source=p)
    if os.path.isdir(p):
        raise InputError("is a folder, not an image file", source=p)
    data = np.fromfile(p, dtype=np.uint8)  # also works for non-ASCII paths
    img = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE if gray else cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise InputError("cannot read as an image (not an image file, or a format OpenCV cannot decode)", source=p)
    return img


def read_matches(path) -> tuple[np.ndarray, np.ndarray]:
    """Matched pixels from a table with rows ``u1 v1 u2 v2`` (whitespace or commas, ``#`` comments,
    optional header); returns ``(pts1, pts2)``, each (N, 2) float64.
    """
    table = read_table(path, 4)
    if len(table) < 8:
        raise InputError(f"need at least 8 matches (rows u1 v1 u2 v2), got {len(table)}", source=source_name(path))
    return table[:, :2].copy(), table[:, 2:].copy()
