"""Degenerate geometry and too few points are reported as a status, never as a good pose."""

from __future__ import annotations

import numpy as np
import pytest

import napose
import scenes

def _observe(rng, p, noise=0.0):
    """Images of world points p by a random camera placed 8 units in front of their centroid."""
    R = scenes.random_rotation(rng)
    centroid = p.mean(axis=0)
    t = np.array([0.2, -0.1, 8.0]) - R @ centroid
    d = scenes.project(R, t, p)
    assert np.all(scenes.camera_points(R, t, p)[:, 2] > 0)
    return d + rng.normal(0.0, noise, d.shape), R, t


def _collinear(rng, n):
    a, b = rng.normal(size=3), rng.normal(size=3)
    return a + np.outer(rng.uniform(-2, 2, n), b)


def _coplanar(rng, n):
    a, b, c = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    return a + np.outer(rng.uniform(-2, 2, n), b) + np.outer(rng.uniform(-2, 2, n), c)


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_collinear_points_are_degenerate(rng, method, noise):
    for n in (6, 10, 50):
        p = _collinear(rng, n)
        d, _, _ = _observe(rng, p, noise)
        res = napose.solve(p, d, method=method)
        assert not res.success
        assert res.status == "degenerate", (n, res.status)


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_identical_object_points_are_degenerate(rng, method):
    for n in (6, 10, 50):
        p = np.tile(rng.normal(size=3), (n, 1))
        d = rng.normal(0.0, 0.1, (n, 2))
        res = napose.solve(p, d, method=method)
        assert not res.success
        assert res.status == "degenerate", (n, res.status)


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_identical_image_points_are_degenerate(rng, method):
    for n in (6, 10, 50):
        p = rng.normal(size=(n, 3))
        d = np.tile(rng.normal(0.0, 0.2, 2), (n, 1))
        res = napose.solve(p, d, method=method)
        assert not res.success
        assert res.status == "degenerate", (n, res.status)


def test_lhm_coplanar_never_claims_a_wrong_pose(rng):
    """LHM handles planar objects in principle (objpose.m does), but it stops in the mirror local
    minimum of a planar target; napose refuses planar input to it (the other methods solve it, see
    test_planar.py). A claimed success must be the true pose on noise-free data."""
    for n in (6, 10, 50):
        p = _coplanar(rng, n)
        d, R, t = _observe(rng, p)
        res = napose.solve(p, d, method="lhm")
        if res.success:
            rot, trans = scenes.pose_errors(res.R, res.t, R, t)
            assert rot < 1e-5 and trans < 1e-5
        else:
            assert res.status in {"planar_unsupported", "not_converged", "degenerate"}, res.status


@pytest.mark.parametrize("method", ["perspective", "perspective+iter"])
@pytest.mark.parametrize("n", [4, 5])
def test_theorem5_needs_six_points(rng, method, n):
    for _ in range(10):
        scene = scenes.make_scene(rng, n, distance="near", fov="wide")
        res = napose.solve(scene.object_points, scene.image_points, method=method)
        assert not res.success
        assert res.status == "too_few_points"


def test_positive_weights_count_for_six(rng):
    """Six points of which one has weight 0 are five points for Theorem 5."""
    scene = scenes.make_scene(rng, 6, distance="near", fov="wide")
    w = np.ones(6)
    w[2] = 0.0
    for method in ("perspective", "perspective+iter"):
        assert napose.solve(scene.object_points, scene.image_points, weights=w,
                            method=method).status == "too_few_points"
        assert napose.solve(scene.object_points, scene.image_points,
                            method=method).success


AUTO_FEW_TRIALS = 100


@pytest.mark.parametrize("n", [4, 5])
@pytest.mark.parametrize("distance, fov", [("near", "wide"), ("near", "narrow"), ("far", "wide"),
                                           ("far", "narrow")])
def test_auto_with_four_or_five_points_never_claims_a_wrong_pose(rng, n, distance, fov,
                                                                 record_property):
    """n = 4, 5 non-coplanar: "auto" either returns the exact pose (noise-free) or fails. The
    success rate is recorded (see the test report's properties) and printed with -s."""
    successes = 0
    wrong = []
    for _ in range(AUTO_FEW_TRIALS):
        scene = scenes.make_scene(rng, n, distance=distance, fov=fov)
        res = napose.solve(scene.object_points, scene.image_points, method="auto")
        if res.success:
            rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
            if rot < 1e-8 and trans < 1e-8:
                successes += 1
            else:
                wrong.append(f"rot {rot:.2e} trans {trans:.2e} cost {res.cost:.2e}")
        else:
            assert res.status in {"too_few_points", "degenerate", "not_converged",
                                  "behind_camera"}, res.status
    rate = successes / AUTO_FEW_TRIALS
    record_property("auto_success_rate", rate)
    print(f"auto n={n} {distance}/{fov}: exact success rate {rate:.0%}")
    assert not wrong, f"{len(wrong)} wrong poses claimed good:\n" + "\n".join(wrong[:10])


@pytest.mark.parametrize("method", ["affine", "affine+iter"])
@pytest.mark.parametrize("n", [4, 5])
def test_affine_accepts_four_points(rng, method, n):
    scene = scenes.make_affine_scene(rng, n)
    res = napose.solve(scene.object_points, scene.image_points, method=method)
    assert res.status != "too_few_points"
    if method == "affine":
        assert res.success
        rot, trans = scenes.pose_errors(res.R, res.t, scene.R, scene.t)
        assert rot < 1e-8 and trans < 1e-8


def test_near_degenerate_not_claimed_exact(rng):
    """Collinear points plus a tiny out-of-line perturbation (1e-13 of the extent) either give a
    failure status or a pose consistent with the data (small J); never a crash or NaN."""
    for _ in range(10):
        p = _collinear(rng, 12) + 1e-13 * rng.normal(size=(12, 3))
        d, _, _ = _observe(rng, p)
        for method in scenes.ALL_METHODS:
            res = napose.solve(p, d, method=method)
            assert np.all(np.isfinite(res.R)) and np.all(np.isfinite(res.t))
            if res.success:
                assert res.cost < 1e-12 * np.sum(p**2)
