"""Results and cameras pickle and copy (issue 13, item 3): every field is equal after
pickle.dumps / loads, copy.copy and copy.deepcopy, and a multiprocessing.Pool can return them."""

from __future__ import annotations

import copy
import multiprocessing
import pickle

import numpy as np
import pytest

import napose

K = np.array([[800.0, 0.0, 320.0], [0.0, 780.0, 240.0], [0.0, 0.0, 1.0]])
RESULTS = (napose.PoseResult, napose.RobustResult, napose.RefineResult, napose.FocalResult)


def _scene(n=30, outliers=5, planar=False, seed=3):
    """Points seen from 6 units (a plane tilted by 0.5 rad seen from 15, which has a mirror pose),
    0.5 px noise, the first `outliers` pixels replaced by uniform ones."""
    rng = np.random.default_rng(seed)
    object_points = rng.uniform(-1.0, 1.0, (n, 3))
    if planar:
        object_points[:, 2] = 0.0
        c, s = np.cos(0.5), np.sin(0.5)
        R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    else:
        R = np.array([[0.936, -0.275, 0.218], [0.290, 0.956, -0.044], [-0.196, 0.105, 0.975]])
        R = np.linalg.svd(R)[0] @ np.linalg.svd(R)[2]
    X = object_points @ R.T + [0.1, -0.2, 15.0 if planar else 6.0]
    pixels = X[:, :2] / X[:, 2:] * [800.0, 780.0] + [320.0, 240.0]
    pixels += rng.normal(0.0, 0.5, pixels.shape)
    pixels[:outliers] = rng.uniform(0.0, 640.0, (outliers, 2))
    return object_points, pixels, R


def _results():
    P, u, R = _scene()
    P_inliers, u_inliers = P[5:], u[5:]
    fisheye = napose.Camera(
        400.0, 400.0, 320.0, 240.0, dist=[0.01, -0.002, 0.0, 0.0], model="fisheye"
    )
    planar_P, planar_u, _ = _scene(outliers=0, planar=True)
    solved = napose.solve(P_inliers, u_inliers, K)
    return {
        "solve": solved,
        "solve_planar_alternatives": napose.solve(planar_P, planar_u, K, method="perspective+iter"),
        "solve_fisheye": napose.solve(
            P_inliers, fisheye.project(P_inliers @ R.T + [0, 0, 6.0]), fisheye
        ),
        "solve_bearings": napose.solve_bearings(P_inliers, P_inliers @ R.T + [0, 0, 6.0]),
        "estimate": napose.estimate(P, u, K),
        "estimate_ml": napose.estimate(P, u, K, covariance=True),
        "refine": napose.refine(P_inliers, u_inliers, K, solved.R, solved.t),
        "solve_ml": napose.solve(P_inliers, u_inliers, K, refine="ml"),
        "solve_focal": napose.solve_focal(P_inliers, u_inliers, principal_point=[320.0, 240.0]),
        "refine_focal_radial": napose.refine_focal(
            P_inliers,
            u_inliers,
            solved.R,
            solved.t,
            790.0,
            principal_point=[320.0, 240.0],
            refine_radial=True,
        ),
    }


def _fields(result) -> list[str]:
    return [
        name
        for name in dir(result)
        if not name.startswith("_") and not callable(getattr(result, name))
    ]


def assert_same(a, b):
    """Every field of result a equals that of result b (NaN equal to NaN), recursively."""
    assert type(a) is type(b)
    if a is None:
        return
    if isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
        return
    if isinstance(a, RESULTS):
        assert _fields(a) == _fields(b)
        for name in _fields(a):
            assert_same(getattr(a, name), getattr(b, name))
        return
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)
        assert not b.flags.writeable
        return
    assert a == b or (a != a and b != b), (a, b)


RESULT_CASES = _results()


@pytest.mark.parametrize("name", list(RESULT_CASES))
def test_results_pickle_and_copy(name):
    result = RESULT_CASES[name]
    clones = [
        pickle.loads(pickle.dumps(result, protocol=protocol))
        for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1)
    ]
    for clone in [*clones, copy.copy(result), copy.deepcopy(result)]:
        assert clone is not result
        assert_same(result, clone)
    assert repr(pickle.loads(pickle.dumps(result))) == repr(result)


def test_cases_cover_nested_results():
    assert RESULT_CASES["solve_planar_alternatives"].alternatives
    assert isinstance(RESULT_CASES["estimate_ml"].start, napose.RobustResult)
    assert isinstance(RESULT_CASES["solve_ml"].start, napose.PoseResult)
    assert RESULT_CASES["refine"].start is None
    assert RESULT_CASES["estimate"].num_inliers >= 20


def test_robust_result_mask_is_its_own():
    result = RESULT_CASES["estimate"]
    clone = pickle.loads(pickle.dumps(result))
    assert clone.inlier_mask.dtype == np.bool_
    assert not np.shares_memory(clone.inlier_mask, result.inlier_mask)


def test_pool_returns_results():
    P, u, _ = _scene()
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        results = pool.starmap(napose.estimate, [(P, u, K)] * 2)
    expected = napose.estimate(P, u, K)
    for result in results:
        assert_same(expected, result)


def test_camera_eq_and_hash():
    a = napose.Camera(500.0, 510.0, 320.0, 240.0, dist=[0.1, -0.05, 0.001, 0.002], model="radtan")
    b = napose.Camera.from_K(a.K, dist=a.dist, model="radtan")
    assert a == b and not a != b and hash(a) == hash(b)
    assert a == pickle.loads(pickle.dumps(a)) == copy.deepcopy(a)
    assert a != napose.Camera(
        500.0, 510.0, 320.0, 240.0, dist=[0.1, -0.05, 0.001, 0.0021], model="radtan"
    )
    assert a != napose.Camera(500.0, 510.0, 320.0, 240.0)
    fisheye = napose.Camera(
        500.0, 510.0, 320.0, 240.0, dist=[0.1, -0.05, 0.001, 0.002], model="fisheye"
    )
    assert a != fisheye and len({a, b, fisheye}) == 2
    assert a != "camera" and a != None  # noqa: E711
