"""The accumulated Omega of Theorem 5 equals F^T F with the paper's 2n x 9 F built explicitly."""

from __future__ import annotations

import napose._core
import numpy as np
import pytest
import scenes

import napose


def _relative_difference(A, B) -> float:
    return float(np.linalg.norm(A - B) / np.linalg.norm(B))


@pytest.mark.parametrize("distance", scenes.DISTANCES)
@pytest.mark.parametrize("fov", scenes.FIELDS_OF_VIEW)
def test_omega_equals_FtF(rng, distance, fov):
    for k in range(25):
        n = int(rng.integers(6, 120))
        scene = scenes.make_scene(
            rng, n, distance=distance, fov=fov, noise=1e-3 * (k % 2), weights=bool(k % 3)
        )
        F = scenes.theorem5_F(scene.object_points, scene.image_points, scene.weights)
        reference = F.T @ F
        omega = napose._core.perspective_omega(
            scene.object_points, scene.image_points, scene.weights
        )
        assert omega.shape == (9, 9)
        assert omega.dtype == np.float64
        rel = _relative_difference(omega, reference)
        assert rel < 1e-9, f"{scene.label}: ||Omega - F^T F|| / ||F^T F|| = {rel:.2e}"


def test_omega_default_weights_are_ones(rng):
    scene = scenes.make_scene(rng, 30, distance="near", fov="wide", noise=1e-3)
    a = napose._core.perspective_omega(scene.object_points, scene.image_points)
    b = napose._core.perspective_omega(scene.object_points, scene.image_points, np.ones(30))
    np.testing.assert_array_equal(a, b)


def test_omega_weights_matter(rng):
    """With noise, different weights give a different Omega (the weights are really used)."""
    scene = scenes.make_scene(rng, 30, distance="near", fov="wide", noise=1e-2)
    w = rng.uniform(0.1, 5.0, 30)
    a = napose._core.perspective_omega(scene.object_points, scene.image_points)
    b = napose._core.perspective_omega(scene.object_points, scene.image_points, w)
    assert _relative_difference(a, b) > 1e-3
    F = scenes.theorem5_F(scene.object_points, scene.image_points, w)
    assert _relative_difference(b, F.T @ F) < 1e-9


def test_reference_F_gives_J(rng):
    """Self-check of the test-only reference: ||F vec_rows(R)||^2 = J(R, t(R)) of eq. (4), and the
    true rotation is in the null space of F on noise-free data."""
    scene = scenes.make_scene(rng, 25, distance="near", fov="wide", weights=True)
    F = scenes.theorem5_F(scene.object_points, scene.image_points, scene.weights)
    assert np.linalg.norm(F @ scene.R.ravel()) < 1e-12 * np.linalg.norm(F)
    noisy = scenes.make_scene(rng, 25, distance="near", fov="wide", noise=1e-2, weights=True)
    F = scenes.theorem5_F(noisy.object_points, noisy.image_points, noisy.weights)
    v = noisy.R.ravel()
    # t(R) of (13) minimizes J over t; J(R, t(R)) must equal ||F v||^2.
    w = noisy.weights
    Q = [
        w[i]
        * (scenes.P2 - np.outer(noisy.image_points[i], scenes.ZETA)).T
        @ (scenes.P2 - np.outer(noisy.image_points[i], scenes.ZETA))
        for i in range(noisy.n)
    ]
    beta = np.linalg.inv(sum(Q))
    t = -beta @ sum(Q[i] @ noisy.R @ noisy.object_points[i] for i in range(noisy.n))
    J = scenes.cost_J(noisy.R, t, noisy.object_points, noisy.image_points, w)
    assert float(v @ F.T @ F @ v) == pytest.approx(J, rel=1e-9)


def test_omega_null_vector_is_true_rotation(rng):
    for _ in range(20):
        scene = scenes.make_scene(rng, 10, distance="near", fov="wide", weights=True)
        omega = napose._core.perspective_omega(
            scene.object_points, scene.image_points, scene.weights
        )
        v = scene.R.ravel()
        assert float(v @ omega @ v) < 1e-12 * np.linalg.norm(omega)
