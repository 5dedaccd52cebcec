"""napose.Camera: pinhole, OpenCV's radial-tangential and fisheye models, against OpenCV.

project() is compared with cv2.projectPoints / cv2.fisheye.projectPoints (rvec = tvec = 0).
unproject() is compared in two ways, because OpenCV's undistortion is itself iterative and
approximate: with the exact inverse (our project() round trip, to 1e-9 px), and with
cv2.undistortPoints / cv2.fisheye.undistortPoints run with strict criteria, on the pixels where
OpenCV's own residual (measured by reprojecting its answer with cv2.projectPoints) shows that it
converged. Pixels are compared to 1e-6 px over a grid spanning each image.
"""

from __future__ import annotations

import copy
import math
import pickle

import cv2
import numpy as np
import pytest

import napose

TOL_PX = 1e-6  # agreement with OpenCV
ROUND_TRIP_PX = 1e-9  # project(unproject(pixel)) - pixel

# The chessboard camera of OpenCV's sample data (samples/data/left_intrinsics.yml, for the 640 x 480
# images left*.jpg): five radial-tangential coefficients.
CHESSBOARD = dict(
    size=(640, 480),
    camera=napose.Camera(
        5.3591573396163199e02,
        5.3591573396163199e02,
        3.4228315473308373e02,
        2.3557082909788173e02,
        dist=[
            -2.6637260909660682e-01,
            -3.8588898922304653e-02,
            1.7831947042852964e-03,
            -2.8122100441115472e-04,
            2.3839153080878486e-01,
        ],
        model="radtan",
    ),
)
# A strong barrel lens: the image corners lie at 50 degrees, close to where the distortion folds
# (56 degrees); there the undistorted radius is 1.5 times the distorted one.
BARREL = dict(
    size=(1280, 960),
    camera=napose.Camera(
        1000.0, 1000.0, 641.3, 478.2, dist=[-0.42, 0.18, 8e-4, -5e-4, -0.035], model="radtan"
    ),
)
# OpenCV's rational model (CALIB_RATIONAL_MODEL): eight coefficients, k4..k6 in the denominator.
RATIONAL = dict(
    size=(1920, 1080),
    camera=napose.Camera(
        1450.0,
        1452.0,
        955.0,
        545.0,
        dist=[2.9, -0.45, 2e-4, -1e-4, -0.01, 3.3, 0.4, -0.07],
        model="radtan",
    ),
)
# Fisheye lenses whose field of view exceeds 180 degrees: bearings with z <= 0 are in the image.
FISHEYE_WIDE = dict(
    size=(1280, 1024),
    camera=napose.Camera(
        330.0, 331.0, 642.5, 511.2, dist=[0.03, -0.008, 0.0012, -0.0001], model="fisheye"
    ),
)
# Its valid range (130 degrees) ends inside the image: the corners are out of range.
FISHEYE_FOLDING = dict(
    size=(1280, 1024),
    camera=napose.Camera(
        330.0, 331.0, 642.5, 511.2, dist=[-0.0138, -0.0029, 0.0009, -0.0002], model="fisheye"
    ),
)
PINHOLE = dict(size=(640, 480), camera=napose.Camera(500.0, 510.0, 319.5, 241.0, skew=1.5))

RADTAN = {"chessboard": CHESSBOARD, "barrel": BARREL, "rational": RATIONAL}
FISHEYE = {"fisheye_wide": FISHEYE_WIDE, "fisheye_folding": FISHEYE_FOLDING}
ALL = {**RADTAN, **FISHEYE, "pinhole": PINHOLE}


def image_grid(size, nu=65, nv=49):
    """Pixels on a grid spanning the image, corners and borders included."""
    w, h = size
    u, v = np.meshgrid(np.linspace(0.0, w - 1.0, nu), np.linspace(0.0, h - 1.0, nv))
    return np.stack([u.ravel(), v.ravel()], axis=1)


