"""The closed-form batched kernels: Rodrigues both ways against scipy, and blocked decompose / rotvec / aim.

Edge cases: the identity, 180-degree rotations (where r and -r are the same rotation), angles near 0 and pi,
mirrored matrices (refused), and stacks longer than one cache block (results and error indices must not
depend on the blocking).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.spatial.transform import Rotation

from ptzcal.errors import DegenerateDataError, InputError, PtzcalWarning
from ptzcal.geometry import aim as aim_mod
from ptzcal.geometry import decompose as dec_mod
from ptzcal.geometry import rotations as rot_mod
from ptzcal.geometry.rotations import rotation_from_rotvec, rotvec_from_rotation
from tests.strategies import rotations

ATOL = 1e-12  # rotation vectors and matrices of unit-scale rotations: a few ulps


def unit_vectors(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def same_rotvec(a, b):
    """Largest difference between rotation vectors, taking r and -r as equal at an angle of pi."""
    d = np.abs(a - b).max(axis=-1)
    at_pi = np.abs(np.linalg.norm(b, axis=-1) - np.pi) < 1e-6
    return float(np.where(at_pi, np.minimum(d, np.abs(a + b).max(axis=-1)), d).max())


# --- rotvec_from_rotation ----------------------------------------------------------------------------------------


def test_rotvec_matches_scipy_on_random_rotations(rng):
    R = Rotation.random(3000, random_state=int(rng.integers(1 << 31)))
    assert same_rotvec(rotvec_from_rotation(R.as_matrix()), R.as_rotvec()) <= ATOL


@settings(deadline=None)
@given(rotations())
def test_rotvec_matches_scipy_and_round_trips(R):
    r = rotvec_from_rotation(R)
    assert r.shape == (3,) and np.linalg.norm(r) <= np.pi + 1e-15
    assert same_rotvec(r, Rotation.from_matrix(R).as_rotvec()) <= ATOL
    np.testing.assert_allclose(rotation_from_rotvec(r), R, atol=ATOL)


def test_rotvec_of_identity_is_exactly_zero():
    assert rotvec_from_rotation(np.eye(3)).tolist() == [0.0, 0.0, 0.0]
    assert rotvec_from_rotation(np.tile(np.eye(3), (2, 4, 1, 1))).shape == (2, 4, 3)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_rotvec_of_half_turns_about_the_axes(axis):
    R = -np.eye(3)
    R[axis, axis] = 1.0  # diag(1, -1, -1) etc.: 180 degrees about that axis
    r = rotvec_from_rotation(R)
    expect = np.zeros(3)
    expect[axis] = np.pi
    assert np.abs(np.abs(r) - expect).max() <= ATOL


@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-9, 1e-6, 1e-3])
def test_rotvec_near_pi_recovers_the_axis_and_angle(rng, gap):
    truth = unit_vectors(rng, 500) * (np.pi - gap)
    R = Rotation.from_rotvec(truth).as_matrix()
    r = rotvec_from_rotation(R)
    assert same_rotvec(r, truth) <= 4e-15 * np.pi
    np.testing.assert_allclose(rotation_from_rotvec(r), R, atol=ATOL)


@pytest.mark.parametrize("angle", [1e-300, 1e-160, 1e-12, 1e-8, 1e-7, 1e-4])
def test_rotvec_of_tiny_rotations_has_a_small_relative_error(rng, angle):
    truth = unit_vectors(rng, 500) * angle
    r = rotvec_from_rotation(Rotation.from_rotvec(truth).as_matrix())
    assert np.abs(r - truth).max() <= 1e-15 * angle


def test_rotvec_refuses_mirrors_bad_shapes_and_nan():
    good = Rotation.random(3 * rot_mod._BLOCK, random_state=3).as_matrix()
    k = 2 * rot_mod._BLOCK + 100  # in the third block
    mirrored = good.copy()
    mirrored[k] = np.diag([1.0, 1.0, -1.0]) @ mirrored[k]
    with pytest.raises(InputError, match=rf"rotation matrix {k} has determinant -1"):
        rotvec_from_rotation(mirrored)
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3, 3\), got \(3, 4\)"):
        rotvec_from_rotation(np.zeros((3, 4)))
    bad = good[:3].copy()
    bad[1, 0, 0] = np.nan
    with pytest.raises(InputError, match="finite"):
        rotvec_from_rotation(bad)


def test_rotvec_blocks_do_not_change_the_result():
    R = Rotation.random(2 * rot_mod._BLOCK + 17, random_state=5).as_matrix()
    whole = rotvec_from_rotation(R)
    parts = np.concatenate([rotvec_from_rotation(R[i:i + 1000]) for i in range(0, len(R), 1000)])
    assert np.array_equal(whole, parts)


# --- rotation_from_rotvec ----------------------------------------------------------------------------------------


def test_rotation_from_rotvec_matches_scipy(rng):
    v = unit_vectors(rng, 3000) * rng.uniform(0, 2 * np.pi, (3000, 1))
    R = rotation_from_rotvec(v)
    np.testing.assert_allclose(R, Rotation.from_rotvec(v).as_matrix(), atol=ATOL)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=ATOL)


def test_rotation_from_rotvec_edge_angles(rng):
    assert rotation_from_rotvec(np.zeros(3)).tolist() == np.eye(3).tolist()
    np.testing.assert_allclose(rotation_from_rotvec([np.pi, 0, 0]), np.diag([1.0, -1, -1]), atol=ATOL)
    tiny = unit_vectors(rng, 100) * 1e-9  # first order: I + [r]x, to rounding
    R = rotation_from_rotvec(tiny)
    skew = np.zeros_like(R)
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -tiny[:, 2], tiny[:, 1], -tiny[:, 0]
    np.testing.assert_allclose(R - np.eye(3), skew - np.swapaxes(skew, 1, 2), atol=1e-17)
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3\)"):
        rotation_from_rotvec([1.0, 2.0])


# --- decompose in blocks -----------------------------------------------------------------------------------------


def _stack(n, seed):
    from ptzcal.synth.stack import make_stack

    return make_stack(n, seed=seed)


def test_decompose_blocks_match_single_matrices_and_truth():
    n = 2 * dec_mod._BLOCK + 300  # two blocks, split at n // 2
    P, K, R, C = _stack(n, seed=21)
    P[-5:, 1] *= -1  # mirrored v axis at the end of the second block: left-handed, fy < 0
    d = dec_mod.decompose(P)
    assert list(d.handedness[-5:]) == ["left"] * 5 and np.all(d.fy[-5:] < 0) and np.all(d.fy[:-5] > 0)
    for i in (0, n // 2 - 1, n // 2, n - 1):  # both sides of the block edge
        one = dec_mod.decompose(P[i])
        for key in ("fx", "fy", "ox", "oy", "pan_deg", "tilt_deg", "roll_deg"):
            assert getattr(d, key)[i] == getattr(one, key)
        assert np.array_equal(d.rotation[i], one.rotation) and np.array_equal(d.camera_center[i], one.camera_center)
    np.testing.assert_allclose(d.rotation[:-5], R[:-5], atol=1e-9)
    np.testing.assert_allclose(d.camera_center, C, rtol=1e-9, atol=1e-9 * np.abs(C).max())
    # the rotation vector of every (also every mirrored) camera is its proper rotation's
    assert same_rotvec(d.rotation_vector, Rotation.from_matrix(d.rotation).as_rotvec()) <= ATOL


def test_decompose_error_and_warning_name_the_matrix_in_a_later_block():
    n = 2 * dec_mod._BLOCK + 10
    P = _stack(n, seed=22)[0]
    bad = P.copy()
    bad[dec_mod._BLOCK + 7, 2, :3] = 0.0
    bad[3, 1] = 2 * bad[3, 0]  # rank < 3 in the first block: the third-row check still comes first
    with pytest.raises(DegenerateDataError, match=rf"camera matrix {dec_mod._BLOCK + 7} \(of {n}, 0-based\): "
                                                  "the third row"):
        dec_mod.decompose(bad)
    plane = P.copy()
    k = 2 * dec_mod._BLOCK + 3
    plane[k, 2, 3] = 0.0  # m34 = Tz = 0: the world origin on the principal plane, and no points given
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        d = dec_mod.decompose(plane)
    msgs = [str(w.message) for w in caught if issubclass(w.category, PtzcalWarning)]
    assert any(m.startswith(f"camera matrix {k} (of {n}, 0-based): the world origin lies") for m in msgs), msgs
    assert d.sign_rule[k] == "right-handed" and d.handedness[k] == "right"
    assert set(d.sign_rule[:k]) == {"origin"}


# --- aim in blocks -----------------------------------------------------------------------------------------------


def test_aim_blocks_match_a_small_call_exactly(rng):
    K = np.array([[1500.0, 0.4, 960.0], [0.0, 1490.0, 540.0], [0.0, 0.0, 1.0]])
    px = rng.uniform([-100, -100], [2020, 1180], (aim_mod._BLOCK + 123, 2))
    px[5] = [960.0, 540.0]  # the principal point: no move
    whole = aim_mod.aim(K, px, 0.4, -0.3)
    for lo in (0, aim_mod._BLOCK - 3):
        part = aim_mod.aim(K, px[lo:lo + 10], 0.4, -0.3)
        for key in ("pan", "tilt", "delta_pan", "delta_tilt"):
            assert np.array_equal(getattr(whole, key)[lo:lo + 10], getattr(part, key))
    assert abs(whole.delta_pan[5]) <= 1e-15 and abs(whole.tilt[5] + 0.3) <= 1e-15
