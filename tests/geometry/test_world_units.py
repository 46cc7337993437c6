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


@pytest.mark.parametrize("offset", [1e3, 5e6, 1e8])
def test_refinement_does_not_depend_on_where_the_world_origin_is(offset):
    # the intrinsics, their standard errors and the rotation errors are properties of the camera and the points,
    # not of the origin; at 5e6 (UTM) the uncentred refinement was off by 0.03 px in fx and 0.2 px in its SE
    rig = make_rig(1, noise_px=0.5)
    shift = np.array([offset, -0.5 * offset, 0.1 * offset])
    ref, est = estimate(rig.world, rig.image), estimate(rig.world + shift, rig.image)
    for key in ("fx", "fy", "ox", "oy"):
        assert getattr(est.intrinsics, key) == pytest.approx(getattr(ref.intrinsics, key), abs=1e-5)
        assert est.standard_errors[key] == pytest.approx(ref.standard_errors[key], rel=1e-6)
    for key in ("rot_x_deg", "rot_y_deg", "rot_z_deg"):
        assert est.standard_errors[key] == pytest.approx(ref.standard_errors[key], rel=1e-6)
    np.testing.assert_allclose(est.rotation, ref.rotation, atol=1e-9)
    np.testing.assert_allclose(est.translation, ref.translation - ref.rotation @ shift, rtol=1e-8)


def test_translation_errors_in_the_given_frame_match_the_direct_jacobian():
    # T = T_c - R c: the transformed covariance equals sigma^2 (J^T J)^-1 of the projection in the given frame
    from ptzcal.geometry.dlt import projection_jacobian

    rig = make_rig(4, noise_px=0.5)
    world = rig.world + np.array([40.0, -25.0, 10.0])
    est = estimate(world, rig.image)
    K = np.array([[est.intrinsics.fx, 0, est.intrinsics.ox], [0, est.intrinsics.fy, est.intrinsics.oy], [0, 0, 1]])
    J, names = projection_jacobian(K, est.rotation, est.translation, world)
    cov = est.standard_errors["sigma_px"] ** 2 * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(est.covariance, cov, rtol=1e-6, atol=1e-12 * np.abs(cov).max())
