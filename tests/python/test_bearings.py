"""napose.solve_bearings: the pose from bearing vectors (any central camera: fisheye,
omnidirectional), minimizing the object-space cost J = sum_i w_i |(I - b_i b_i^T) X_i|^2.

- On that cost napose reaches the minimum OpenCV's SOLVEPNP_SQPNP (a global solver of the same
  cost) reaches, on random scenes up to a 140 degree field of view: napose's J <= SQPnP's J
  (1 + 1e-9). Both costs are computed here, by the same function. (OpenCV's SQPnP stops short of
  its minimum: a Levenberg-Marquardt polish from its answer lowers J, typically by 1e-6 to 1e-1
  relative, and lands on napose's pose; napose is compared with the polished minimum too.)
- Bearings with z <= 0 (behind the image plane, seen by a fisheye), which SQPnP cannot take: exact
  on noise-free data, and the result is a stationary point of J (Newton decrement / J ~ 0).
- Exact on noise-free data (rotation < 1e-8 rad), planar or not, n = 4..500, also on narrow,
  distant views off the optical axis and behind the camera (where beta = (sum Q_i)^-1 is nearly
  singular).
- cost is J, reprojection_rms the RMS angle in radians; bearings of any length; validation.
"""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest
import scenes

import napose

ROT_TOL = 1e-8  # rad
TRANS_TOL = 1e-8  # relative


# ----------------------------------------------------------------------------------------------
# The cost, written here independently of napose
# ----------------------------------------------------------------------------------------------


def unit(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=float)
    return b / np.linalg.norm(b, axis=1, keepdims=True)


def cost_bearings(R, t, p, b, w=None) -> float:
    """J = sum_i w_i |(I - b_i b_i^T) X_i|^2 with unit b_i and X_i = R p_i + t."""
    X = scenes.camera_points(R, t, p)
    bu = unit(b)
    e = X - np.sum(bu * X, axis=1, keepdims=True) * bu
    w = np.ones(len(X)) if w is None else np.asarray(w, dtype=float)
    return float(np.sum(w * np.sum(e * e, axis=1)))


def angles(R, t, p, b) -> np.ndarray:
    """The angle between b_i and X_i (radians)."""
    X = scenes.camera_points(R, t, p)
    bu = unit(b)
    return np.arctan2(np.linalg.norm(np.cross(bu, X), axis=1), np.sum(bu * X, axis=1))


def all_in_front(R, t, p, b) -> bool:
    return bool(np.all(np.sum(unit(b) * scenes.camera_points(R, t, p), axis=1) > 0.0))


def residual_jacobian(R, t, p, b, w=None) -> np.ndarray:
    """d r / d x for r_i = sqrt(w_i) b_i x X_i (|r|^2 = J) in the chart R' = exp(hat(x[:3])) R,
    t' = t + x[3:], at x = 0: dX_i = -hat(R p_i) dw + dt."""
    bu = unit(b)
    w = np.ones(len(p)) if w is None else np.asarray(w, dtype=float)
    rows = []
    for i in range(len(p)):
        B = np.sqrt(w[i]) * scenes.hat(bu[i])
        rows.append(B @ np.hstack([-scenes.hat(R @ p[i]), np.eye(3)]))
    return np.vstack(rows)


def residuals(R, t, p, b, w=None) -> np.ndarray:
    X = scenes.camera_points(R, t, p)
    r = np.cross(unit(b), X)
    if w is not None:
        r = r * np.sqrt(np.asarray(w, dtype=float))[:, None]
    return r.ravel()


def newton_decrement_ratio(R, t, p, b, w=None) -> float:
    """(1/2) g^T H^-1 g / J with the numerical gradient g and the Gauss-Newton H = 2 Jr^T Jr: what
    a Newton step could still gain, relative to J; ~ 0 at a stationary point."""
    g = scenes.numerical_gradient(lambda R_, t_: cost_bearings(R_, t_, p, b, w), R, t)
    Jr = residual_jacobian(R, t, p, b, w)
    return float(0.5 * g @ np.linalg.solve(2.0 * Jr.T @ Jr, g) / cost_bearings(R, t, p, b, w))


