"""napose.estimate / estimate_bearings: robust estimation with outliers (LO-MSAC, P3P inside).

Synthetic scenes: 1 px noise, outliers uniform over the image. Real scene: putative matches of
each COLMAP image's SIFT descriptors against those of the 3D points seen in the other images
(OpenCV's brute-force matcher with Lowe's ratio test), compared with the bundle-adjusted poses.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from scenes import random_rotation, rotation_angle

import napose
from napose.tools.datasets import colmap
from napose.tools.realdata import colmap_putative_matches_by_ratio

SCENE = Path(__file__).resolve().parents[2] / "data" / "maupertuis_colmap"
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
SIZE = (640.0, 480.0)


def pixel_scene(rng, n=200, outlier_ratio=0.5, planar=False, noise=1.0):
    """(object_points, pixels, R, t, is_outlier): points in a 2 x 2 x 2 box (z = 0 when planar)
    seen from 6 units, 1 px noise, a fraction replaced by uniform pixels."""
    R = random_rotation(rng, 0.3)
    t = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 6.0])
    p = rng.uniform(-1.0, 1.0, size=(n, 3))
    if planar:
        p[:, 2] = 0.0
    X = p @ R.T + t
    pixels = (X @ K.T)[:, :2] / X[:, 2:] + rng.normal(0.0, noise, size=(n, 2))
    is_outlier = rng.random(n) < outlier_ratio
    pixels[is_outlier] = rng.uniform((0.0, 0.0), SIZE, size=(int(is_outlier.sum()), 2))
    return p, pixels, R, t, is_outlier


@pytest.mark.parametrize("planar", [False, True], ids=["general", "planar"])
def test_pose_and_inlier_mask_through_half_outliers(rng, planar):
    for _ in range(5):
        p, pixels, R, t, is_outlier = pixel_scene(rng, planar=planar)
        r = napose.estimate(p, pixels, K)
        assert isinstance(r, napose.RobustResult) and isinstance(r, napose.PoseResult)
        assert r.success and r.status == "ok"
        assert rotation_angle(r.R, R) < np.radians(0.5)
        assert np.linalg.norm(r.t - t) < 0.02 * np.linalg.norm(t)
        mask = r.inlier_mask
        assert mask.shape == (len(p),) and mask.dtype == np.bool_
        assert not mask.flags.writeable
        assert r.num_inliers == int(mask.sum())
        # The mask is exactly the points within 4 px of the returned pose (in front of it).
        X = p @ r.R.T + r.t
        error = np.linalg.norm((X @ K.T)[:, :2] / X[:, 2:] - pixels, axis=1)
        np.testing.assert_array_equal(mask, (error < 4.0) & (X[:, 2] > 0))
        # ... and recovers the true inliers (1 px noise: |e| > 4 px for ~3e-4 of them).
        assert np.sum(mask & ~is_outlier) >= np.sum(~is_outlier) - 2
        assert np.sum(mask & is_outlier) <= 2
        assert 20 <= r.num_trials < 10000
        assert r.reprojection_rms < 2.0


def test_same_seed_same_answer(rng):
    p, pixels, _, _, _ = pixel_scene(rng, n=150, outlier_ratio=0.6)
    a = napose.estimate(p, pixels, K, seed=7)
    b = napose.estimate(p, pixels, K, seed=7)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.inlier_mask, b.inlier_mask)
    assert a.num_trials == b.num_trials
    c = napose.estimate(p, pixels, K, seed=8)
    assert c.success and rotation_angle(a.R, c.R) < np.radians(0.05)


def test_scores_find_the_pose_in_far_fewer_trials(rng):
    """PROSAC: with match scores that rank the inliers mostly first, 85 % outliers take a few
    dozen trials instead of thousands; the pose and the inliers are those of uniform sampling, and
    the same seed gives the same answer."""
    p, pixels, R, _, is_outlier = pixel_scene(rng, n=300, outlier_ratio=0.85)
    scores = np.where(is_outlier, rng.uniform(0.0, 0.7, 300), rng.uniform(0.4, 1.0, 300))
    plain = napose.estimate(p, pixels, K)
    a = napose.estimate(p, pixels, K, scores=scores)
    b = napose.estimate(p, pixels, K, scores=scores)
    assert plain.success and a.success
    assert plain.num_trials > 1000
    assert a.num_trials * 10 < plain.num_trials
    assert rotation_angle(a.R, R) < np.radians(0.5)
    assert rotation_angle(a.R, plain.R) < np.radians(0.05)
    assert abs(a.num_inliers - plain.num_inliers) <= 2
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.inlier_mask, b.inlier_mask)
    assert a.num_trials == b.num_trials
    # Only the order counts: a monotone map of the scores gives the same answer.
    c = napose.estimate(p, pixels, K, scores=3.0 * scores - 1.0)
    np.testing.assert_array_equal(a.R, c.R)
    assert a.num_trials == c.num_trials
    # Bearings and a camera with distortion take scores too.
    bearings = np.c_[(pixels - K[:2, 2]) / K[0, 0], np.ones(300)]
    r = napose.estimate_bearings(p, bearings, max_error_rad=4.0 / 800.0, scores=scores)
    assert r.success and r.num_trials * 10 < plain.num_trials
    camera = napose.Camera.from_K(K, [0.0, 0.0, 0.0, 0.0, 0.0])
    r = napose.estimate(p, pixels, camera, scores=scores)
    assert r.success and r.num_trials * 10 < plain.num_trials


def test_scores_are_checked(rng):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    bearings = np.c_[pixels, np.full(20, 800.0)]
    camera = napose.Camera.from_K(K, [0.1, 0.0, 0.0, 0.0, 0.0])
    calls = (
        lambda scores: napose.estimate(p, pixels, K, scores=scores),
        lambda scores: napose.estimate(p, pixels, camera, scores=scores),
        lambda scores: napose.estimate_bearings(p, bearings, scores=scores),
    )
    for call in calls:
        with pytest.raises(ValueError, match="^scores: has 19 entries but object_points has 20"):
            call(np.ones(19))
        with pytest.raises(ValueError, match="^scores: expected shape"):
            call(np.ones((20, 1)))
        for bad in (np.nan, np.inf, -np.inf):
            scores = np.ones(20)
            scores[3] = bad
            with pytest.raises(ValueError, match=r"^scores: contains NaN or Inf \(row 3\)"):
                call(scores)


def test_all_outliers_is_no_success(rng):
    p = rng.uniform(-1.0, 1.0, size=(100, 3))
    pixels = rng.uniform((0.0, 0.0), SIZE, size=(100, 2))
    r = napose.estimate(p, pixels, K)
    assert not r.success
    assert r.status == "too_few_points"
    assert r.num_inliers < 6
    assert r.num_trials == 10000


def test_fewer_than_three_points_is_a_value_error():
    p = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    with pytest.raises(ValueError, match="object_points: at least 3 points"):
        napose.estimate(p, np.zeros((2, 2)), K)
    with pytest.raises(ValueError, match="object_points: at least 3 points"):
        napose.estimate_bearings(p, p)


def test_threshold_is_in_pixels(rng):
    """A point 3 px off its true projection is an inlier at 4 px and an outlier at 2 px, whatever
    the focal length."""
    for f in (400.0, 2000.0):
        Kf = np.array([[f, 0.0, 320.0], [0.0, f, 240.0], [0.0, 0.0, 1.0]])
        p = rng.uniform(-1.0, 1.0, size=(60, 3))
        t = np.array([0.0, 0.0, 6.0])
        X = p + t
        pixels = (X @ Kf.T)[:, :2] / X[:, 2:]
        pixels[0] += 3.0 * np.array([0.6, 0.8])
        loose = napose.estimate(p, pixels, Kf, max_error_px=4.0)
        tight = napose.estimate(p, pixels, Kf, max_error_px=2.0)
        assert loose.success and tight.success
        assert loose.inlier_mask[0] and not tight.inlier_mask[0]
        assert loose.inlier_mask[1:].all() and tight.inlier_mask[1:].all()


def test_bearings_threshold_is_in_radians(rng):
    p, pixels, R, _, is_outlier = pixel_scene(rng, n=200, outlier_ratio=0.5)
    bearings = np.column_stack([(pixels - K[:2, 2]) / 800.0, np.ones(len(pixels))]) * 3.0
    r = napose.estimate_bearings(p, bearings, max_error_rad=4.0 / 800.0)
    assert r.success and rotation_angle(r.R, R) < np.radians(0.5)
    assert np.sum(r.inlier_mask != ~is_outlier) <= 4
    # The error is the chord between unit vectors: a bearing 3 mrad off is in at 4, out at 2 mrad.
    X = p @ r.R.T + r.t
    u = X / np.linalg.norm(X, axis=1, keepdims=True)
    axis = np.cross(u[0], [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    off = cv2.Rodrigues(3e-3 * axis)[0] @ u[0]
    bearings = u.copy()
    bearings[0] = off
    assert napose.estimate_bearings(p, bearings, max_error_rad=4e-3).inlier_mask[0]
    assert not napose.estimate_bearings(p, bearings, max_error_rad=2e-3).inlier_mask[0]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_error_px": 0.0}, "max_error_px"),
        ({"max_error_px": -1.0}, "max_error_px"),
        ({"max_error_px": float("nan")}, "max_error_px"),
        ({"confidence": 1.0}, "confidence"),
        ({"confidence": 0.0}, "confidence"),
        ({"min_trials": 0}, "min_trials"),
        ({"min_trials": 50, "max_trials": 10}, "max_trials"),
        ({"min_inliers": 2}, "min_inliers"),
        ({"max_nfa": 0.0}, "max_nfa"),
        ({"max_nfa": -1.0}, "max_nfa"),
        ({"max_nfa": float("nan")}, "max_nfa"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"refine": "yes"}, "refine"),
        ({"refine": "ML"}, "refine"),
        ({"refine": 1}, "refine"),
    ],
)
def test_options_are_checked(rng, kwargs, name):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    with pytest.raises(ValueError, match=f"^{name}:"):
        napose.estimate(p, pixels, K, **kwargs)


def test_bearings_options_are_checked(rng):
    p = rng.uniform(-1.0, 1.0, size=(10, 3)) + [0.0, 0.0, 5.0]
    with pytest.raises(ValueError, match="^max_error_rad:"):
        napose.estimate_bearings(p, p, max_error_rad=0.0)
    with pytest.raises(TypeError):
        napose.estimate_bearings(p, p, max_error_px=4.0)


def test_bad_input_is_a_value_error(rng):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    bad = pixels.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match=r"image_points: contains NaN or Inf \(row 3\)"):
        napose.estimate(p, bad, K)
    with pytest.raises(ValueError, match="^K:"):
        napose.estimate(p, pixels, np.eye(3) * [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="^camera:"):
        napose.estimate(p, pixels, None)
    with pytest.raises(ValueError, match="^weights: are all zero"):
        napose.estimate(p, pixels, K, weights=np.zeros(20))


def test_refine_none_returns_the_locally_optimized_pose(rng):
    p, pixels, R, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.5)
    r = napose.estimate(p, pixels, K, refine="none")
    assert r.success and rotation_angle(r.R, R) < np.radians(0.5)
    assert r.iterations == 0
    ml = napose.estimate(p, pixels, K)
    assert ml.iterations > 0 and rotation_angle(ml.R, r.R) > 0.0


def _pixel_cost(p, pixels, mask, R, t):
    X = p[mask] @ np.asarray(R).T + t
    return np.sum(((X @ K.T)[:, :2] / X[:, 2:] - pixels[mask]) ** 2)


@pytest.mark.parametrize("planar", [False, True], ids=["general", "planar"])
def test_default_is_the_maximum_likelihood_pose_on_its_inliers(rng, planar):
    """refine="ml" (the default): the pose minimizes the pixel reprojection error over its own
    inliers: no higher there than the object-space refinement's or the unrefined pose's, and
    napose.refine() from it does not move it. Its mask is the inliers of that pose."""
    for _ in range(5):
        p, pixels, R, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.5, planar=planar)
        ml = napose.estimate(p, pixels, K)
        object_space = napose.estimate(p, pixels, K, refine="object_space")
        none = napose.estimate(p, pixels, K, refine="none")
        assert ml.success and object_space.success and none.success
        assert rotation_angle(ml.R, R) < np.radians(0.5)
        mask = ml.inlier_mask
        cost = _pixel_cost(p, pixels, mask, ml.R, ml.t)
        assert cost <= _pixel_cost(p, pixels, mask, object_space.R, object_space.t) * (1 + 1e-12)
        assert cost <= _pixel_cost(p, pixels, mask, none.R, none.t) * (1 + 1e-12)
        assert ml.reprojection_rms == pytest.approx(np.sqrt(cost / mask.sum()), rel=1e-9)
        again = napose.refine(p, pixels, K, ml.R, ml.t, weights=mask.astype(float))
        assert again.success
        assert rotation_angle(again.R, ml.R) < 1e-9
        assert np.linalg.norm(again.t - ml.t) < 1e-9 * np.linalg.norm(ml.t)
        X = p @ ml.R.T + ml.t
        error = np.linalg.norm((X @ K.T)[:, :2] / X[:, 2:] - pixels, axis=1)
        np.testing.assert_array_equal(mask, (error < 4.0) & (X[:, 2] > 0))


def test_bearings_default_is_the_maximum_likelihood_pose_on_its_inliers(rng):
    p, pixels, R, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.5)
    bearings = np.column_stack([(pixels - K[:2, 2]) / 800.0, np.ones(len(pixels))])
    r = napose.estimate_bearings(p, bearings, max_error_rad=4.0 / 800.0)
    assert r.success and rotation_angle(r.R, R) < np.radians(0.5)
    weights = r.inlier_mask.astype(float)
    again = napose.refine_bearings(p, bearings, r.R, r.t, weights=weights)
    assert again.success
    assert rotation_angle(again.R, r.R) < 1e-9
    assert np.linalg.norm(again.t - r.t) < 1e-9 * np.linalg.norm(r.t)
    object_space = napose.estimate_bearings(
        p, bearings, max_error_rad=4.0 / 800.0, refine="object_space"
    )
    assert object_space.success

    def tangent_cost(R_, t_):
        """sum tan^2 of the angles between b_i and X_i over the inliers: refine_bearings()'s
        squared tangent-plane residuals."""
        X = p[r.inlier_mask] @ np.asarray(R_).T + t_
        b = bearings[r.inlier_mask] / np.linalg.norm(bearings[r.inlier_mask], axis=1)[:, None]
        along = np.sum(b * X, axis=1)
        return np.sum(np.sum(X**2, axis=1) / along**2 - 1.0)

    assert tangent_cost(r.R, r.t) == pytest.approx(again.cost, rel=1e-6)
    assert tangent_cost(r.R, r.t) <= tangent_cost(object_space.R, object_space.t) * (1 + 1e-12)


def test_refine_is_checked_in_the_core(rng):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    defaults = ("squared", 1.0, 100, None)
    with pytest.raises(
        ValueError,
        match=r"^refine: unknown refinement 'yes' \(expected one of none, object_space, ml\)$",
    ):
        napose._core.estimate(
            p, pixels, K, None, 4.0, 0.9999, 20, 10000, 6, 0.01, 0, "yes", defaults
        )
    with pytest.raises(ValueError, match="^refine:"):
        napose._core.estimate_bearings(
            p, p, None, 4e-3, 0.9999, 20, 10000, 6, 0.01, 0, "", defaults
        )
    with pytest.raises(ValueError, match="^refine: must be a str, got True$"):
        napose._core.estimate(
            p, pixels, K, None, 4.0, 0.9999, 20, 10000, 6, 0.01, 0, True, defaults
        )
    assert napose.REFINEMENTS == ("none", "object_space", "ml")


@pytest.mark.parametrize("refine", [True, False, None, "yes", "ML"])
def test_refine_is_one_of_the_refinements(rng, refine):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    with pytest.raises(ValueError, match="^refine: "):
        napose.estimate(p, pixels, K, refine=refine)
    with pytest.raises(ValueError, match="^refine: "):
        napose.estimate_bearings(p, p, refine=refine)
    with pytest.raises(ValueError, match="^refine: "):
        napose.solve(p, pixels, K, refine=refine)
    with pytest.raises(ValueError, match="^refine: "):
        napose.solve_bearings(p, p, refine=refine)
    with pytest.raises(ValueError, match="^refine: unknown refinement 'object_space'"):
        napose.solve(p, pixels, K, refine="object_space")


def test_refine_options_reach_the_final_refinement(rng):
    """refine_options tunes the final maximum-likelihood refinement: max_iterations=1 stops it
    after one step where the default takes more; a robust loss is another optimum on the same
    inliers; unknown keys and bad values are errors that name them."""
    p, pixels, _, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.3)
    default = napose.estimate(p, pixels, K)
    one = napose.estimate(p, pixels, K, refine_options={"max_iterations": 1})
    assert default.iterations > 1 and one.iterations == 1
    assert one.status == "not_converged"
    huber = napose.estimate(
        p, pixels, K, refine_options={"loss": "huber", "loss_scale_px": 0.5, "max_iterations": 50}
    )
    assert huber.success and rotation_angle(huber.R, default.R) > 0.0
    same = napose.estimate(p, pixels, K, refine_options={"loss": "squared"})
    np.testing.assert_array_equal(same.R, default.R)
    bearings = np.column_stack([(pixels - K[:2, 2]) / 800.0, np.ones(len(pixels))])
    one_b = napose.estimate_bearings(
        p, bearings, max_error_rad=4.0 / 800.0, refine_options={"max_iterations": 1}
    )
    assert one_b.iterations == 1
    for options, message in (
        ({"max_iterations": 0}, r"^refine_options\['max_iterations'\]: must be >= 1 \(got 0\)$"),
        ({"loss_scale_px": -1.0}, r"^refine_options\['loss_scale_px'\]: must be"),
        ({"loss": "l1"}, r"^refine_options\['loss'\]: unknown loss 'l1'"),
        ({"sigma_px": 0.0}, r"^refine_options\['sigma_px'\]: must be a finite number > 0"),
        ({"sigma": 1.0}, r"^refine_options: unknown key 'sigma' \(expected one of loss, "),
        ([("loss", "huber")], "^refine_options: must be a dict"),
    ):
        with pytest.raises(ValueError, match=message):
            napose.estimate(p, pixels, K, refine_options=options)
    with pytest.raises(ValueError, match="^refine_options: unknown key 'loss_scale_px'"):
        napose.estimate_bearings(p, bearings, refine_options={"loss_scale_px": 1.0})
    with pytest.raises(ValueError, match="^covariance: must be True or False, got 1$"):
        napose.estimate(p, pixels, K, covariance=1)


def test_covariance_is_the_maximum_likelihood_pose_on_the_inliers(rng):
    """covariance=True: napose.refine() on the inliers of the default estimate, with the covariance;
    its pixel cost over those inliers is no higher than the estimate's (which is already their
    minimum: the pose hardly moves), and the estimate (mask, trials) is its start."""
    for planar in (False, True):
        p, pixels, R, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.5, planar=planar)
        robust = napose.estimate(p, pixels, K)
        ml = napose.estimate(p, pixels, K, covariance=True)
        assert isinstance(ml, napose.RefineResult) and ml.success
        assert isinstance(ml.start, napose.RobustResult)
        np.testing.assert_array_equal(ml.start.inlier_mask, robust.inlier_mask)
        mask = robust.inlier_mask

        def cost(R_, t_):
            X = p[mask] @ np.asarray(R_).T + t_
            return np.sum(((X @ K.T)[:, :2] / X[:, 2:] - pixels[mask]) ** 2)

        assert cost(ml.R, ml.t) <= cost(robust.R, robust.t) * (1 + 1e-12)
        assert rotation_angle(ml.R, robust.R) < 1e-9
        assert rotation_angle(ml.R, R) < np.radians(0.5)
        assert ml.dof == 2 * int(mask.sum()) - 6
        assert np.isfinite(ml.covariance).all()
    with pytest.raises(ValueError, match="^refine:"):
        napose.estimate(p, pixels, K, refine="yes")


def _distorting_camera(model, k2=0.1):
    """A radtan camera (with k2 = 0 its distortion folds 0.81 rad off the axis) or a fisheye."""
    if model == "radtan":
        return napose.Camera(
            800.0, 800.0, 320.0, 240.0, dist=[-0.3, k2, 1e-3, -1e-3, 0.0], model="radtan"
        )
    return napose.Camera(
        300.0, 300.0, 640.0, 512.0, dist=[0.03, -0.008, 0.0012, -0.0001], model="fisheye"
    )


def _distorted_scene(rng, camera, n, extent, noise):
    """(p, pixels, R): n camera-frame points in a box of half-sizes `extent` about (0, 0, 3), seen
    from a random rotation, their pixels with `noise` px of noise."""
    R = random_rotation(rng, 0.3)
    t = np.array([0.0, 0.0, 3.0])
    X = rng.uniform(-1.0, 1.0, size=(n, 3)) * extent + t
    p = (X - t) @ R
    return p, camera.project(X) + rng.normal(0.0, noise, size=(n, 2)), R


@pytest.mark.parametrize("model", ["radtan", "fisheye"])
def test_camera_with_distortion(rng, model):
    camera = _distorting_camera(model)
    # Points all around the optical axis, within 60 degrees of it.
    p, pixels, R = _distorted_scene(rng, camera, 300, [3.0, 2.0, 0.5], 1.0)
    is_outlier = rng.random(300) < 0.5
    low, high = pixels.min(axis=0), pixels.max(axis=0)
    pixels[is_outlier] = rng.uniform(low, high, size=(int(is_outlier.sum()), 2))
    r = napose.estimate(p, pixels, camera, max_error_px=4.0)
    assert r.success and rotation_angle(r.R, R) < np.radians(0.5)
    assert np.sum(r.inlier_mask != ~is_outlier) <= 6
    # reprojection_rms is through the camera model, in pixels, over the inliers.
    Xr = p[r.inlier_mask] @ r.R.T + r.t
    rms = np.sqrt(np.mean(np.sum((camera.project(Xr) - pixels[r.inlier_mask]) ** 2, axis=1)))
    assert r.reprojection_rms == pytest.approx(rms, rel=1e-9)
    assert r.reprojection_rms < 2.0


@pytest.mark.parametrize("model", ["radtan", "fisheye"])
@pytest.mark.parametrize(
    "refine, covariance",
    [("ml", False), ("ml", True), ("object_space", False), ("none", False)],
)
def test_pixels_the_camera_cannot_unproject_are_outliers(rng, model, refine, covariance):
    # Issue 13, item 4: a wrong match at an absurd pixel, outside the camera's valid range, is an
    # outlier of the robust estimate (not a ValueError for the whole call), counted in
    # num_unprojectable; solve() still names its row.
    camera = _distorting_camera(model, k2=0.0)  # radtan: far pixels are out of its range
    p, pixels, R = _distorted_scene(rng, camera, 60, [1.5, 1.0, 0.5], 0.5)
    pixels[:10] = rng.uniform(pixels.min(axis=0), pixels.max(axis=0), size=(10, 2))
    bad = [3, 17, 41]
    pixels[bad] = [[1e9, -1e9], [-3e12, 2e12], [1e300, 1e300]]
    assert not camera.unproject(pixels, return_mask=True)[1][bad].any()
    r = napose.estimate(p, pixels, camera, refine=refine, covariance=covariance)
    robust = r.start if covariance else r
    assert r.success and rotation_angle(r.R, R) < np.radians(0.5)
    assert robust.num_unprojectable == len(bad)
    assert not robust.inlier_mask[bad].any()
    assert robust.inlier_mask[10:].sum() >= 45
    assert np.isfinite(r.reprojection_rms) and r.reprojection_rms < 2.0
    assert "num_unprojectable=3" in repr(robust)
    with pytest.raises(ValueError, match=r"^image_points: cannot be unprojected.*\(row 3\)"):
        napose.solve(p, pixels, camera)
    weights = np.ones(60)
    weights[bad] = 0.0
    assert napose.estimate(p, pixels, camera, weights=weights).num_unprojectable == len(bad)


def test_num_unprojectable_is_zero_without_distortion(rng):
    p, pixels, _, _, _ = pixel_scene(rng, n=50, outlier_ratio=0.2)
    for camera in (K, napose.Camera.from_K(K)):
        assert napose.estimate(p, pixels, camera).num_unprojectable == 0
    assert napose.estimate_bearings(p, p + [0.0, 0.0, 6.0]).num_unprojectable == 0


# ----------------------------------------------------------------------------------------------
# The real COLMAP scene
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def colmap_matches_by_ratio():
    return colmap_putative_matches_by_ratio(SCENE, (0.8, 0.95))


@pytest.fixture(scope="module")
def colmap_matches(colmap_matches_by_ratio):
    return colmap_matches_by_ratio[0.8]


def test_colmap_matches_by_ratio_are_those_of_each_ratio(colmap_matches_by_ratio):
    """One descriptor search serves every ratio: the matches at 0.8 are among those at 0.95, and
    each score is 1 - the match's distance ratio, so above 1 - the ratio of its row."""
    for tight, loose in zip(
        colmap_matches_by_ratio[0.8], colmap_matches_by_ratio[0.95], strict=True
    ):
        assert tight.image is loose.image
        assert len(loose.pixels) > len(tight.pixels)
        pairs = {(tuple(u), tuple(p)) for u, p in zip(loose.pixels, loose.object_points)}
        assert all((tuple(u), tuple(p)) in pairs for u, p in zip(tight.pixels, tight.object_points))
        assert np.all(tight.scores > 1.0 - 0.8) and np.all(tight.scores <= 1.0)
        assert np.all(loose.scores > 1.0 - 0.95)
        assert np.any(loose.scores < 1.0 - 0.8)
        assert loose.is_correct.mean() < tight.is_correct.mean()


