"""Degenerate geometry and too few points are reported as a status, never as a good pose."""

from __future__ import annotations

import numpy as np
import pytest
import scenes

import napose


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
        assert (
            napose.solve(scene.object_points, scene.image_points, weights=w, method=method).status
            == "too_few_points"
        )
        assert napose.solve(scene.object_points, scene.image_points, method=method).success


AUTO_FEW_TRIALS = 100


@pytest.mark.parametrize("n", [4, 5])
@pytest.mark.parametrize(
    "distance, fov", [("near", "wide"), ("near", "narrow"), ("far", "wide"), ("far", "narrow")]
)
def test_auto_with_four_or_five_points_never_claims_a_wrong_pose(
    rng, n, distance, fov, record_property
):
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
            assert res.status in {
                "too_few_points",
                "degenerate",
                "not_converged",
                "behind_camera",
            }, res.status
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


@pytest.mark.parametrize("scale", [1e-12, 1e-100, 1e12, 1e100])
def test_object_scale_does_not_change_the_rotation(rng, scale):
    # Issue 13, item 5: the degenerate-geometry test is relative to the object's own size, so the
    # unit of the object points does not matter (on main solve(P * 1e-12) was 'degenerate').
    scene = scenes.make_scene(rng, 20, distance="near", fov="wide", relative_noise=1e-3)
    p, d = scene.object_points, scene.image_points
    reference = napose.solve(p, d)
    assert reference.success
    for method in ("auto", "perspective+iter", "affine+iter"):
        res = napose.solve(p * scale, d, method=method)
        ref = napose.solve(p, d, method=method)
        assert res.success, (method, res.status)
        np.testing.assert_allclose(res.R, ref.R, atol=1e-9)
        np.testing.assert_allclose(
            res.t / scale, ref.t, rtol=1e-9, atol=1e-9 * np.linalg.norm(ref.t)
        )
    bearings = np.c_[d, np.ones(len(d))]
    res = napose.solve_bearings(p * scale, bearings)
    assert res.success
    np.testing.assert_allclose(res.R, napose.solve_bearings(p, bearings).R, atol=1e-9)


@pytest.mark.parametrize("weight", [1e-320, 1e-300, 1e-100, 1e100, 1e300])
def test_weight_scale_does_not_change_the_pose(rng, weight):
    # Issue 13, item 5: the weights are summed scaled by a power of two (exact), so that uniform
    # weights of any magnitude give the pose of unit weights (on main 1e-320 gave 'degenerate').
    scene = scenes.make_scene(rng, 20, distance="near", fov="wide", relative_noise=1e-3)
    p, d = scene.object_points, scene.image_points
    w = rng.integers(2, 5, len(p)) / 4.0  # 1/2, 3/4, 1: w * 1e-320 keeps their ratios exactly
    for method in ("auto", "perspective+iter", "affine+iter"):
        ref = napose.solve(p, d, weights=w, method=method)
        res = napose.solve(p, d, weights=w * weight, method=method)
        assert res.success, (method, res.status)
        np.testing.assert_allclose(res.R, ref.R, atol=1e-9)
        np.testing.assert_allclose(res.t, ref.t, atol=1e-9 * np.linalg.norm(ref.t))
        assert res.reprojection_rms == pytest.approx(ref.reprojection_rms, rel=1e-9)
        if weight > 1e-300:  # the cost of the weights given (w * 1e-320 * J underflows)
            assert res.cost == pytest.approx(ref.cost * weight, rel=1e-9)
    bearings = np.c_[d, np.ones(len(d))]
    res = napose.solve_bearings(p, bearings, weights=w * weight)
    assert res.success
    np.testing.assert_allclose(res.R, napose.solve_bearings(p, bearings, weights=w).R, atol=1e-9)


def test_normal_weights_are_not_rescaled(rng):
    # weight_scale() leaves weights in [2^-256, 2^256] alone: bit-identical results.
    scene = scenes.make_scene(rng, 20, distance="near", fov="wide", relative_noise=1e-3)
    p, d = scene.object_points, scene.image_points
    a = napose.solve(p, d)
    b = napose.solve(p, d, weights=np.ones(len(p)))
    np.testing.assert_array_equal(a.R, b.R)
    assert a.cost == b.cost