def levenberg_marquardt(R, t, p, b, max_iterations=200):
    """Minimizes J from (R, t) (the test's own polish of SQPnP's answer)."""
    J = cost_bearings(R, t, p, b)
    lam = 1e-6
    for _ in range(max_iterations):
        Jr = residual_jacobian(R, t, p, b)
        r = residuals(R, t, p, b)
        A, g = Jr.T @ Jr, Jr.T @ r
        while True:
            x = -np.linalg.solve(A + lam * np.diag(np.diag(A)), g)
            R_new, t_new = scenes.exp_so3(x[:3]) @ R, t + x[3:]
            J_new = cost_bearings(R_new, t_new, p, b)
            if J_new < J:
                R, t, J, lam = R_new, t_new, J_new, max(lam / 10.0, 1e-12)
                break
            lam *= 10.0
            if lam > 1e10:
                return R, t, J
    return R, t, J


# ----------------------------------------------------------------------------------------------
# Scenes
# ----------------------------------------------------------------------------------------------


def cone_scene(
    rng,
    n,
    *,
    half_angle,
    depth,
    thickness=None,
    axis=(0.0, 0.0, 1.0),
    planar=False,
    noise=0.0,
    weights=False,
):
    """n points seen along rays within half_angle of axis (uniform on the cap), at the distance
    depth +- thickness, or, planar, where the rays meet a plane through depth * axis (points
    nearer than depth / 5 or farther than 5 depth redrawn); a random pose, the world origin near
    the object; bearings of random lengths with Gaussian noise of about `noise` radians."""
    thickness = 0.4 * depth if thickness is None else thickness
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    centre = depth * axis
    normal = rng.normal(size=3)
    while abs(normal @ axis) < 0.5 * np.linalg.norm(normal):
        normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    X = np.zeros((n, 3))
    for i in range(n):
        while True:
            c = rng.uniform(np.cos(half_angle), 1.0)
            s = np.sqrt(max(0.0, 1.0 - c * c))
            phi = rng.uniform(0.0, 2.0 * np.pi)
            ray = c * axis + s * (np.cos(phi) * e1 + np.sin(phi) * e2)
            if not planar:
                X[i] = (depth + rng.uniform(-thickness, thickness)) * ray
                break
            along = (normal @ centre) / (normal @ ray)
            if 0.2 * depth < along < 5.0 * depth:
                X[i] = along * ray
                break
    R = scenes.random_rotation(rng)
    t = centre + 0.1 * depth * rng.normal(size=3)
    p = (X - t) @ R
    b = unit(X) + noise * rng.normal(size=(n, 3))
    b *= np.exp(rng.uniform(-3.0, 3.0, n))[:, None]
    w = rng.uniform(0.1, 3.0, n) if weights else None
    return p, b, R, t, w


def random_n(rng, lo=4, hi=500) -> int:
    return int(np.clip(np.round(np.exp(rng.uniform(np.log(lo), np.log(hi)))), lo, hi))


# name: (axis, half-angle of the cone of rays in rad, depth)
GEOMETRIES = {
    "narrow-distant": ((0.0, 0.0, 1.0), 1e-3, 1000.0),
    "narrow-distant-60deg-off-axis": ((np.sin(1.05), 0.2, np.cos(1.05)), 1e-3, 1000.0),
    "narrow-distant-behind": ((0.3, 0.2, -1.0), 1e-3, 1000.0),
    "medium": ((0.2, -0.1, 1.0), 0.05, 30.0),
    "wide-100deg": ((0.0, 0.0, 1.0), 0.87, 5.0),
    "fisheye-220deg": ((0.0, 0.0, 1.0), 1.92, 5.0),
    "all-around": ((0.0, 0.0, 1.0), np.pi, 5.0),
}


def _assert_exact(res, R, t, label):
    assert res.success, f"{label}: status {res.status}"
    rot, trans = scenes.pose_errors(res.R, res.t, R, t)
    assert rot < ROT_TOL and trans < TRANS_TOL, (
        f"{label}: rotation {rot:.2e}, translation {trans:.2e}"
    )


# ----------------------------------------------------------------------------------------------
# Against OpenCV's SQPnP
# ----------------------------------------------------------------------------------------------