def test_colmap_scores_speed_up_the_loose_matches(colmap_matches_by_ratio):
    """At ratio 0.95 (about half the matches unconfirmed), PROSAC with 1 - ratio as the scores
    registers every image as uniform sampling does, in fewer trials. Measured (seed 0): 57 to 128
    trials without scores, 20 (min_trials) with them, the same inlier counts."""
    model = colmap.read_model(SCENE / "sparse")
    for match in colmap_matches_by_ratio[0.95]:
        assert match.is_correct.mean() < 0.6
        K_image = model.camera(match.image).intrinsic_matrix()
        plain = napose.estimate(match.object_points, match.pixels, K_image)
        scored = napose.estimate(match.object_points, match.pixels, K_image, scores=match.scores)
        assert plain.success and scored.success
        assert np.degrees(rotation_angle(scored.R, match.image.R)) < COLMAP_ROTATION_BOUND_DEG
        assert abs(scored.num_inliers - plain.num_inliers) <= 2
        assert scored.num_trials * 2 < plain.num_trials


# Measured (napose.estimate, seed 0, 4 px, the default maximum-likelihood final refinement; the
# matches hold 3 to 7 % wrong ones): rotation differences to the bundle-adjusted poses of 0.0020
# to 0.0044 deg over the four images, translation differences of 1.3e-4 to 1.9e-4 |t|, every
# confirmed match an inlier, the same with 1x and 3x as many random matches added (about 50 and
# 76 % outliers). refine="object_space" gave 0.0032 to 0.0090 deg and 1.2e-4 to 5.8e-4 |t|. The
# bounds leave a factor 4.5 or more.
COLMAP_ROTATION_BOUND_DEG = 0.02
COLMAP_TRANSLATION_BOUND = 1e-3  # relative to |t|


