"""Rotation/quaternion/transform utilities: analytic cases and round trips."""

import numpy as np
import pytest

from knee_solver.core import spatial as sp

TOL = 1e-12


def _random_rotvecs(rng, n):
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0.0, np.pi - 1e-6, size=n)
    return axes * angles[:, None]


def test_axis_angle_quarter_turn_about_z_maps_x_to_y():
    R = sp.axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    np.testing.assert_allclose(R @ np.array([1.0, 0, 0]), [0.0, 1.0, 0.0], atol=TOL)


def test_rotvec_matrix_quat_round_trips():
    rng = np.random.default_rng(1)
    for r in _random_rotvecs(rng, 200):
        R = sp.rotvec_to_matrix(r)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        q = sp.matrix_to_quat(R)
        np.testing.assert_allclose(sp.quat_to_matrix(q), R, atol=1e-12)
        np.testing.assert_allclose(sp.quat_to_matrix(sp.rotvec_to_quat(r)), R, atol=1e-12)
        np.testing.assert_allclose(sp.matrix_to_rotvec(R), r, atol=1e-9)


def test_small_angle_branches_are_continuous():
    r = np.array([3e-9, -1e-9, 2e-9])
    np.testing.assert_allclose(sp.rotvec_to_matrix(r), np.eye(3) + sp.skew(r), atol=1e-16)
    np.testing.assert_allclose(sp.quat_to_rotvec(sp.rotvec_to_quat(r)), r, rtol=1e-9)


def test_quat_multiply_matches_matrix_product():
    rng = np.random.default_rng(2)
    r = _random_rotvecs(rng, 2)
    qa, qb = sp.rotvec_to_quat(r[0]), sp.rotvec_to_quat(r[1])
    np.testing.assert_allclose(sp.quat_to_matrix(sp.quat_multiply(qa, qb)),
                               sp.rotvec_to_matrix(r[0]) @ sp.rotvec_to_matrix(r[1]), atol=1e-12)
    np.testing.assert_allclose(sp.quat_multiply(qa, sp.quat_conjugate(qa)), [1, 0, 0, 0], atol=1e-12)


def test_quat_integrate_constant_rate_is_exact():
    w = np.array([0.3, -1.2, 0.5])
    q = np.array([1.0, 0, 0, 0])
    for _ in range(1000):
        q = sp.quat_integrate(q, w, 1e-3)
    np.testing.assert_allclose(sp.quat_to_matrix(q), sp.rotvec_to_matrix(w * 1.0), atol=1e-11)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)


def test_in_place_quaternion_updates_equal_the_allocating_ones_bitwise():
    """``quat_integrate_inplace`` and ``quat_to_matrix_into`` (the increment's allocation-free forms) give
    bitwise what the composed allocating functions give, on both branches of the small-angle series."""
    rng = np.random.default_rng(11)
    for dt in (1e-3, 1e-9):
        for _ in range(50):
            q = sp.quat_normalize(rng.normal(size=4))
            w = rng.normal(size=3) * 5.0
            expected = sp.quat_normalize(sp.quat_multiply(sp.rotvec_to_quat(w * dt), q))
            got = q.copy()
            sp.quat_integrate_inplace(got, w, dt)
            np.testing.assert_array_equal(got, expected)
            np.testing.assert_array_equal(sp.quat_integrate(q, w, dt), expected)
            R = np.full((3, 3), np.nan)
            sp.quat_to_matrix_into(q, R)
            np.testing.assert_array_equal(R, sp.quat_to_matrix(q))
    np.testing.assert_allclose(sp.quat_to_matrix(q) @ sp.quat_to_matrix(q).T, np.eye(3), atol=1e-14)


def test_transform_inverse_and_composition():
    rng = np.random.default_rng(3)
    r = _random_rotvecs(rng, 2)
    T_a_b = sp.make_transform(sp.rotvec_to_matrix(r[0]), rng.normal(size=3))
    T_b_c = sp.make_transform(sp.rotvec_to_matrix(r[1]), rng.normal(size=3))
    np.testing.assert_allclose(sp.compose_transforms(T_a_b, sp.invert_transform(T_a_b)), np.eye(4), atol=1e-12)
    x_c = rng.normal(size=(5, 3))
    T_a_c = sp.compose_transforms(T_a_b, T_b_c)
    np.testing.assert_allclose(sp.transform_points(T_a_c, x_c),
                               sp.transform_points(T_a_b, sp.transform_points(T_b_c, x_c)), atol=1e-12)


def test_batch_helpers_check_shapes_and_agree():
    rng = np.random.default_rng(4)
    R = np.stack([sp.rotvec_to_matrix(r) for r in _random_rotvecs(rng, 7)])
    q = sp.matrix_to_quat_batch(R)
    np.testing.assert_allclose(sp.quat_to_matrix_batch(q), R, atol=1e-12)
    with pytest.raises(ValueError, match="q: expected shape"):
        sp.quat_to_matrix_batch(np.zeros((3, 3)))


def test_orthonormalize_recovers_rotation():
    R = sp.rotvec_to_matrix(np.array([0.2, 0.4, -0.1]))
    noisy = R + 1e-6 * np.arange(9).reshape(3, 3)
    Rn = sp.orthonormalize(noisy)
    np.testing.assert_allclose(Rn @ Rn.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(Rn, R, atol=1e-5)