def sqpnp(p, b):
    """SQPnP takes normalized image points: the bearings (z > 0) as (x / z, y / z), K = I."""
    uv = (b[:, :2] / b[:, 2:3]).reshape(-1, 1, 2)
    ok, rvec, tvec = cv2.solvePnP(
        p.reshape(-1, 1, 3), uv, np.eye(3), None, flags=cv2.SOLVEPNP_SQPNP
    )
    assert ok
    return cv2.Rodrigues(rvec)[0], tvec.ravel()


# (half-angle of the cone of rays in rad, depth, noise in rad): up to a 140 degree field of view.
SQPNP_CASES = [(0.02, 100.0, 1e-4), (0.3, 5.0, 1e-3), (0.8, 5.0, 1e-3), (1.2, 5.0, 3e-3)]


@pytest.mark.parametrize("half_angle, depth, noise", SQPNP_CASES)
@pytest.mark.parametrize("planar", [False, True], ids=["general", "planar"])
def test_cost_not_above_sqpnp(rng, half_angle, depth, noise, planar):
    compared = 0
    worst, worst_polished = -np.inf, -np.inf
    for k in range(30):
        n = int(rng.integers(4, 7)) if k % 3 == 0 else random_n(rng, 4, 200)
        p, b, _, _, _ = cone_scene(
            rng, n, half_angle=half_angle, depth=depth, planar=planar, noise=noise
        )
        if np.any(b[:, 2] <= 0.0):
            continue
        res = napose.solve_bearings(p, b)
        J = cost_bearings(res.R, res.t, p, b)
        assert res.cost == pytest.approx(J, rel=1e-9)
        R_sq, t_sq = sqpnp(p, b)
        # Cheirality: napose prefers poses with every point in front (b . X > 0), so SQPnP's answer
        # is a rival only when it has them in front too.
        if not all_in_front(R_sq, t_sq, p, b):
            continue
        assert res.success, res.status
        compared += 1
        J_sq = cost_bearings(R_sq, t_sq, p, b)
        assert J <= J_sq * (1.0 + 1e-9), f"n={n}: napose J {J:.17e} > SQPnP's {J_sq:.17e}"
        worst = max(worst, (J - J_sq) / J_sq)
        R_lm, t_lm, J_lm = levenberg_marquardt(R_sq, t_sq, p, b)
        if all_in_front(R_lm, t_lm, p, b):
            assert J <= J_lm * (1.0 + 1e-9), f"n={n}: napose J {J:.17e} > polished {J_lm:.17e}"
            worst_polished = max(worst_polished, (J - J_lm) / J_lm)
    assert compared >= 20
    assert worst <= 1e-9 and worst_polished <= 1e-9


# ----------------------------------------------------------------------------------------------
# Exactness and stationarity, also behind the image plane
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", list(GEOMETRIES))
@pytest.mark.parametrize("planar", [False, True], ids=["general", "planar"])
def test_exact_on_noise_free_data(rng, geometry, planar):
    axis, half_angle, depth = GEOMETRIES[geometry]
    for k in range(16):
        n = 4 + k if k < 3 else random_n(rng)
        p, b, R, t, w = cone_scene(
            rng,
            n,
            half_angle=half_angle,
            depth=depth,
            axis=axis,
            planar=planar,
            weights=bool(k % 2),
        )
        res = napose.solve_bearings(p, b, weights=w)
        assert res.method == "auto"
        _assert_exact(res, R, t, f"{geometry} n={n}")
        assert res.cost < 1e-20 * np.sum(np.abs(scenes.camera_points(R, t, p)) ** 2)


@pytest.mark.parametrize("method", ["perspective+iter", "affine+iter"])
@pytest.mark.parametrize("geometry", ["narrow-distant", "medium", "wide-100deg"])
def test_iterating_methods_exact(rng, method, geometry):
    axis, half_angle, depth = GEOMETRIES[geometry]
    for k in range(8):
        n = random_n(rng, 6, 300)
        p, b, R, t, _ = cone_scene(
            rng, n, half_angle=half_angle, depth=depth, axis=axis, planar=bool(k % 2)
        )
        res = napose.solve_bearings(p, b, method=method)
        assert res.method == method
        _assert_exact(res, R, t, f"{method} {geometry} n={n}")


