"""Noise-free exactness: every method recovers the true pose on data from its own camera model.

Theorems 4 and 5 are exact on noise-free data (Proposition 2), and Theorem 6 has the true pose as
its fixed point (J = 0), so on noise-free data the perspective methods must return the truth to
near machine precision, whatever the distance, the field of view, n and the weights.
"""

from __future__ import annotations

import numpy as np
import pytest
import scenes

import napose

ROT_TOL = 1e-8  # rad
TRANS_TOL = 1e-8  # relative
SCENES_PER_GEOMETRY = 30


def _random_n(rng: np.random.Generator) -> int:
    """n in 6..500, log-uniform so that small n (the hard case) is well represented."""
    return int(np.clip(np.round(np.exp(rng.uniform(np.log(6), np.log(500)))), 6, 500))


def _scenes(rng, distance, fov, count=SCENES_PER_GEOMETRY):
    for k in range(count):
        yield scenes.make_scene(
            rng, _random_n(rng), distance=distance, fov=fov, weights=bool(k % 2)
        )


def _assert_exact(scene, res, rot_tol=ROT_TOL, trans_tol=TRANS_TOL):
    assert res.success, f"{scene.label}: status {res.status}"
    rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
    assert rot < rot_tol and trans < trans_tol, (
        f"{scene.label}: rotation error {rot:.3e} rad, relative translation error {trans:.3e}"
    )


def _theorem5_tolerance(scene) -> float:
    """Theorem 5 alone takes the eigenvector of Omega's smallest eigenvalue, so in floating point its
    error is about eps / g, g = lambda_2 / lambda_max the relative gap above the null eigenvalue
    (measured: rotation error x g <= 6.5e-17 over 300 distant, narrow scenes). On distant scenes g
    falls to 1e-9 and below: this is the weakness of Theorem 5 that Theorem 6 and "auto" remove.
    The claim tested is exactness up to that conditioning, with a margin of 15x."""
    omega = napose._core.perspective_omega(scene.object_points, scene.image_points, scene.weights)
    lam = np.linalg.eigvalsh(omega)
    return max(ROT_TOL, 1e-15 / (lam[1] / lam[-1]))


@pytest.mark.parametrize("method", scenes.PERSPECTIVE_METHODS)
@pytest.mark.parametrize("distance", scenes.DISTANCES)
@pytest.mark.parametrize("fov", scenes.FIELDS_OF_VIEW)
def test_perspective_methods_exact_on_noise_free_data(rng, method, distance, fov):
    failures = []
    for scene in _scenes(rng, distance, fov):
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
        tol = _theorem5_tolerance(scene) if method == "perspective" else ROT_TOL
        if not (res.success and rot < tol and trans < tol * TRANS_TOL / ROT_TOL):
            failures.append(
                f"{scene.label} w={scene.weights is not None}: {res.status} "
                f"rot {rot:.2e} trans {trans:.2e}"
            )
    assert not failures, f"{len(failures)}/{SCENES_PER_GEOMETRY} inexact:\n" + "\n".join(failures)


def test_affine_exact_on_affine_camera_data(rng):
    failures = []
    for k in range(100):
        scene = scenes.make_affine_scene(rng, _random_n(rng), weights=bool(k % 2))
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method="affine"
        )
        rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
        if not (res.success and rot < ROT_TOL and trans < TRANS_TOL):
            failures.append(f"{scene.label}: {res.status} rot {rot:.2e} trans {trans:.2e}")
    assert not failures, "\n".join(failures)


def test_affine_is_not_exact_on_perspective_data(rng):
    """The affine model is an approximation: on strongly perspective data Theorem 4 alone must be
    visibly off (this keeps the affine exactness test from passing for a wrong reason)."""
    errors = []
    for _ in range(20):
        scene = scenes.make_scene(rng, 20, distance="near", fov="wide")
        res = napose.solve(scene.object_points, scene.image_points, method="affine")
        errors.append(scenes.rotation_angle(res.R, scene.R))
    assert np.median(errors) > 1e-3


def lhm_object_space_error(R, t, p, d, w=None) -> float:
    """E(R, t) = sum w_i ||(I - V_i)(R p_i + t)||^2, V_i the projector onto the sight ray
    (d_i, 1): the error LHM minimizes, in object units squared."""
    X = scenes.camera_points(R, t, p)
    v = np.column_stack([d, np.ones(len(d))])
    along = v * (np.sum(v * X, axis=1) / np.sum(v * v, axis=1))[:, None]
    e = np.sum((X - along) ** 2, axis=1)
    return float(np.sum(e if w is None else np.asarray(w) * e))