def distorted_radius(camera, pixels):
    """|K^-1 pixel| in the image plane (skew 0): theta_d of the fisheye, r_d of radtan."""
    return np.hypot((pixels[:, 0] - camera.cx) / camera.fx, (pixels[:, 1] - camera.cy) / camera.fy)


def cv2_project(camera, points):
    """OpenCV's projection of camera-frame points (rvec = tvec = 0) with the camera's model."""
    rvec = tvec = np.zeros(3)
    if camera.model == "fisheye":
        alpha = camera.skew / camera.fx
        K = camera.K.copy()
        K[0, 1] = 0.0
        out, _ = cv2.fisheye.projectPoints(
            points.reshape(-1, 1, 3), rvec, tvec, K, camera.dist, alpha=alpha
        )
    else:
        out, _ = cv2.projectPoints(points, rvec, tvec, camera.K, camera.dist)
    return out.reshape(-1, 2)


def angle_between(a, b):
    """Angles (radians) between rows of a and b, accurate for small angles."""
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=1) / 2.0, 0.0, 1.0))


# ----------------------------------------------------------------------------------------------
# project() against OpenCV
# ----------------------------------------------------------------------------------------------


def project_agreement(camera, size, rng):
    """(max |project() - OpenCV's projection| in px, number of points) over points at random
    depths on the sight rays of a grid spanning the image."""
    bearings, ok = camera.unproject(image_grid(size), return_mask=True)
    points = bearings[ok] * rng.uniform(0.1, 50.0, size=(ok.sum(), 1))
    if camera.model == "fisheye":
        points = points[points[:, 2] > 1e-3]  # OpenCV's fisheye takes atan(r / z): z > 0 only
    return np.abs(camera.project(points) - cv2_project(camera, points)).max(), len(points)


@pytest.mark.parametrize("name", [*RADTAN, *FISHEYE])
def test_project_matches_opencv(rng, name):
    error, count = project_agreement(ALL[name]["camera"], ALL[name]["size"], rng)
    assert count > 1000
    assert error < TOL_PX


def test_fisheye_skew_is_opencvs_alpha(rng):
    base = FISHEYE_WIDE["camera"]
    camera = napose.Camera(
        base.fx, base.fy, base.cx, base.cy, skew=4.0, dist=base.dist, model="fisheye"
    )
    points = rng.normal(size=(500, 3))
    points[:, 2] = np.abs(points[:, 2]) + 0.05
    assert np.abs(camera.project(points) - cv2_project(camera, points)).max() < TOL_PX


def test_radtan_skew(rng):
    # cv2.projectPoints ignores K[0, 1]; with skew s the pixel is u = u0 + s * yd, where (u0, v0)
    # is OpenCV's skew-free pixel and yd = (v0 - cy) / fy the distorted normalized y.
    base = CHESSBOARD["camera"]
    camera = napose.Camera(
        base.fx, base.fy, base.cx, base.cy, skew=2.5, dist=base.dist, model="radtan"
    )
    points = np.c_[rng.uniform(-0.5, 0.5, size=(500, 2)), np.ones(500)]
    u0v0 = cv2_project(base, points)
    expected = u0v0.copy()
    expected[:, 0] += 2.5 * (u0v0[:, 1] - base.cy) / base.fy
    assert np.abs(camera.project(points) - expected).max() < TOL_PX
    bearings = camera.unproject(expected)
    assert angle_between(bearings, points).max() < 1e-12