@pytest.mark.parametrize("geometry", ["fisheye-220deg", "all-around"])
def test_points_behind_the_image_plane(rng, geometry):
    """Bearings with z <= 0: exact without noise; with noise, a stationary point of J."""
    axis, half_angle, depth = GEOMETRIES[geometry]
    behind = 0
    for k in range(10):
        n = random_n(rng, 8, 300)
        p, b, R, t, w = cone_scene(
            rng,
            n,
            half_angle=half_angle,
            depth=depth,
            axis=axis,
            planar=k % 3 == 2,
            weights=bool(k % 2),
        )
        behind += int(np.sum(b[:, 2] <= 0.0))
        _assert_exact(napose.solve_bearings(p, b, weights=w), R, t, f"{geometry} n={n}")
        noisy = b + 2e-3 * np.linalg.norm(b, axis=1, keepdims=True) * rng.normal(size=b.shape)
        res = napose.solve_bearings(p, noisy, weights=w)
        assert res.success, res.status
        assert all_in_front(res.R, res.t, p, noisy)
        rho = newton_decrement_ratio(res.R, res.t, p, noisy, w)
        assert rho < 1e-10, f"{geometry} n={n}: Newton decrement / J = {rho:.2e}"
        rot, _ = scenes.pose_errors(res.R, res.t, R, t)
        assert rot < 0.05
    assert behind > 50


def test_stationarity_check_notices_a_pose_that_is_not_stationary(rng):
    p, b, R, t, _ = cone_scene(rng, 50, half_angle=1.92, depth=5.0, noise=2e-3)
    res = napose.solve_bearings(p, b, method="perspective")
    assert newton_decrement_ratio(res.R, res.t, p, b) > 1e-6
    assert newton_decrement_ratio(R, t, p, b) > 1e-3


def test_narrow_distant_views_keep_their_digits(rng):
    """beta is nearly singular along the sight rays of a narrow, distant view: spreads down to
    1e-4 rad, on the axis, 60 degrees off it and behind the camera, stay exact."""
    for spread in (1e-3, 1e-4):
        for axis in ((0.0, 0.0, 1.0), (np.sin(1.05), 0.2, np.cos(1.05)), (0.3, 0.2, -1.0)):
            for k in range(6):
                p, b, R, t, _ = cone_scene(
                    rng,
                    random_n(rng, 6, 200),
                    half_angle=spread,
                    depth=1.0 / spread,
                    thickness=1.0,
                    axis=axis,
                    planar=bool(k % 2),
                )
                res = napose.solve_bearings(p, b)
                _assert_exact(res, R, t, f"spread {spread} axis {axis}")