@pytest.mark.parametrize("distance", scenes.DISTANCES)
@pytest.mark.parametrize("fov", scenes.FIELDS_OF_VIEW)
def test_lhm_accurate_on_noise_free_data(rng, distance, fov):
    """LHM stops on its own criteria (objpose.m: relative decrease of E < 1e-5, or E < 1e-8 in
    object units squared), so on noise-free data it is exact only to its tolerance: the
    object-space error E of its answer, computed here, must be below objpose.m's EPSILON = 1e-8
    (noise-free data converge towards E = 0, so the relative-decrease rule cannot stop it first
    unless the convergence stalls), and the pose within 1e-3 of the truth."""
    failures = []
    for scene in _scenes(rng, distance, fov, count=15):
        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method="lhm"
        )
        rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
        E = lhm_object_space_error(
            res.R, res.t, scene.object_points, scene.image_points, scene.weights
        )
        if not (res.success and E < 1e-8 and rot < 1e-3 and trans < 1e-3):
            failures.append(
                f"{scene.label}: {res.status} it={res.iterations} E {E:.2e} "
                f"rot {rot:.2e} trans {trans:.2e}"
            )
    assert not failures, "\n".join(failures)


def test_lhm_tighter_tol_is_more_exact(rng):
    """With a tight tol (and E's absolute floor of 1e-8 still in force) LHM gets closer: its
    answer's E never grows when tol shrinks."""
    for _ in range(15):
        scene = scenes.make_scene(rng, 20, distance="near", fov="wide", relative_noise=1e-3)
        args = (scene.object_points, scene.image_points)
        loose = napose.solve(*args, method="lhm", tol=1e-2)
        tight = napose.solve(*args, method="lhm", tol=1e-9, max_iterations=10000)
        E_loose = lhm_object_space_error(loose.R, loose.t, *args)
        E_tight = lhm_object_space_error(tight.R, tight.t, *args)
        assert E_tight <= E_loose * (1 + 1e-12)
        assert tight.iterations >= loose.iterations


@pytest.mark.parametrize("method", scenes.PERSPECTIVE_METHODS + ("lhm",))
def test_pixels_with_K_match_normalized_input(rng, method):
    """Pixels + K (skew, off-centre principal point, fx != fy) give the pose of the normalized
    input, on noisy data too (the normalization is exact up to roundoff, so the minimizer is the
    same): within the exactness tolerance."""
    K = scenes.make_K()
    for k in range(20):
        scene = scenes.make_scene(
            rng,
            6 + 7 * k,
            distance=("near", "far")[k % 2],
            fov=("wide", "narrow")[(k // 2) % 2],
            relative_noise=1e-3 * (k % 3),
            weights=bool(k % 2),
        )
        pix = scenes.to_pixels(scene.image_points, K)
        a = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        b = napose.solve(scene.object_points, pix, K, weights=scene.weights, method=method)
        assert a.status == b.status
        rot, trans = scenes.pose_errors(b.R, b.t, a.R, a.t)
        assert rot < ROT_TOL and trans < TRANS_TOL, (
            f"{scene.label}: rot {rot:.2e} trans {trans:.2e}"
        )
        # A pose difference of 1e-8 moves the residuals by about 1e-8 |X_i|: the cost may differ
        # by that much in absolute terms (noise-free data: both costs are roundoff).
        w = np.ones(scene.n) if scene.weights is None else scene.weights
        floor = float(
            np.sum(
                w
                * (
                    1e-8
                    * np.linalg.norm(scenes.camera_points(a.R, a.t, scene.object_points), axis=1)
                )
                ** 2
            )
        )
        assert b.cost == pytest.approx(a.cost, rel=1e-6, abs=floor)


def test_pixels_with_K_exact_on_noise_free_data(rng):
    K = scenes.make_K(fx=1200.0, fy=1100.0, skew=-4.0, cx=900.0, cy=500.0)
    for k in range(40):
        scene = scenes.make_scene(
            rng,
            _random_n(rng),
            distance=("near", "far")[k % 2],
            fov=("wide", "narrow")[(k // 2) % 2],
            weights=bool(k % 3),
        )
        pix = scenes.to_pixels(scene.image_points, K)
        res = napose.solve(scene.object_points, pix, K, weights=scene.weights)
        _assert_exact(scene, res)


def test_zero_weight_removes_a_point(rng):
    """A zero weight removes a point: a grossly wrong observation with weight 0 changes nothing."""
    for _ in range(20):
        scene = scenes.make_scene(rng, 12, distance="near", fov="wide")
        d = scene.image_points.copy()
        d[3] += np.array([0.5, -0.7])
        w = np.ones(scene.n)
        w[3] = 0.0
        for method in scenes.PERSPECTIVE_METHODS:
            res = napose.solve(scene.object_points, d, weights=w, method=method)
            _assert_exact(scene, res)


def test_weights_are_scale_invariant(rng):
    """Multiplying all weights by a constant scales J but leaves the minimizer unchanged."""
    for _ in range(20):
        scene = scenes.make_scene(
            rng, 15, distance="near", fov="wide", relative_noise=2e-3, weights=True
        )
        a = napose.solve(scene.object_points, scene.image_points, weights=scene.weights)
        b = napose.solve(scene.object_points, scene.image_points, weights=1e3 * scene.weights)
        rot, trans = scenes.pose_errors(b.R, b.t, a.R, a.t)
        assert rot < 1e-9 and trans < 1e-9
        assert b.cost == pytest.approx(1e3 * a.cost, rel=1e-6)
