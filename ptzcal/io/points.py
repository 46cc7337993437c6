"""Reading 3D-2D correspondences for ``ptzcal estimate``.

Accepted inputs:

- one file (or ``-`` for standard input) of rows ``X Y Z u v``: whitespace or comma separated, an
  optional header line, ``#`` comments (:func:`ptzcal.io.text.parse_table`);
- the same file as YAML/JSON with ``world`` (N x 3) and ``image`` (N x 2) lists;
- two files ``--world FILE`` (rows ``X Y Z``) and ``--image FILE`` (rows ``u v``), in the same order.

Example
-------
>>> world, image, src = parse_correspondences("X Y Z u v\\n0 0 1 10 20\\n", "rig.txt")
>>> world.tolist(), image.tolist(), src
([[0.0, 0.0, 1.0]], [[10.0, 20.0]], 'rig.txt')
"""

from __future__ import annotations

import io

import numpy as np

from ..errors import InputError
from .text import get_array, looks_structured, parse_mapping, parse_table, read_table, read_text, source_name


def parse_correspondences(text: str, source: str) -> tuple[np.ndarray, np.ndarray, str]:
    """Parse ``X Y Z u v`` rows or a YAML/JSON mapping with ``world`` and ``image``; returns (world, image, source)."""
    if looks_structured(text):
        data = parse_mapping(text, source)
        world = get_array(data, "world", (-1, 3), source)
        image = get_array(data, "image", (-1, 2), source)
        if world.shape[0] != image.shape[0]:
            raise InputError(f"'world' has {world.shape[0]} points but 'image' has {image.shape[0]}", source=source)
        return world, image, source
    rows = parse_table(text, 5, source, finite=True)
    return rows[:, :3], rows[:, 3:], source


def read_correspondences(path=None, world_path=None, image_path=None) -> tuple[np.ndarray, np.ndarray, str]:
    """Read correspondences from ``path`` (or ``-``), or from ``world_path`` + ``image_path``.

    Returns ``(world (N, 3), image (N, 2), source)`` where ``source`` names the file(s) for messages.
    Raises InputError for a missing input, both kinds given, unparsable files or mismatched counts.
    """
    if path is not None and (world_path is not None or image_path is not None):
        raise InputError("give either one points file or --world and --image, not both")
    if path is not None:
        return parse_correspondences(read_text(path), source_name(path))
    if world_path is None or image_path is None:
        raise InputError("no input: give a points file (rows X Y Z u v, or - for stdin) or both --world and --image")
    if str(world_path) == "-" and str(image_path) == "-":
        raise InputError("--world and --image cannot both read standard input")
    world = read_table(world_path, 3, finite=True)
    image = read_table(image_path, 2, finite=True)
    src = f"{source_name(world_path)} + {source_name(image_path)}"
    if world.shape[0] != image.shape[0]:
        raise InputError(f"{source_name(world_path)} has {world.shape[0]} world points but "
                         f"{source_name(image_path)} has {image.shape[0]} image points", source=src)
    return world, image, src


def format_points_table(world: np.ndarray, image: np.ndarray, header: str = "X Y Z u v") -> str:
    """Rows ``X Y Z u v`` with a header line (the format :func:`read_correspondences` reads)."""
    rows = np.hstack([np.asarray(world, float), np.asarray(image, float)])
    buf = io.StringIO()
    np.savetxt(buf, rows, fmt="%.10g", header=header, comments="")
    return buf.getvalue()