# ----------------------------------------------------------------------------------------------
# Result fields, bearings of any length, weights
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", ["medium", "wide-100deg", "fisheye-220deg"])
def test_cost_and_reprojection_rms(rng, geometry):
    axis, half_angle, depth = GEOMETRIES[geometry]
    noise = 1e-2 * min(half_angle, 0.1)
    p, b, _, _, w = cone_scene(
        rng, 60, half_angle=half_angle, depth=depth, axis=axis, noise=noise, weights=True
    )
    res = napose.solve_bearings(p, b, weights=w)
    assert res.success
    assert res.cost == pytest.approx(cost_bearings(res.R, res.t, p, b, w), rel=1e-9)
    a = angles(res.R, res.t, p, b)
    assert res.reprojection_rms == pytest.approx(np.sqrt(np.sum(w * a * a) / np.sum(w)), rel=1e-8)
    assert res.reprojection_rms < 3.0 * noise
    np.testing.assert_allclose(res.R @ res.R.T, np.eye(3), rtol=0, atol=1e-12)
    assert np.linalg.det(res.R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(cv2.Rodrigues(res.rvec)[0], res.R, rtol=0, atol=1e-12)


def test_bearings_of_any_length(rng):
    p, b, _, _, _ = cone_scene(rng, 40, half_angle=1.92, depth=5.0, noise=1e-3)
    res = napose.solve_bearings(p, b)
    for scaled in (unit(b), b * 1e-200, b * 1e200):
        other = napose.solve_bearings(p, scaled)
        rot, trans = scenes.pose_errors(other.R, other.t, res.R, res.t)
        assert rot < 1e-12 and trans < 1e-12
    # Integers are converted (rounded here to 1e-4 of their length).
    other = napose.solve_bearings(p, np.round(unit(b) * 1e4).astype(np.int64))
    rot, trans = scenes.pose_errors(other.R, other.t, res.R, res.t)
    assert rot < 1e-2 and trans < 1e-2


def test_weights(rng):
    p, b, _, _, _ = cone_scene(rng, 30, half_angle=0.87, depth=5.0, noise=1e-3)
    plain = napose.solve_bearings(p, b)
    scaled = napose.solve_bearings(p, b, weights=np.full(30, 2.5))
    assert scaled.cost == pytest.approx(2.5 * plain.cost, rel=1e-8)
    assert scenes.rotation_angle(scaled.R, plain.R) < 1e-9
    # A zero weight removes its point, whatever its bearing.
    w = np.ones(30)
    w[::3] = 0.0
    bad = b.copy()
    bad[::3] = [0.3, -0.4, -1.0]
    removed = napose.solve_bearings(p, bad, weights=w)
    kept = napose.solve_bearings(p[w > 0], b[w > 0])
    assert scenes.rotation_angle(removed.R, kept.R) < 1e-10
    assert removed.cost == pytest.approx(kept.cost, rel=1e-8)


def test_planar_alternative(rng):
    p, b, R, t, _ = cone_scene(rng, 4, half_angle=0.87, depth=5.0, planar=True, noise=1e-4)
    res = napose.solve_bearings(p, b)
    assert res.success
    assert len(res.alternatives) == 1
    alt = res.alternatives[0]
    assert alt.cost == pytest.approx(cost_bearings(alt.R, alt.t, p, b), rel=1e-9)
    assert scenes.rotation_angle(alt.R, res.R) > 1e-3
    assert min(scenes.rotation_angle(res.R, R), scenes.rotation_angle(alt.R, R)) < 1e-2


def test_statuses(rng):
    p, b, _, _, _ = cone_scene(rng, 8, half_angle=0.87, depth=5.0)
    assert napose.solve_bearings(p[:3], b[:3]).status == "too_few_points"
    assert napose.solve_bearings(p[:5], b[:5], method="perspective").status == "too_few_points"
    assert napose.solve_bearings(p[:4], b[:4]).success
    line = np.tile([0.3, -0.2, 1.0], (8, 1)) * np.where(np.arange(8) % 2, -1.0, 2.0)[:, None]
    assert napose.solve_bearings(p, line).status == "degenerate"
    assert napose.solve_bearings(np.tile(p[0], (8, 1)), b).status == "degenerate"


def test_public_api():
    assert "solve_bearings" in napose.__all__
    assert napose.solve_bearings.__doc__ and "radians" in napose.solve_bearings.__doc__


# ----------------------------------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------------------------------


def _raises(argument, *args, **kwargs):
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z_]){re.escape(argument)}(?![A-Za-z_])"):
        napose.solve_bearings(*args, **kwargs)


def test_validation(rng):
    p, b, _, _, _ = cone_scene(rng, 10, half_angle=0.87, depth=5.0)
    bad = b.copy()
    bad[3] = 0.0
    with pytest.raises(ValueError, match=r"bearings: .*zero length \(row 3\)"):
        napose.solve_bearings(p, bad)
    bad = b.copy()
    bad[6, 1] = np.nan
    with pytest.raises(ValueError, match=r"bearings: contains NaN or Inf \(row 6\)"):
        napose.solve_bearings(p, bad)
    bad[6, 1] = np.inf
    _raises("bearings", p, bad)
    bad_p = p.copy()
    bad_p[2, 0] = np.nan
    with pytest.raises(ValueError, match=r"object_points: contains NaN or Inf \(row 2\)"):
        napose.solve_bearings(bad_p, b)
    for shape in [(10, 2), (10,), (3, 10), (10, 3, 1)]:
        _raises("bearings", p, np.ones(shape))
    _raises("bearings", p, b[:9])
    _raises("bearings", p, b.astype(complex))
    _raises("object_points", p[:, :2], b)
    _raises("weights", p, b, weights=np.ones(9))
    _raises("weights", p, b, weights=-np.ones(10))
    _raises("weights", p, b, weights=np.zeros(10))
    with pytest.raises(ValueError, match=r"method: 'lhm' is not available for bearings"):
        napose.solve_bearings(p, b, method="lhm")
    _raises("method", p, b, method="nope")
    _raises("tol", p, b, tol=0.0)
    _raises("max_iterations", p, b, max_iterations=0)
