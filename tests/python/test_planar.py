"""Planar targets (markers, chessboards): the planar variants of Theorems 4 and 5, Theorem 6, and
the two-fold ambiguity reported as `alternatives` / `ambiguous`."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import scenes
from test_stationarity import newton_decrement_ratio

import napose

ITERATING = ("auto", "perspective+iter", "affine+iter")


def _planar_scene(rng, n, *, distance=6.0, tilt=1.0, noise=0.0, marker=False):
    """n points of a plane in a random world orientation, seen by a camera `distance` away whose
    axis makes a random angle (scaled by `tilt`, 0 = fronto-parallel) with the plane's normal.
    marker=True: the 4 corners of a square."""
    if marker:
        q = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    else:
        q = np.column_stack([rng.uniform(-1, 1, (n, 2)), np.zeros(n)])
    plane_R = scenes.random_rotation(rng)
    origin = rng.normal(size=3)
    p = q @ plane_R.T + origin
    view = scenes.exp_so3(
        np.array([tilt * rng.normal(0, 0.5), tilt * rng.normal(0, 0.5), rng.uniform(-np.pi, np.pi)])
    )
    R = view @ plane_R.T
    t = np.array([rng.normal(0, 0.2), rng.normal(0, 0.2), distance]) - R @ origin
    assert np.all(scenes.camera_points(R, t, p)[:, 2] > 0)
    d = scenes.project(R, t, p)
    return p, d + rng.normal(0.0, noise, d.shape), R, t


@pytest.mark.parametrize("method", ITERATING + ("perspective",))
@pytest.mark.parametrize("n", [4, 5, 10, 100])
def test_noise_free_planar_is_exact(rng, method, n):
    for _ in range(20):
        p, d, R, t = _planar_scene(rng, n, marker=(n == 4 and bool(rng.integers(2))))
        res = napose.solve(p, d, method=method)
        rot, trans = scenes.pose_errors(res.R, res.t, R, t)
        assert res.success, res.status
        # Theorem 5 alone is exact up to its conditioning (test_exactness.py); planar scenes at
        # 6 units are well conditioned.
        bound = 1e-6 if method == "perspective" else 1e-8
        assert rot < bound and trans < bound, (method, n, rot, trans)
        assert not res.ambiguous


def test_noise_free_planar_affine_is_exact_on_affine_data(rng):
    for _ in range(20):
        p, _, R, t = _planar_scene(rng, 10)
        res = napose.solve(p, scenes.project_affine(R, t, p), method="affine")
        rot, trans = scenes.pose_errors(res.R, res.t, R, t)
        # Two poses explain weak-perspective data of a plane equally well; napose returns the one
        # of least J (4), which on exact affine data may be either: accept the truth or its mirror.
        assert res.success
        assert rot < 1e-9 or res.alternatives == []


def test_lhm_refuses_planar(rng):
    p, d, _, _ = _planar_scene(rng, 10)
    res = napose.solve(p, d, method="lhm")
    assert not res.success and res.status == "planar_unsupported"


@pytest.mark.parametrize("method", ITERATING)
def test_alternative_is_the_other_refined_local_minimum(rng, method):
    """With noise, an oblique view: the alternative is a distinct pose, costs at least as much as the
    result, and is itself a fixed point of Theorem 6 (perspective+iter started there stays)."""
    found = 0
    for _ in range(30):
        p, d, _, _ = _planar_scene(rng, 8, noise=1e-3)
        res = napose.solve(p, d, method=method)
        assert res.success
        assert len(res.alternatives) <= 1
        for alt in res.alternatives:
            found += 1
            assert scenes.rotation_angle(alt.R, res.R) > 1e-4
            if alt.success:
                assert alt.cost >= res.cost * (1 - 1e-9)
            assert alt.alternatives == []
            ratio = 1.0 + 6.0 / (2 * len(p) - 6)  # the likelihood-ratio rule of pose.hpp
            assert res.ambiguous == (alt.success and alt.cost < ratio * res.cost)
            # A stationary point of J, like the result itself.
            assert newton_decrement_ratio(alt.R, alt.t, p, d) < 1e-10
    assert found >= 20, found


def test_ambiguity_is_flagged_where_views_are_ambiguous(rng):
    """A small, nearly fronto-parallel marker far away with noise is the classic ambiguous case;
    a large oblique board close up is not. When noise makes napose's pose the wrong one of the two
    minima (the alternative is nearer the truth), the flag is mostly up."""
    flagged_hard = flagged_easy = flips = flips_flagged = 0
    trials = 300
    for _ in range(trials):
        p, d, R, t = _planar_scene(rng, 4, distance=20.0, tilt=0.15, noise=5e-4, marker=True)
        res = napose.solve(p, d)
        flagged_hard += res.ambiguous
        if res.alternatives and (
            scenes.rotation_angle(res.alternatives[0].R, R) < scenes.rotation_angle(res.R, R)
        ):
            flips += 1
            flips_flagged += res.ambiguous
        p, d, R, t = _planar_scene(rng, 50, distance=4.0, tilt=2.0, noise=2e-4)
        flagged_easy += napose.solve(p, d).ambiguous
    assert flips >= 10, flips
    assert flips_flagged >= 0.6 * flips, (flips_flagged, flips)
    assert flagged_hard >= 0.05 * trials, flagged_hard
    assert flagged_easy <= 0.01 * trials, flagged_easy


def test_ambiguity_flag_scales_with_the_number_of_points(rng):
    """A far board of 35 points seen obliquely, 1 px of noise at f = 800: the data mostly tell the
    two minima apart. The flag stays down on most views where the pick is right and is up on most
    flips, where a fixed cost ratio of 4 (the 4-point rule) flagged every view."""
    trials = 300
    right = flagged_right = ratio4_right = flips = flagged_flips = 0
    for _ in range(trials):
        p, d, R, t = _planar_scene(rng, 35, distance=20.0, tilt=1.5, noise=1.25e-3)
        res = napose.solve(p, d)
        if not res.alternatives:
            continue
        alt = res.alternatives[0]
        if scenes.rotation_angle(res.R, R) > scenes.rotation_angle(alt.R, R):
            flips += 1
            flagged_flips += res.ambiguous
            continue
        right += 1
        flagged_right += res.ambiguous
        ratio4_right += alt.success and alt.cost < 4.0 * res.cost
    assert right >= 0.8 * trials, right
    assert flagged_right <= 0.2 * right, (flagged_right, right)
    assert ratio4_right >= 0.8 * right, (ratio4_right, right)
    assert flips >= 5, flips
    assert flagged_flips >= 0.6 * flips, (flagged_flips, flips)


def test_as_accurate_as_opencv_ippe(rng):
    """Against cv2's IPPE (the planar solver users pick) on the same noisy views: napose's rotation
    error, RMS over views, is no worse than IPPE's by more than 5 %, and it picks the right one
    of the two poses at least as often (up to 2 views in 200)."""
    errors = {"napose": [], "ippe": []}
    right = {"napose": 0, "ippe": 0}
    for k in range(200):
        marker = bool(k % 2)
        p, d, R, t = _planar_scene(
            rng, 4 if marker else 20, distance=8.0, tilt=1.0, noise=1e-3, marker=marker
        )
        res = napose.solve(p, d)
        ok, rvec, _ = cv2.solvePnP(p, d, np.eye(3), None, flags=cv2.SOLVEPNP_IPPE)
        assert ok and res.success
        for name, R_est in (("napose", res.R), ("ippe", cv2.Rodrigues(rvec)[0])):
            angle = scenes.rotation_angle(R_est, R)
            right[name] += angle < 0.3
            if angle < 0.3:
                errors[name].append(angle)
    rms = {name: float(np.sqrt(np.mean(np.square(e)))) for name, e in errors.items()}
    assert rms["napose"] <= 1.05 * rms["ippe"], rms
    assert right["napose"] >= right["ippe"] - 2, right