@pytest.mark.parametrize(
    "extra_outliers", [0.0, 1.0, 3.0], ids=["matches", "matches+1x-random", "matches+3x-random"]
)
def test_colmap_poses_from_putative_matches(colmap_matches, extra_outliers):
    model = colmap.read_model(SCENE / "sparse")
    rng = np.random.default_rng(1)
    assert len(colmap_matches) == len(model.images) == 4
    for match in colmap_matches:
        image, pixels, object_points, is_correct = (
            match.image,
            match.pixels,
            match.object_points,
            match.is_correct,
        )
        assert 0.3 < is_correct.mean() < 1.0  # real outliers among the matches
        camera = model.camera(image)
        if extra_outliers:
            m = int(extra_outliers * len(pixels))
            pixels = np.vstack([pixels, rng.uniform((0, 0), (camera.width, camera.height), (m, 2))])
            object_points = np.vstack(
                [object_points, object_points[rng.integers(0, len(object_points), m)]]
            )
        r = napose.estimate(object_points, pixels, camera.intrinsic_matrix(), max_error_px=4.0)
        assert r.success
        assert np.degrees(rotation_angle(r.R, image.R)) < COLMAP_ROTATION_BOUND_DEG
        assert np.linalg.norm(r.t - image.t) < COLMAP_TRANSLATION_BOUND * np.linalg.norm(image.t)
        # Nearly every match that COLMAP's tracks confirm is an inlier.
        confirmed = r.inlier_mask[: len(is_correct)] & is_correct
        assert confirmed.sum() >= 0.99 * is_correct.sum()


