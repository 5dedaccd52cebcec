"""Cross-check against OpenCV's iterative PnP (Levenberg-Marquardt on the pixel reprojection error).

OpenCV's pinhole model has no skew (it ignores K[0, 1]), so these tests use a K with zero skew
(fx != fy and an off-centre principal point remain). cv2 is a test dependency (the "test" extra):
it is imported plainly, so a missing cv2 fails the run instead of skipping it.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import scenes

import napose

K = scenes.make_K(skew=0.0)
# cv2's LM stops at about 1e-10 by default; refine its answer with strict criteria so that the
# comparison judges the minimizer, not OpenCV's stopping rule.
STRICT = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 200, 1e-20)
GEOMETRIES = [("near", "wide"), ("near", "narrow"), ("far", "wide"), ("far", "narrow")]


def cv2_pose(p, pix, refine=True):
    ok, rvec, tvec = cv2.solvePnP(
        p, pix, K, None, useExtrinsicGuess=False, flags=cv2.SOLVEPNP_ITERATIVE
    )
    assert ok
    if refine:
        rvec, tvec = cv2.solvePnPRefineLM(p, pix, K, None, rvec, tvec, STRICT)
    return cv2.Rodrigues(rvec)[0], tvec.ravel()


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.mark.parametrize("distance, fov", GEOMETRIES)
def test_noise_free_agrees_with_opencv(rng, distance, fov):
    for _ in range(25):
        scene = scenes.make_scene(rng, int(rng.integers(6, 200)), distance=distance, fov=fov)
        pix = scenes.to_pixels(scene.image_points, K)
        R_cv, t_cv = cv2_pose(scene.object_points, pix)
        res = napose.solve(scene.object_points, pix, K)
        assert res.success, res.status
        rot, trans = scenes.pose_errors(res.R, res.t, R_cv, t_cv)
        assert rot < 1e-8 and trans < 1e-8, f"{scene.label}: rot {rot:.2e} trans {trans:.2e}"


@pytest.mark.parametrize("distance, fov", GEOMETRIES)
def test_moderate_noise_agrees_with_opencv_within_the_spread(rng, distance, fov):
    """Over 40 noise draws per scene (noise 1e-3 of the image half-width, about 1 px on a
    1000 px image): napose (J of eq. 4, which weights point i by its depth^2) and cv2 (pixel
    reprojection error) are different estimators of the same pose, so they differ at first order
    in the noise, but
    - their difference is smaller than cv2's own spread about the truth (two independent equally
      good estimates would differ by sqrt(2) times it; a solver that lands elsewhere, by far more);
    - napose is about as accurate as cv2 (rms error within 1.5 times cv2's);
    - weighting napose by 1 / depth_i^2 (true depths) makes J equal to cv2's cost to first order:
      the two answers then agree to second order, within 0.1 of the spread.
    Draws where cv2 ends in a wrong local minimum of its own cost, or where an answer is
    erroneous (more than 60 degrees off, the paper's criterion), are left out (at most 10 of 40)."""
    sigma_px = 1e-3 * scenes.image_extent(distance, fov) * K[0, 0]
    for _ in range(3):
        scene = scenes.make_scene(rng, int(rng.integers(12, 40)), distance=distance, fov=fov)
        clean = scenes.to_pixels(scene.image_points, K)
        depth_weights = 1.0 / scene.depths**2
        err_np, err_cv, diff, diff_w = [], [], [], []
        terr_np, terr_cv, tdiff, tdiff_w = [], [], [], []
        dropped = 0
        for _ in range(40):
            pix = clean + rng.normal(0.0, sigma_px, clean.shape)
            R_cv, t_cv = cv2_pose(scene.object_points, pix)
            res = napose.solve(scene.object_points, pix, K)
            res_w = napose.solve(scene.object_points, pix, K, weights=depth_weights)
            assert res.success and res_w.success
            # Judge cv2 by its own objective: when napose's pose has a lower pixel reprojection
            # error than cv2's answer, cv2 stopped in a wrong local minimum of its own cost;
            # such draws say nothing about the agreement of the two minimizers.
            # Likewise, as in the paper, answers more than 60 degrees off are erroneous (on
            # distant, narrow scenes the mirrored pose can fit the noisy data better) and are
            # counted apart rather than averaged in.
            if scenes.reprojection_rms(R_cv, t_cv, scene.object_points, pix, K=K) > (
                scenes.reprojection_rms(res.R, res.t, scene.object_points, pix, K=K)
            ) or max(scenes.rotation_angle(R, scene.R) for R in (R_cv, res.R, res_w.R)) > (
                np.radians(60.0)
            ):
                dropped += 1
                continue
            for store, (Ra, ta, Rb, tb) in (
                ((err_np, terr_np), (res.R, res.t, scene.R, scene.t)),
                ((err_cv, terr_cv), (R_cv, t_cv, scene.R, scene.t)),
                ((diff, tdiff), (res.R, res.t, R_cv, t_cv)),
                ((diff_w, tdiff_w), (res_w.R, res_w.t, R_cv, t_cv)),
            ):
                rot, trans = scenes.pose_errors(Ra, ta, Rb, tb)
                store[0].append(rot)
                store[1].append(trans)
        assert dropped <= 10, f"{scene.label}: {dropped}/40 draws dropped"
        summary = (
            f"{scene.label} ({dropped} draws dropped): rms rot err napose {_rms(err_np):.2e} cv2 {_rms(err_cv):.2e} "
            f"diff {_rms(diff):.2e} depth-weighted diff {_rms(diff_w):.2e}"
        )
        print(summary)
        assert _rms(diff) < _rms(err_cv), summary
        assert _rms(tdiff) < _rms(terr_cv), summary
        assert _rms(err_np) < 1.5 * _rms(err_cv), summary
        assert _rms(terr_np) < 1.5 * _rms(terr_cv), summary
        assert _rms(diff_w) < 0.1 * _rms(err_cv), summary
        assert _rms(tdiff_w) < 0.1 * _rms(terr_cv), summary


def test_rvec_matches_cv2_rodrigues(rng):
    for _ in range(50):
        scene = scenes.make_scene(rng, 10, distance="near", fov="wide", relative_noise=1e-3)
        res = napose.solve(scene.object_points, scene.image_points)
        rvec_cv = cv2.Rodrigues(np.array(res.R))[0].ravel()
        np.testing.assert_allclose(res.rvec, rvec_cv, rtol=0, atol=1e-12)