def test_fisheye_behind_the_image_plane(rng):
    # theta = atan2(r, z) covers z <= 0, which OpenCV's fisheye (atan(r / z)) does not: check
    # against the model's formula directly.
    camera = FISHEYE_WIDE["camera"]
    k1, k2, k3, k4 = camera.dist
    theta = rng.uniform(0.0, camera.max_angle * 0.999, size=2000)
    phi = rng.uniform(-np.pi, np.pi, size=2000)
    points = np.c_[np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    points *= rng.uniform(0.5, 5.0, size=(2000, 1))
    assert (points[:, 2] <= 0.0).sum() > 500
    theta_d = theta * (1 + k1 * theta**2 + k2 * theta**4 + k3 * theta**6 + k4 * theta**8)
    xd, yd = theta_d * np.cos(phi), theta_d * np.sin(phi)
    expected = np.c_[camera.fx * xd + camera.skew * yd + camera.cx, camera.fy * yd + camera.cy]
    assert np.abs(camera.project(points) - expected).max() < TOL_PX
    # ... and the unprojection returns those bearings.
    unit = points / np.linalg.norm(points, axis=1, keepdims=True)
    assert np.abs(camera.unproject(expected) - unit).max() < 1e-9


# ----------------------------------------------------------------------------------------------
# unproject(): the exact inverse, and OpenCV's undistortion where OpenCV converges
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(ALL))
def test_unproject_round_trip_over_the_image(name):
    camera, size = ALL[name]["camera"], ALL[name]["size"]
    pixels = image_grid(size)
    bearings, ok = camera.unproject(pixels, return_mask=True)
    if name == "fisheye_folding":
        assert 0.5 < ok.mean() < 1.0  # the corners lie beyond the valid range
    else:
        assert ok.all()
    assert np.all(np.isnan(bearings[~ok]))
    np.testing.assert_allclose(np.linalg.norm(bearings[ok], axis=1), 1.0, rtol=0, atol=1e-15)
    residual = np.linalg.norm(camera.project(bearings[ok]) - pixels[ok], axis=1)
    assert residual.max() < ROUND_TRIP_PX
    if camera.model == "fisheye":
        assert (bearings[ok, 2] < 0.0).sum() > 100  # beyond 90 degrees from the axis


def undistort_agreement(camera, size):
    """(max px difference between unproject() and cv2.undistortPoints, the fraction of the image
    grid where OpenCV converged) over those pixels, compared as ideal pinhole pixels."""
    pixels = image_grid(size)
    K, dist = camera.K, camera.dist
    # OpenCV's fixed-point iteration, run until its pixel residual is below 1e-13 px (or 1e5
    # iterations); P = K gives the undistorted points in pixels of the ideal pinhole camera.
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100000, 1e-13)
    ideal_cv2 = cv2.undistortPoints(
        pixels.reshape(-1, 1, 2), K, dist, P=K, criteria=criteria
    ).reshape(-1, 2)
    normalized_cv2 = np.linalg.solve(K, np.c_[ideal_cv2, np.ones(len(pixels))].T).T
    residual_cv2 = np.linalg.norm(cv2_project(camera, normalized_cv2) - pixels, axis=1)
    converged = residual_cv2 < 1e-9
    bearings = camera.unproject(pixels)
    ideal = (K @ (bearings / bearings[:, 2:]).T).T[:, :2]
    return np.abs(ideal[converged] - ideal_cv2[converged]).max(), converged.mean()


@pytest.mark.parametrize("name", list(RADTAN))
def test_unproject_matches_opencv_undistort(name):
    error, converged = undistort_agreement(ALL[name]["camera"], ALL[name]["size"])
    assert converged > 0.99
    assert error < TOL_PX


def fisheye_undistort_agreement(camera, size):
    """(max angle between unproject()'s bearing and cv2.fisheye.undistortPoints' ray, in pixels at
    the focal length, over the pixels where OpenCV converged; that fraction of the usable pixels;
    how many are usable: in range, theta_d < pi / 2 and within 85 degrees of the axis)."""
    pixels = image_grid(size)
    bearings, ok = camera.unproject(pixels, return_mask=True)
    # cv2.fisheye.undistortPoints returns x / z (so z > 0 only) and clamps theta_d to pi / 2.
    theta_d = distorted_radius(camera, pixels)
    usable = ok & (theta_d < np.pi / 2) & (bearings[:, 2] > math.cos(math.radians(85.0)))
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    normalized_cv2 = cv2.fisheye.undistortPoints(
        pixels[usable].reshape(-1, 1, 2), camera.K, camera.dist, criteria=criteria
    ).reshape(-1, 2)
    rays_cv2 = np.c_[normalized_cv2, np.ones(len(normalized_cv2))]
    residual_cv2 = np.linalg.norm(cv2_project(camera, rays_cv2) - pixels[usable], axis=1)
    converged = residual_cv2 < 1e-9
    # The angle between the bearings, in pixels at the focal length (the fisheye's scale).
    error_px = angle_between(bearings[usable], rays_cv2) * max(camera.fx, camera.fy)
    return error_px[converged].max(), converged.mean(), int(usable.sum())