def test_bench_robust_command_writes_json_and_markdown(tmp_path):
    """`napose bench robust` on one tiny cell: the JSON and the report are written (no timing is
    checked)."""
    from napose.tools import cli

    json_path, markdown_path = tmp_path / "robust.json", tmp_path / "robust.md"
    code = cli.main(
        [
            "bench",
            "robust",
            "--sizes",
            "50",
            "--ratios",
            "0.5",
            "--scenes",
            "2",
            "--methods",
            "napose",
            "poselib",
            "--false-success-scenes",
            "2",
            "--real-ratios",
            "0.7",
            "--false-success-sizes",
            "50",
            "--json",
            str(json_path),
            "--markdown",
            str(markdown_path),
        ]
    )
    assert code == 0
    import json

    report = json.loads(json_path.read_text())
    assert report["command"].startswith("napose bench robust --sizes 50 --ratios 0.5 --scenes 2")
    assert {cell["method"] for cell in report["cells"]} == {"napose", "poselib"}
    assert len(report["cells"]) == 4  # 2 methods x (general, planar)
    assert all(cell["success_rate"] == 1.0 for cell in report["cells"] if not cell["planar"])
    assert [(row["outlier_ratio"], row["min_inliers"]) for row in report["false_success"]] == [
        (ratio, k) for ratio in (1.0, 0.95, 0.9) for k in (4, 5, 6)
    ]
    assert all(
        list(row["true_success_rate"]) == ["inf", "1.0", "0.01"]
        and set(row["true_success_rate"].values()) == {0.0}
        for row in report["false_success"]
        if row["outlier_ratio"] == 1.0
    )
    # The real data at ratio 0.7: every image registered by both methods, the clean matches.
    assert [(row["ratio"], row["method"]) for row in report["real_data"]] == [
        (0.7, "napose"),
        (0.7, "poselib"),
    ]
    assert all(row["success_rate"] == 1.0 for row in report["real_data"])
    markdown = markdown_path.read_text()
    assert "| general | 50 | 50 | napose |" in markdown
    assert "## False successes: min_inliers and the significance test" in markdown
    assert "| 50 | 100 | 6 |" in markdown


