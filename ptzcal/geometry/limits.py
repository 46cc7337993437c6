"""The limits of the numbers ptzcal accepts, defined once (every module that checks a limit imports it here).

Beyond these a number is a broken file or a unit mistake, and it overflows or loses all precision downstream
(``1 / 5e-324`` is inf; a principal point of 1e308 squares to inf; a 1e17 deg pan keeps no digit of its
angle after the modulo). Each limit is a module attribute so that tests and callers can name it.

>>> MAX_PIXEL_PX, MIN_FOCAL_PX, MAX_ANGLE_DEG
(1000000000.0, 1e-06, 1000000.0)
"""

from __future__ import annotations

#: |pixel coordinate|, |fx|, |fy|, |ox|, |oy|, |skew| in pixels (a pixel 1e9 px away is no pixel of an image)
MAX_PIXEL_PX = 1e9
#: |fx|, |fy|: the smallest focal length in pixels
MIN_FOCAL_PX = 1e-6
#: |fx|, |fy|: the largest focal length in pixels
MAX_FOCAL_PX = MAX_PIXEL_PX
#: image width and height in pixels
MAX_IMAGE_SIDE_PX = 10 ** 9
#: |angle| in degrees read from a file or an option (pan, tilt, offsets): a million degrees is 2778 turns
MAX_ANGLE_DEG = 1e6
#: |world coordinate| in world units, and the span of a point set (squares and products must stay finite)
MAX_WORLD_UNITS = 1e100
MIN_WORLD_SPAN = 1e-100
#: |tilt-axis error|, |base roll| and their standard errors in degrees (a model file's selfcal.head_errors, synth
#: sweep's options, the tracker's head_errors): beyond it a head does not have small errors, and the value is
#: more likely radians taken for degrees (or the reverse); the bound is exclusive
MAX_HEAD_ERROR_DEG = 10.0