@pytest.mark.parametrize("name", list(FISHEYE))
def test_unproject_matches_opencv_fisheye_undistort(name):
    error, converged, usable = fisheye_undistort_agreement(ALL[name]["camera"], ALL[name]["size"])
    assert usable > 500
    assert converged > 0.99
    assert error < TOL_PX


def opencv_default_undistort_residual(camera, size):
    """The largest pixel residual of cv2.undistortPoints with its default criteria (5
    fixed-point iterations) over a grid spanning the image: |project(its ray) - pixel|."""
    pixels = image_grid(size)
    normalized = cv2.undistortPoints(pixels.reshape(-1, 1, 2), camera.K, camera.dist)
    rays = np.c_[normalized.reshape(-1, 2), np.ones(len(pixels))]
    return np.linalg.norm(cv2_project(camera, rays) - pixels, axis=1).max()


def test_opencvs_default_undistortion_is_approximate():
    # Why unproject() is Newton's method: OpenCV's default (5 fixed-point iterations) leaves
    # pixels of error at the corners of a strong barrel lens, ours meets its 1e-10 px tolerance.
    camera, size = BARREL["camera"], BARREL["size"]
    assert opencv_default_undistort_residual(camera, size) > 1.0
    pixels = image_grid(size)
    residual = np.linalg.norm(camera.project(camera.unproject(pixels)) - pixels, axis=1)
    assert residual.max() < 1e-9


def test_pinhole_is_K():
    camera = PINHOLE["camera"]
    K = camera.K
    assert K[0, 1] == 1.5
    pixels = image_grid(PINHOLE["size"])
    rays = np.linalg.solve(K, np.c_[pixels, np.ones(len(pixels))].T).T
    unit = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    assert np.abs(camera.unproject(pixels) - unit).max() < 1e-15
    projected = (K @ rays.T).T
    assert np.abs(camera.project(rays) - projected[:, :2]).max() < 1e-9


# ----------------------------------------------------------------------------------------------
# The valid range and the statuses
# ----------------------------------------------------------------------------------------------


def test_fisheye_out_of_range_is_exact():
    camera, size = FISHEYE_FOLDING["camera"], FISHEYE_FOLDING["size"]
    k1, k2, k3, k4 = camera.dist
    t = camera.max_angle
    # The end of the valid range is where d theta_d / d theta = 0.
    assert abs(1 + 3 * k1 * t**2 + 5 * k2 * t**4 + 7 * k3 * t**6 + 9 * k4 * t**8) < 1e-12
    max_theta_d = t * (1 + k1 * t**2 + k2 * t**4 + k3 * t**6 + k4 * t**8)
    pixels = image_grid(size, 129, 97)
    theta_d = distorted_radius(camera, pixels)
    _, ok = camera.unproject(pixels, return_mask=True)
    margin = np.abs(theta_d - max_theta_d) > 1e-9
    np.testing.assert_array_equal(ok[margin], (theta_d < max_theta_d)[margin])

    corner = pixels[np.argmax(theta_d)]
    outside = r"outside the fisheye model's valid range"
    with pytest.raises(ValueError, match=rf"pixels: {outside}.*\(row 1\)"):
        camera.unproject([[camera.cx, camera.cy], corner])
    # Points beyond the range do not project either.
    behind = np.array([[0.0, 0.0, 1.0], [np.sin(t + 0.01), 0.0, np.cos(t + 0.01)]])
    with pytest.raises(ValueError, match=rf"points_cam: is {outside}.*\(row 1\)"):
        camera.project(behind)
    pixels, ok = camera.project(behind, return_mask=True)
    np.testing.assert_array_equal(ok, [True, False])
    assert np.isnan(pixels[1]).all()