def test_not_significant_is_a_status():
    assert "not_significant" in napose.STATUSES


def test_dense_pure_outliers_are_not_significant(rng):
    """2000 random matches: the best hypothesis gathers 6 or more inliers by chance (a fixed
    min_inliers 6 claimed a pose in 97 % of such scenes), which the significance test refuses."""
    p = rng.uniform(-1.0, 1.0, size=(2000, 3))
    pixels = rng.uniform((0.0, 0.0), SIZE, size=(2000, 2))
    r = napose.estimate(p, pixels, K)
    assert not r.success
    assert r.num_inliers >= 6
    assert r.status == "not_significant"
    assert r.log10_nfa > np.log10(0.01)


def _sparse_inliers(rng, n, inliers):
    """A scene of n points with 1 px noise of which only the first `inliers` keep their pixels."""
    p, pixels, R, t, _ = pixel_scene(rng, n=n, outlier_ratio=0.0)
    pixels[inliers:] = rng.uniform((0.0, 0.0), SIZE, size=(n - inliers, 2))
    return p, pixels, R


def test_a_pose_at_90_percent_outliers_is_significant(rng):
    """7 inliers among 70 matches: found, and significant far below max_nfa 0.01."""
    p, pixels, R = _sparse_inliers(rng, 70, 7)
    r = napose.estimate(p, pixels, K)
    assert r.success, r
    assert rotation_angle(r.R, R) < np.radians(1.0)
    assert np.asarray(r.inlier_mask)[:7].sum() >= 6
    assert r.log10_nfa < -3.0
    b = napose.estimate_bearings(
        p, np.c_[pixels, np.ones(70)] @ np.linalg.inv(K).T, max_error_rad=4e-3 / 0.8
    )
    assert b.success, b
    assert rotation_angle(b.R, R) < np.radians(1.0)


