"""Theorem 6 converges to a stationary point of J (eq. 4) on SE(3), on noisy data.

Two independent checks, both with the cost J written in the test (scenes.cost_J):
1. The central-difference gradient g of J over a (rotation vector, translation) perturbation of
   the result is ~0 relative to its scale. The scale-free measure used is the Gauss-Newton
   decrement rho = (g^T H^-1 g / 2) / J with H = 2 Jr^T Jr (Jr the exact 2n x 6 Jacobian of the
   residuals, which are linear in the camera-frame points): the fraction of J that one more
   Newton step could still remove. It is invariant to how the 6 coordinates are scaled.
2. The cost is <= the cost a generic Levenberg-Marquardt optimizer on SE(3) (written here) reaches
   when started at the true pose.
"""

from __future__ import annotations

import numpy as np
import pytest
import scenes

import napose

ITER_METHODS = ("perspective+iter", "affine+iter", "auto")


def residual_jacobian(R, t, p, d, w=None) -> np.ndarray:
    """Exact d(residuals_J)/dx at x = 0 for the chart of scenes.perturb: r_i = B_i X_i with
    B_i = sqrt(w_i) (P2 - d_i zeta^T) and dX_i = -hat(R p_i) dw + dt."""
    n = len(p)
    w = np.ones(n) if w is None else np.asarray(w, dtype=float)
    rows = []
    for i in range(n):
        B = np.sqrt(w[i]) * (scenes.P2 - np.outer(d[i], scenes.ZETA))
        rows.append(B @ np.hstack([-scenes.hat(R @ p[i]), np.eye(3)]))
    return np.vstack(rows)


def newton_decrement_ratio(R, t, p, d, w=None) -> float:
    g = scenes.numerical_gradient(lambda R_, t_: scenes.cost_J(R_, t_, p, d, w), R, t)
    Jr = residual_jacobian(R, t, p, d, w)
    H = 2.0 * Jr.T @ Jr
    return float(0.5 * g @ np.linalg.solve(H, g) / scenes.cost_J(R, t, p, d, w))


def levenberg_marquardt(R, t, p, d, w=None, max_iterations=200):
    """Minimize J of eq. (4) over SE(3) from (R, t); returns (R, t, J)."""
    J = scenes.cost_J(R, t, p, d, w)
    lam = 1e-3
    for _ in range(max_iterations):
        r = scenes.residuals_J(R, t, p, d, w)
        A = residual_jacobian(R, t, p, d, w)
        H = A.T @ A
        g = A.T @ r
        improved = False
        while lam < 1e12:
            step = -np.linalg.solve(H + lam * np.diag(np.diag(H)), g)
            R1, t1 = scenes.perturb(R, t, step)
            J1 = scenes.cost_J(R1, t1, p, d, w)
            if J1 < J:
                R, t, improved = R1, t1, True
                lam = max(lam / 10.0, 1e-12)
                small = np.linalg.norm(step[:3]) < 1e-15 and np.linalg.norm(step[3:]) < (
                    1e-15 * np.linalg.norm(t)
                )
                J = J1
                break
            lam *= 10.0
        if not improved or small:
            break
    return R, t, J


def _noisy_scenes(rng, count):
    kinds = [
        ("near", "wide", 2e-3),
        ("near", "narrow", 2e-4),
        ("far", "wide", 1e-3),
        ("near", "wide", 1e-2),
    ]
    for k in range(count):
        distance, fov, noise = kinds[k % len(kinds)]
        yield scenes.make_scene(
            rng,
            int(rng.integers(6, 60)),
            distance=distance,
            fov=fov,
            noise=noise,
            weights=bool(k % 2),
        )


@pytest.mark.parametrize("method", ITER_METHODS)
def test_result_is_stationary_point_of_J(rng, method):
    worst = []
    for scene in _noisy_scenes(rng, 40):
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        assert res.success, f"{scene.label}: {res.status}"
        rho = newton_decrement_ratio(
            res.R, res.t, scene.object_points, scene.image_points, scene.weights
        )
        worst.append((rho, scene.label))
    rho, label = max(worst)
    assert rho < 1e-10, f"{label}: Newton decrement / J = {rho:.2e}"


def test_stationarity_measure_detects_non_stationary_poses(rng):
    """The measure can fail: Theorem 5 alone (no iteration) and the truth are not stationary
    points of J on noisy data, and the decrement ratio says so."""
    rhos_closed_form, rhos_truth = [], []
    for scene in _noisy_scenes(rng, 20):
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method="perspective"
        )
        rhos_closed_form.append(
            newton_decrement_ratio(
                res.R, res.t, scene.object_points, scene.image_points, scene.weights
            )
        )
        rhos_truth.append(
            newton_decrement_ratio(
                scene.R, scene.t, scene.object_points, scene.image_points, scene.weights
            )
        )
    assert np.median(rhos_closed_form) > 1e-6
    assert np.median(rhos_truth) > 1e-3


@pytest.mark.parametrize("method", ITER_METHODS)
def test_cost_not_above_generic_optimizer_from_truth(rng, method):
    for scene in _noisy_scenes(rng, 30):
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        R_lm, t_lm, J_lm = levenberg_marquardt(
            scene.R, scene.t, scene.object_points, scene.image_points, scene.weights
        )
        J = scenes.cost_J(res.R, res.t, scene.object_points, scene.image_points, scene.weights)
        assert J <= J_lm * (1.0 + 1e-9), f"{scene.label}: J {J:.17e} > LM's {J_lm:.17e}"
        rot, trans = scenes.pose_errors(res.R, res.t, R_lm, t_lm)
        assert rot < 1e-6 and trans < 1e-6, f"{scene.label}: rot {rot:.2e} trans {trans:.2e}"