def test_radtan_fold_is_out_of_range():
    # Radial only: r_d = r (1 + k1 r^2 + k2 r^4) folds at r_max; beyond r_d(r_max) nothing maps.
    k1, k2 = -0.45, 0.03
    camera = napose.Camera(800.0, 800.0, 640.0, 480.0, dist=[k1, k2, 0.0, 0.0], model="radtan")
    s = (-3 * k1 - math.sqrt(9 * k1**2 - 20 * k2)) / (10 * k2)  # 1 + 3 k1 s + 5 k2 s^2 = 0
    assert camera.max_angle == pytest.approx(math.atan(math.sqrt(s)), rel=1e-12)
    r_max = math.sqrt(s)
    rd_max = r_max * (1 + k1 * s + k2 * s * s)
    pixels = image_grid((1280, 960), 129, 97)
    rd = np.hypot(pixels[:, 0] - 640.0, pixels[:, 1] - 480.0) / 800.0
    bearings, ok = camera.unproject(pixels, return_mask=True)
    margin = np.abs(rd - rd_max) > 1e-6
    np.testing.assert_array_equal(ok[margin], (rd < rd_max)[margin])
    assert 0.2 < ok.mean() < 0.9
    residual = np.linalg.norm(camera.project(bearings[ok]) - pixels[ok], axis=1)
    assert residual.max() < ROUND_TRIP_PX
    outside = r"outside the radial-tangential model's valid range"
    with pytest.raises(ValueError, match=rf"pixels: {outside}"):
        camera.unproject([[0.0, 0.0]])
    # A point beyond the fold projects to a pixel that belongs to another point: refused.
    beyond = np.array([[1.2 * r_max, 0.0, 1.0]])
    with pytest.raises(ValueError, match=rf"points_cam: is {outside}"):
        camera.project(beyond)


def test_max_angle():
    assert PINHOLE["camera"].max_angle == pytest.approx(np.pi / 2)
    assert CHESSBOARD["camera"].max_angle == pytest.approx(np.pi / 2)  # never folds
    assert np.degrees(FISHEYE_WIDE["camera"].max_angle) > 95.0
    # Rational model whose denominator vanishes at r^2 = 2: the range ends there.
    camera = napose.Camera(1.0, 1.0, 0.0, 0.0, dist=[0, 0, 0, 0, 0, -0.5, 0, 0], model="radtan")
    assert camera.max_angle == pytest.approx(math.atan(math.sqrt(2.0)), rel=1e-14)


@pytest.mark.parametrize("model", ["pinhole", "radtan"])
def test_behind_the_camera(model):
    dist = None if model == "pinhole" else [-0.1, 0.01, 0.0, 0.0]
    camera = napose.Camera(500.0, 500.0, 320.0, 240.0, dist=dist, model=model)
    points = np.array([[0.0, 0.0, 1.0], [0.1, 0.2, 0.0], [0.1, 0.2, -1.0]])
    with pytest.raises(ValueError, match=r"points_cam: is behind the camera \(z <= 0\) \(row 1\)"):
        camera.project(points)
    pixels, ok = camera.project(points, return_mask=True)
    np.testing.assert_array_equal(ok, [True, False, False])
    np.testing.assert_allclose(pixels[0], [320.0, 240.0])
    assert np.isnan(pixels[1:]).all()


# ----------------------------------------------------------------------------------------------
# Construction, properties, conversions, pickling
# ----------------------------------------------------------------------------------------------