def test_max_nfa_decides_success(rng):
    """The same estimate is a success or not by max_nfa alone: log10_nfa does not depend on it."""
    p, pixels, _ = _sparse_inliers(rng, 70, 7)
    r = napose.estimate(p, pixels, K)
    strict = napose.estimate(p, pixels, K, max_nfa=10.0 ** (r.log10_nfa - 0.5))
    assert strict.status == "not_significant" and strict.log10_nfa == r.log10_nfa
    np.testing.assert_array_equal(strict.inlier_mask, r.inlier_mask)
    loose = napose.estimate(p, pixels, K, max_nfa=float("inf"))
    assert loose.success and loose.log10_nfa == r.log10_nfa


def test_log10_nfa_is_pickled_and_shown(rng):
    import pickle

    p, pixels, _, _, _ = pixel_scene(rng, n=100, outlier_ratio=0.3)
    r = napose.estimate(p, pixels, K)
    assert r.success and r.log10_nfa < -50.0
    assert pickle.loads(pickle.dumps(r)).log10_nfa == r.log10_nfa
    assert f"log10_nfa={r.log10_nfa:f}" in repr(r)


def _exact_gravity(R, up_world=(0.0, 0.0, 1.0)):
    """gravity_cam of the pose R for the world's up: -R up_world (any length is allowed)."""
    up = np.asarray(up_world, dtype=float)
    return -2.5 * (R @ (up / np.linalg.norm(up)))


