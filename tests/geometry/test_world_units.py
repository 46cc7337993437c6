"""World coordinates in any unit and far from their origin (UTM, micrometres) give the same camera."""

from __future__ import annotations

import numpy as np
import pytest

from ptzcal.geometry.decompose import decompose
from ptzcal.geometry.dlt import estimate
from ptzcal.synth.rig import make_rig


@pytest.mark.parametrize("offset", [0.0, 5e5, 5e6])
def test_decompose_a_camera_far_from_the_world_origin(offset):
    # a surveyed site in UTM metres: P's fourth column is ~1e6 times the others (this read as "rank < 3")
    rig = make_rig(2, noise_px=0.0)
    shift = np.array([offset, 2 * offset, 0.3 * offset])
    T = rig.T - rig.R @ shift  # the same camera, world origin moved by -shift
    P = rig.K @ np.hstack([rig.R, T[:, None]])
    d = decompose(P, points=rig.world + shift)
    np.testing.assert_allclose([d.fx, d.fy, d.ox, d.oy], [rig.K[0, 0], rig.K[1, 1], rig.K[0, 2], rig.K[1, 2]],
                               rtol=1e-9)
    np.testing.assert_allclose(d.rotation, rig.R, atol=1e-9)
    np.testing.assert_allclose(d.camera_center, rig.camera_center + shift, rtol=1e-12, atol=1e-9 * (1 + offset))


@pytest.mark.parametrize("unit", [1e-6, 1.0, 1e6, 1e12])
def test_estimate_in_any_world_unit(unit):
    # metres as kilometres ... micrometres: the pixels, intrinsics and RMS do not change
    rig = make_rig(1, noise_px=0.5)
    ref = estimate(rig.world, rig.image)
    est = estimate(rig.world * unit, rig.image)
    assert est.rms_px == pytest.approx(ref.rms_px, rel=1e-9)
    for key in ("fx", "fy", "ox", "oy"):
        assert getattr(est.intrinsics, key) == pytest.approx(getattr(ref.intrinsics, key), rel=1e-9)
    np.testing.assert_allclose(decompose(est.camera_matrix, points=rig.world * unit).camera_center,
                               unit * decompose(ref.camera_matrix, points=rig.world).camera_center, rtol=1e-8)


@pytest.mark.parametrize("unit", [1e-300, 1e300])
def test_absurd_units_are_refused_with_a_message_not_a_linalg_error(unit):
    from ptzcal.errors import InputError

    rig = make_rig(1)
    with pytest.raises(InputError, match="world points span .* units: give them in a unit where they span"):
        estimate(rig.world * unit, rig.image)