def test_properties_and_from_K():
    camera = RATIONAL["camera"]
    assert camera.model == "radtan"
    intrinsics = (camera.fx, camera.fy, camera.cx, camera.cy, camera.skew)
    assert intrinsics == (1450.0, 1452.0, 955.0, 545.0, 0.0)
    np.testing.assert_array_equal(camera.K, [[1450.0, 0.0, 955.0], [0.0, 1452.0, 545.0], [0, 0, 1]])
    np.testing.assert_array_equal(camera.dist, [2.9, -0.45, 2e-4, -1e-4, -0.01, 3.3, 0.4, -0.07])
    assert camera.dist.dtype == np.float64
    assert PINHOLE["camera"].dist.shape == (0,)
    assert PINHOLE["camera"].model == "pinhole"
    # OpenCV returns dist as (1, m) or (m, 1).
    same = napose.Camera.from_K(camera.K, camera.dist.reshape(1, -1), model="radtan")
    assert repr(same) == repr(camera)
    same = napose.Camera.from_K(camera.K.tolist(), camera.dist.reshape(-1, 1), model="radtan")
    assert repr(same) == repr(camera)
    skewed = napose.Camera.from_K([[500, 2, 320], [0, 510, 240], [0, 0, 1]])
    assert skewed.skew == 2.0 and skewed.model == "pinhole"
    # Coefficients without a model are OpenCV's distCoeffs: the radial-tangential model.
    inferred = napose.Camera.from_K(camera.K, camera.dist)
    assert inferred.model == "radtan" and repr(inferred) == repr(camera)
    four = napose.Camera.from_K(camera.K, [0.1, -0.01, 1e-3, 2e-3])
    assert four.model == "radtan"
    fisheye = napose.Camera.from_K(camera.K, [0.1, -0.01, 1e-3, 2e-3], model="fisheye")
    assert fisheye.model == "fisheye"
    with pytest.raises(ValueError, match="^dist: the pinhole model takes no distortion"):
        napose.Camera.from_K(camera.K, [0.1, 0.0, 0.0, 0.0], model="pinhole")


@pytest.mark.parametrize("name", list(ALL))
def test_pickle_copy_and_repr(name):
    camera = ALL[name]["camera"]
    for clone in (
        pickle.loads(pickle.dumps(camera)),
        copy.deepcopy(camera),
        eval(repr(camera), {"napose": napose}),
    ):
        assert repr(clone) == repr(camera)
        np.testing.assert_array_equal(clone.K, camera.K)
        np.testing.assert_array_equal(clone.dist, camera.dist)
        assert clone.model == camera.model
        assert clone.max_angle == camera.max_angle


def test_array_likes_and_empty_input():
    camera = CHESSBOARD["camera"]
    points = np.array([[0.1, -0.2, 1.0], [0.3, 0.1, 2.0]])
    expected = camera.project(points)
    np.testing.assert_array_equal(camera.project(points.tolist()), expected)
    single = points.astype(np.float32)
    np.testing.assert_array_equal(camera.project(single), camera.project(single.astype(np.float64)))
    np.testing.assert_array_equal(camera.project(np.asfortranarray(points)), expected)
    np.testing.assert_array_equal(camera.project(np.array([[0, 0, 2]])), [[camera.cx, camera.cy]])
    assert camera.project(np.zeros((0, 3))).shape == (0, 2)
    assert camera.unproject(np.zeros((0, 2))).shape == (0, 3)
    bearings, ok = camera.unproject(np.zeros((0, 2)), return_mask=True)
    assert bearings.shape == (0, 3) and ok.shape == (0,) and ok.dtype == bool


# ----------------------------------------------------------------------------------------------
# Bad input: ValueError naming the argument and the problem
# ----------------------------------------------------------------------------------------------


def _raises(pattern, function, *args, **kwargs):
    with pytest.raises(ValueError, match=pattern):
        function(*args, **kwargs)