def _prior_error(R, gravity_cam, up_world=(0.0, 0.0, 1.0)):
    up = np.asarray(up_world, dtype=float)
    return np.linalg.norm(R @ (up / np.linalg.norm(up)) + gravity_cam / np.linalg.norm(gravity_cam))


@pytest.mark.parametrize("outlier_ratio", [0.5, 0.7, 0.9])
@pytest.mark.parametrize("refine", ["ml", "object_space", "none"])
def test_gravity_prior_finds_the_pose_and_holds(rng, outlier_ratio, refine):
    """With the exact gravity, 2-point samples (up2p) find the pose through 50-90 % outliers, and
    every pose returned holds the prior to 1e-9."""
    for planar in (False, True):
        p, pixels, R, t, is_outlier = pixel_scene(
            rng, n=300, outlier_ratio=outlier_ratio, planar=planar
        )
        up = rng.normal(size=3)
        g = _exact_gravity(R, up)
        r = napose.estimate(p, pixels, K, gravity_cam=g, up_world=up, refine=refine)
        assert r.success and r.method == "upright"
        assert _prior_error(r.R, g, up) < 1e-9
        assert rotation_angle(r.R, R) < np.radians(0.5)
        assert np.linalg.norm(r.t - t) < 0.02 * np.linalg.norm(t)
        assert np.sum(r.inlier_mask & ~is_outlier) >= np.sum(~is_outlier) - 2
        assert np.sum(r.inlier_mask & is_outlier) <= 2


def test_gravity_prior_object_space_is_solve_upright_on_the_inliers(rng):
    p, pixels, R, _, _ = pixel_scene(rng, n=300, outlier_ratio=0.6)
    g = _exact_gravity(R)
    r = napose.estimate(p, pixels, K, gravity_cam=g, refine="object_space")
    weights = r.inlier_mask.astype(float)
    closed = napose.solve_upright(p, pixels, K, g, weights=weights)
    assert rotation_angle(r.R, closed.R) < 1e-9
    np.testing.assert_allclose(r.t, closed.t, rtol=1e-9, atol=1e-12)


