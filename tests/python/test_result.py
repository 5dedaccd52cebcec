"""PoseResult: field types and shapes, what each field means (checked against direct computations
in the test), read-only-ness, and determinism."""

from __future__ import annotations

import gc

import cv2
import numpy as np
import pytest
import scenes

import napose


def _noisy(rng, n=20, weights=True):
    return scenes.make_scene(
        rng, n, distance="near", fov="wide", relative_noise=2e-3, weights=weights
    )


def test_public_names():
    assert set(napose.METHODS) == set(scenes.ALL_METHODS)
    assert set(napose.STATUSES) == set(scenes.STATUSES)
    assert isinstance(napose.__version__, str) and napose.__version__


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_field_types_and_shapes(rng, method):
    scene = _noisy(rng)
    res = napose.solve(
        scene.object_points, scene.image_points, weights=scene.weights, method=method
    )
    assert isinstance(res, napose.PoseResult)
    for name, shape in (("R", (3, 3)), ("t", (3,)), ("rvec", (3,))):
        value = getattr(res, name)
        assert isinstance(value, np.ndarray), name
        assert value.shape == shape, name
        assert value.dtype == np.float64, name
    assert type(res.success) is bool
    assert isinstance(res.status, str) and res.status in scenes.STATUSES
    assert res.success == (res.status == "ok")
    assert res.method == method
    assert type(res.iterations) is int and type(res.total_iterations) is int
    assert isinstance(res.cost, float) and isinstance(res.reprojection_rms, float)
    assert res.success


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_R_is_a_rotation(rng, method):
    for _ in range(30):
        scene = scenes.make_scene(
            rng, int(rng.integers(6, 40)), distance="near", fov="wide", relative_noise=1e-2
        )
        res = napose.solve(scene.object_points, scene.image_points, method=method)
        R = np.asarray(res.R)
        np.testing.assert_allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    "angle",
    [0.0, 1e-12, 1e-7, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-7, np.pi],
)
def test_rvec_is_rodrigues_of_R(rng, angle):
    """rvec is OpenCV's Rodrigues vector of R, also at the delicate angles 0 and pi (where the
    sign of the axis is free: there exp(rvec) = R and |rvec| = pi are checked)."""
    for _ in range(5):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        scene = scenes.make_scene(
            rng, 12, distance="near", fov="wide", R=scenes.exp_so3(angle * axis)
        )
        res = napose.solve(scene.object_points, scene.image_points)
        R = np.array(res.R)
        rvec = np.array(res.rvec)
        np.testing.assert_allclose(scenes.exp_so3(rvec), R, rtol=0, atol=1e-12)
        assert np.linalg.norm(rvec) <= np.pi + 1e-12
        # cv2.Rodrigues itself returns 0 below about 1e-5 rad, so compare with it only above.
        if 1e-5 < angle < np.pi - 1e-4:
            np.testing.assert_allclose(rvec, cv2.Rodrigues(R)[0].ravel(), rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_cost_is_J_of_eq4(rng, method):
    """cost = J of eq. (4) at (R, t) in normalized coordinates with the weights, also when the
    input is pixels + K."""
    K = scenes.make_K()
    for k in range(20):
        scene = _noisy(rng, n=6 + 3 * k, weights=bool(k % 2))

        def J(r):
            return scenes.cost_J(r.R, r.t, scene.object_points, scene.image_points, scene.weights)

        res = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        assert res.cost == pytest.approx(J(res), rel=1e-9)
        pix = scenes.to_pixels(scene.image_points, K)
        res_px = napose.solve(scene.object_points, pix, K, weights=scene.weights, method=method)
        assert res_px.cost == pytest.approx(J(res_px), rel=1e-9)


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
@pytest.mark.parametrize("skew", [0.0, 3.0])
def test_reprojection_rms_in_pixels(rng, method, skew):
    """With K: the weighted RMS of the true pixel distances between K-projected points and the
    observed pixels (fx != fy, and with skew). Without K: the same in normalized units. A pose
    with a point behind the camera has no reprojection of that point: the RMS is then inf."""
    K = scenes.make_K(fx=900.0, fy=700.0, skew=skew)
    for k in range(20):
        scene = _noisy(rng, n=6 + 3 * k, weights=bool(k % 2))
        pix = scenes.to_pixels(scene.image_points, K)
        res = napose.solve(scene.object_points, pix, K, weights=scene.weights, method=method)
        res_n = napose.solve(
            scene.object_points, scene.image_points, weights=scene.weights, method=method
        )
        for r, image, K_used in ((res, pix, K), (res_n, scene.image_points, None)):
            depths = scenes.camera_points(r.R, r.t, scene.object_points)[:, 2]
            if np.any(depths <= 0):
                assert r.reprojection_rms == np.inf and r.status == "behind_camera"
                continue
            expected = scenes.reprojection_rms(
                r.R, r.t, scene.object_points, image, scene.weights, K_used
            )
            assert r.reprojection_rms == pytest.approx(expected, rel=1e-9)


def test_reprojection_rms_zero_on_noise_free_data(rng):
    K = scenes.make_K()
    for _ in range(10):
        scene = scenes.make_scene(rng, 30, distance="near", fov="wide")
        res = napose.solve(scene.object_points, scenes.to_pixels(scene.image_points, K), K)
        assert res.reprojection_rms < 1e-9  # pixels


def test_success_means_points_in_front(rng):
    """A successful pose has every (positively weighted) point in front of the camera."""
    for _ in range(100):
        scene = scenes.make_paper_scene(rng, "II")
        for method in scenes.ALL_METHODS:
            res = napose.solve(scene.object_points, scene.image_points, method=method)
            depths = scenes.camera_points(res.R, res.t, scene.object_points)[:, 2]
            if res.success:
                assert np.all(depths > 0), method
            elif res.status == "behind_camera":
                assert np.any(depths <= 0), method


def test_points_behind_camera_reported(rng):
    """Noise-free data of a (physically impossible) scene with one point behind the camera: the
    closed form and its refinement recover the true pose, and say that it is behind_camera."""
    for _ in range(20):
        X = np.column_stack([rng.uniform(-2, 2, 10), rng.uniform(-2, 2, 10), rng.uniform(2, 6, 10)])
        X[0, 2] = -rng.uniform(0.5, 3.0)
        R = scenes.random_rotation(rng)
        t = X.mean(axis=0)
        p = (X - t) @ R
        d = X[:, :2] / X[:, 2:3]
        for method in ("perspective", "perspective+iter"):
            res = napose.solve(p, d, method=method)
            assert res.status == "behind_camera" and not res.success
            rot, trans = scenes.pose_errors(res.R, res.t, R, t)
            assert rot < 1e-8 and trans < 1e-8


def test_result_is_read_only(rng):
    scene = _noisy(rng)
    res = napose.solve(scene.object_points, scene.image_points)
    for name in ("R", "t", "rvec"):
        with pytest.raises(ValueError):
            getattr(res, name)[0] = 1.0
    for name in (
        "R",
        "t",
        "rvec",
        "success",
        "status",
        "method",
        "iterations",
        "total_iterations",
        "cost",
        "reprojection_rms",
    ):
        with pytest.raises(AttributeError):
            setattr(res, name, getattr(res, name))


def test_arrays_outlive_the_result(rng):
    scene = _noisy(rng)
    res = napose.solve(scene.object_points, scene.image_points)
    expected = np.array(res.R), np.array(res.t)
    R, t = res.R, res.t
    del res
    gc.collect()
    napose.solve(scene.object_points[::-1], scene.image_points[::-1])  # reuse freed memory
    np.testing.assert_array_equal(R, expected[0])
    np.testing.assert_array_equal(t, expected[1])


def test_repr(rng):
    scene = _noisy(rng)
    res = napose.solve(scene.object_points, scene.image_points, method="perspective+iter")
    text = repr(res)
    assert text.startswith("PoseResult(")
    assert "status='ok'" in text and "perspective+iter" in text


def _fields(res):
    return (
        np.array(res.R).tobytes(),
        np.array(res.t).tobytes(),
        np.array(res.rvec).tobytes(),
        res.status,
        res.method,
        res.iterations,
        res.total_iterations,
        float(res.cost).hex(),
        float(res.reprojection_rms).hex(),
    )


@pytest.mark.parametrize("method", scenes.ALL_METHODS)
def test_deterministic(rng, method):
    """Same input twice -> bit-identical result; also when the same values sit at other addresses
    (copies at different alignments inside larger buffers)."""
    K = scenes.make_K()
    for k in range(10):
        scene = scenes.make_scene(
            rng,
            7 + 11 * k,
            distance=("near", "far")[k % 2],
            fov=("wide", "narrow")[(k // 2) % 2],
            relative_noise=2e-3,
            weights=True,
        )
        pix = scenes.to_pixels(scene.image_points, K)
        args = (scene.object_points, pix, K)
        first = _fields(napose.solve(*args, weights=scene.weights, method=method))
        assert _fields(napose.solve(*args, weights=scene.weights, method=method)) == first
        for offset in (1, 3):

            def shifted(a):
                buffer = np.empty(a.size + offset)
                view = buffer[offset:].reshape(a.shape)
                view[...] = a
                return view

            again = napose.solve(
                shifted(scene.object_points),
                shifted(pix),
                shifted(K),
                weights=shifted(scene.weights),
                method=method,
            )
            assert _fields(again) == first