@pytest.mark.parametrize(
    "model, dist, pattern",
    [
        ("radtan", [0.1, 0.2, 0.3], r"dist: the radtan model takes 4, 5 or 8 coefficients.*got 3"),
        ("radtan", [0.1] * 6, r"dist: the radtan model takes 4, 5 or 8 coefficients.*got 6"),
        ("radtan", [0.1] * 14, r"dist: the radtan model takes 4, 5 or 8 coefficients.*got 14"),
        ("radtan", None, r"dist: the radtan model takes 4, 5 or 8 coefficients.*got 0"),
        ("fisheye", [0.1] * 5, r"dist: the fisheye model takes 4 coefficients.*got 5"),
        ("fisheye", [0.1] * 8, r"dist: the fisheye model takes 4 coefficients.*got 8"),
        ("pinhole", [0.1] * 5, r"dist: the pinhole model takes no distortion coefficients"),
        ("radtan", [0.1, np.nan, 0, 0, 0], r"dist: contains NaN or Inf \(coefficient 1\)"),
        ("fisheye", [0.1, 0, 0, np.inf], r"dist: contains NaN or Inf \(coefficient 3\)"),
        ("radtan", np.zeros((2, 4)), r"dist: expected a vector of coefficients, got shape \(2, 4"),
        ("radtan", ["a", "b", "c", "d"], r"dist: must hold real numbers"),
        ("radtan", np.zeros(4, dtype=complex), r"dist: must hold real numbers"),
        ("thin_prism", None, r"model: unknown model 'thin_prism'"),
    ],
)
def test_bad_camera(model, dist, pattern):
    _raises(pattern, napose.Camera, 500.0, 500.0, 320.0, 240.0, dist=dist, model=model)


@pytest.mark.parametrize(
    "args, pattern",
    [
        ((0.0, 500.0, 320.0, 240.0), r"fx: must be > 0"),
        ((500.0, -1.0, 320.0, 240.0), r"fy: must be > 0"),
        ((np.nan, 500.0, 320.0, 240.0), r"fx: contains NaN or Inf"),
        ((500.0, 500.0, np.inf, 240.0), r"cx: contains NaN or Inf"),
        ((500.0, 500.0, 320.0, np.nan), r"cy: contains NaN or Inf"),
        ((500.0, 500.0, 320.0, 240.0, np.nan), r"skew: contains NaN or Inf"),
    ],
)
def test_bad_intrinsics(args, pattern):
    _raises(pattern, napose.Camera, *args)


@pytest.mark.parametrize(
    "K, pattern",
    [
        (np.eye(2), r"K: expected shape \(3, 3\), got \(2, 2\)"),
        ([[500, 0, 320], [1, 500, 240], [0, 0, 1]], r"K: must be upper triangular"),
        ([[0, 0, 320], [0, 500, 240], [0, 0, 1]], r"K: is not invertible"),
        ([[np.nan, 0, 320], [0, 500, 240], [0, 0, 1]], r"K: contains NaN or Inf"),
    ],
)
def test_bad_K(K, pattern):
    _raises(pattern, napose.Camera.from_K, K)


def test_bad_points_and_pixels():
    camera = FISHEYE_WIDE["camera"]
    good = np.array([[0.1, 0.2, 1.0]] * 3)
    for bad, pattern in [
        (np.zeros((3, 2)), r"points_cam: expected shape \(n, 3\), got \(3, 2\)"),
        (np.zeros(3), r"points_cam: expected shape \(n, 3\), got \(3,\)"),
        (good.astype(complex), r"points_cam: must hold real numbers"),
        (np.r_[good[:2], [[0.0, 0.0, 0.0]]], r"points_cam: has zero length \(row 2\)"),
        (np.r_[good[:1], [[0.0, np.nan, 1.0]]], r"points_cam: contains NaN or Inf \(row 1\)"),
    ]:
        _raises(pattern, camera.project, bad)
        if "row" in pattern:  # bad input, not a point out of range: also with return_mask
            _raises(pattern, camera.project, bad, return_mask=True)
    for bad, pattern in [
        (np.zeros((3, 3)), r"pixels: expected shape \(n, 2\), got \(3, 3\)"),
        ([[1.0, 2.0], [np.inf, 0.0]], r"pixels: contains NaN or Inf \(row 1\)"),
        ("abc", r"pixels: expected shape"),
    ]:
        _raises(pattern, camera.unproject, bad)
    _raises(
        r"pixels: contains NaN or Inf \(row 0\)",
        camera.unproject,
        [[np.nan, 0.0]],
        return_mask=True,
    )