def test_gravity_prior_needs_fewer_trials_at_80_percent_outliers(rng):
    """A sample of 2 is all inliers with probability eps^2 rather than eps^3: at 80 % outliers the
    stopping rule asks for about a fifth of the trials."""
    with_prior = without = 0
    for _ in range(5):
        p, pixels, R, _, _ = pixel_scene(rng, n=300, outlier_ratio=0.8)
        free = napose.estimate(p, pixels, K, refine="object_space")
        r = napose.estimate(p, pixels, K, gravity_cam=_exact_gravity(R), refine="object_space")
        assert free.success and r.success
        without += free.num_trials
        with_prior += r.num_trials
    assert 2 * with_prior < without


def test_gravity_prior_same_seed_same_answer(rng):
    p, pixels, R, _, _ = pixel_scene(rng, n=200, outlier_ratio=0.7)
    g = _exact_gravity(R)
    scores = rng.random(200)
    for kwargs in ({}, {"scores": scores}):
        a = napose.estimate(p, pixels, K, gravity_cam=g, refine="none", seed=3, **kwargs)
        b = napose.estimate(p, pixels, K, gravity_cam=g, refine="none", seed=3, **kwargs)
        np.testing.assert_array_equal(a.R, b.R)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.inlier_mask, b.inlier_mask)
        assert a.num_trials == b.num_trials


def test_gravity_prior_with_bearings_and_a_camera(rng):
    p, pixels, R, _, is_outlier = pixel_scene(rng, n=300, outlier_ratio=0.7)
    g = _exact_gravity(R)
    bearings = np.column_stack([(pixels - K[:2, 2]) / 800.0, np.ones(len(pixels))])
    for refine in ("ml", "object_space"):
        r = napose.estimate_bearings(
            p, bearings, max_error_rad=4.0 / 800.0, gravity_cam=g, refine=refine
        )
        assert r.success and _prior_error(r.R, g) < 1e-9
        assert rotation_angle(r.R, R) < np.radians(0.5)
    for model, refine in (("radtan", "ml"), ("fisheye", "ml"), ("radtan", "object_space")):
        camera = _distorting_camera(model)
        p, pixels, R = _distorted_scene(rng, camera, 300, [3.0, 2.0, 0.5], 1.0)
        is_outlier = rng.random(300) < 0.7
        low, high = pixels.min(axis=0), pixels.max(axis=0)
        pixels[is_outlier] = rng.uniform(low, high, size=(int(is_outlier.sum()), 2))
        g = _exact_gravity(R, (1.0, 0.0, 0.0))
        r = napose.estimate(
            p, pixels, camera, gravity_cam=g, up_world=(1.0, 0.0, 0.0), refine=refine
        )
        assert r.success and _prior_error(r.R, g, (1.0, 0.0, 0.0)) < 1e-9
        assert rotation_angle(r.R, R) < np.radians(0.5)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"gravity_cam": (0.0, 0.0, 0.0)}, "gravity_cam"),
        ({"gravity_cam": (0.0, np.nan, 1.0)}, "gravity_cam"),
        ({"gravity_cam": (0.0, 1.0)}, "gravity_cam"),
        ({"gravity_cam": (0.0, 1.0, 0.0), "up_world": (0.0, 0.0, 0.0)}, "up_world"),
        ({"gravity_cam": (0.0, 1.0, 0.0), "up_world": (np.inf, 0.0, 0.0)}, "up_world"),
        ({"up_world": (0.0, 0.0, 1.0)}, "up_world"),
        ({"gravity_cam": (0.0, 1.0, 0.0), "covariance": True}, "covariance"),
    ],
)
def test_gravity_prior_is_checked(rng, kwargs, name):
    p, pixels, _, _, _ = pixel_scene(rng, n=20, outlier_ratio=0.0)
    with pytest.raises(ValueError, match=f"^{name}:"):
        napose.estimate(p, pixels, K, **kwargs)
    bearings = np.column_stack([pixels, np.ones(20)])
    with pytest.raises(ValueError, match=f"^{name}:"):
        napose.estimate_bearings(p, bearings, **kwargs)


def test_gravity_prior_ml_is_the_maximum_likelihood_pose_that_holds_it(rng):
    """refine="ml" (the default) with the prior: no turn about the camera's up nor shift of t
    lowers the pixel cost on its inliers, which is no higher than object_space's on them."""
    for planar in (False, True):
        p, pixels, R, _, _ = pixel_scene(rng, n=300, outlier_ratio=0.6, planar=planar)
        g = _exact_gravity(R)
        r = napose.estimate(p, pixels, K, gravity_cam=g)
        assert r.success and r.method == "upright" and _prior_error(r.R, g) < 1e-9
        mask = r.inlier_mask
        cost = _pixel_cost(p, pixels, mask, r.R, r.t)
        up = -g / np.linalg.norm(g)
        for step in (-1e-5, 1e-5):
            turned = cv2.Rodrigues(step * up)[0] @ r.R
            assert cost <= _pixel_cost(p, pixels, mask, turned, r.t)
            for k in range(3):
                shifted = r.t + step * np.linalg.norm(r.t) * np.eye(3)[k]
                assert cost <= _pixel_cost(p, pixels, mask, r.R, shifted)
        o = napose.estimate(p, pixels, K, gravity_cam=g, refine="object_space")
        assert cost <= _pixel_cost(p, pixels, mask, o.R, o.t) * (1.0 + 1e-12)