def test_random_cameras_round_trip(rng):
    # Realistic coefficient ranges; every point of the valid range comes back from its pixel.
    for trial in range(60):
        if trial % 4 == 3:
            model = "fisheye"
            dist = rng.uniform([-0.05, -0.03, -0.005, -0.001], [0.1, 0.03, 0.005, 0.001])
        else:
            model = "radtan"
            bounds = np.array([0.5, 0.3, 0.005, 0.005, 0.1, 0.5, 0.3, 0.1])[: [4, 5, 8][trial % 4]]
            dist = rng.uniform(-bounds, bounds)
        camera = napose.Camera(
            *rng.uniform(200, 2000, 2),
            *rng.uniform(0, 1000, 2),
            skew=rng.uniform(-3, 3),
            dist=dist,
            model=model,
        )
        limit = min(camera.max_angle, math.radians(170 if model == "fisheye" else 80))
        angle = limit * np.sqrt(rng.uniform(0, 1, 500))
        phi = rng.uniform(-np.pi, np.pi, 500)
        points = np.c_[np.sin(angle) * np.cos(phi), np.sin(angle) * np.sin(phi), np.cos(angle)]
        pixels, ok = camera.project(points, return_mask=True)
        assert ok.all()
        bearings = camera.unproject(pixels[ok])
        assert np.abs(bearings - points[ok]).max() < 1e-6
        near = np.linalg.norm(pixels[ok] - [camera.cx, camera.cy], axis=1) < 1e4
        residual = np.linalg.norm(camera.project(bearings[near]) - pixels[ok][near], axis=1)
        assert residual.max() < ROUND_TRIP_PX


@pytest.mark.parametrize("model", ["pinhole", "radtan", "fisheye"])
@pytest.mark.parametrize("exponent", [-1060, -1030, -600, 500, 1000])
def test_project_depends_on_the_direction_only(model, exponent):
    # Issue 13, item 5: a valid point of tiny or huge magnitude projects where the unit one does
    # (scaling by a power of two is exact, so the pixels are the same bits); on main the squares and
    # ratios of the models overflowed or underflowed to NaN / Inf.
    dist = {
        "pinhole": None,
        "radtan": [-0.2, 0.05, 1e-3, -1e-3],
        "fisheye": [0.03, -0.008, 0.001, 0.0],
    }
    camera = napose.Camera(500.0, 510.0, 320.0, 240.0, dist=dist[model], model=model)
    X = np.array([[1.0, -2.0, 10.0], [0.5, 0.25, 3.0], [-0.75, 0.5, 1.0], [3.0, 0.0, 1.0]])
    if model != "fisheye":
        X = X[:3]
    expected = camera.project(X)
    scaled = X * 2.0**exponent
    np.testing.assert_array_equal(camera.project(scaled), expected)
    pixels, ok = camera.project(scaled, return_mask=True)
    assert ok.all()
    np.testing.assert_array_equal(pixels, expected)


def test_project_tiny_and_huge_points_of_the_issue():
    pinhole = napose.Camera(500.0, 500.0, 320.0, 240.0)
    np.testing.assert_allclose(
        pinhole.project([[1e-311, -2e-311, 1e-310]]), pinhole.project([[0.1, -0.2, 1.0]]), rtol=1e-9
    )
    fisheye = napose.Camera(
        500.0, 500.0, 320.0, 240.0, dist=[0.03, -0.008, 0.001, 0.0], model="fisheye"
    )
    np.testing.assert_allclose(
        fisheye.project([[1e159, -2e159, 1e160]]), fisheye.project([[0.1, -0.2, 1.0]]), rtol=1e-12
    )
    np.testing.assert_allclose(
        fisheye.project([[1e300, -1e300, -1e300]]), fisheye.project([[1.0, -1.0, -1.0]]), rtol=1e-12
    )
