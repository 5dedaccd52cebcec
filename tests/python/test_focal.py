"""napose.refine_focal / solve_focal: the maximum-likelihood pose with the focal length (and k1)
free, for a square-pixel camera with a known principal point.

- Noise-free data, f from 200 to 5000 px, general and tilted planar objects: exact to 1e-9
  (relative focal length, rotation in radians), with and without k1.
- With 1 px noise, solve_focal's cost is at most that of refine_focal started from the truth.
- A planar object seen frontally (the focal length trades against its depth) is "degenerate".
- Bad input raises ValueError naming the argument.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from scenes import random_rotation, rotation_angle

import napose

PP = np.array([480.0, 520.0])
FOCALS = (200.0, 500.0, 1000.0, 2000.0, 5000.0)


def _scene(rng, f, shape="general", n=20, k1=0.0):
    """n points filling most of a 1000 x 1000 px image of focal length f (planes: at most 31 degrees
    off the axis): in a box at depth 4..8 (general) or on a plane through (0, 0, 6) tilted by 40 degrees ("tilted") or facing the camera
    ("frontal"); a random pose; noise-free pixels (radial coefficient k1)."""
    half = 400.0 / f if shape == "general" else min(400.0 / f, 0.6)  # the horizon out of view
    rays = np.column_stack([rng.uniform(-half, half, (n, 2)), np.ones(n)])
    if shape == "general":
        X = rays * rng.uniform(4.0, 8.0, (n, 1))
    else:
        normal = np.array([0.0, -np.sin(0.7), np.cos(0.7)]) if shape == "tilted" else [0, 0, 1.0]
        X = rays * (6.0 * normal[2] / (rays @ normal))[:, None]
    R = random_rotation(rng)
    t = rng.normal(size=3)
    m = X[:, :2] / X[:, 2:]
    pixels = f * (1.0 + k1 * np.sum(m * m, axis=1, keepdims=True)) * m + PP
    return (X - t) @ R, pixels, R, t


@pytest.mark.parametrize("f", FOCALS)
@pytest.mark.parametrize("shape", ["general", "tilted"])
def test_noise_free_is_exact(rng, f, shape):
    p, u, R, t = _scene(rng, f, shape)
    r = napose.solve_focal(p, u, principal_point=PP)
    assert r.success and r.status == "ok"
    assert abs(r.focal_px - f) / f < 1e-9
    assert rotation_angle(r.R, R) < 1e-9
    assert np.linalg.norm(r.t - t) / np.linalg.norm(t) < 1e-8
    assert r.k1 == 0.0 and not r.refine_radial and r.camera.model == "pinhole"
    k1 = -0.05 * (f / 1000.0) ** 2
    p, u, R, t = _scene(rng, f, shape, k1=k1)
    r = napose.solve_focal(p, u, principal_point=PP, refine_radial=True)
    assert r.success and abs(r.focal_px - f) / f < 1e-9 and rotation_angle(r.R, R) < 1e-9
    assert abs(r.k1 - k1) < 1e-8 and r.camera.model == "radtan"
    np.testing.assert_allclose(r.camera.project(p @ R.T + t), u, atol=1e-6)
    start = napose.refine_focal(p, u, R, t, 1.1 * f, principal_point=PP, refine_radial=True)
    assert start.success and abs(start.focal_px - f) / f < 1e-9


@pytest.mark.parametrize("f", FOCALS)
def test_noisy_cost_is_at_most_the_refinement_from_the_truth(rng, f):
    for shape in ("general", "tilted"):
        for radial in (False, True):
            p, u, R, t = _scene(rng, f, shape, n=30, k1=0.04 * (f / 1000.0) ** 2 * radial)
            u = u + rng.normal(size=u.shape)
            k1 = 0.04 * (f / 1000.0) ** 2 * radial
            truth = napose.refine_focal(
                p, u, R, t, f, principal_point=PP, refine_radial=radial, k1=k1
            )
            r = napose.solve_focal(p, u, principal_point=PP, refine_radial=radial)
            assert truth.success and r.success
            assert r.cost <= truth.cost * (1.0 + 1e-9)
            assert r.dof == 60 - 7 - radial


def test_covariance_and_fields(rng):
    p, u, R, t = _scene(rng, 800.0, n=40)
    u = u + rng.normal(size=u.shape)
    r = napose.refine_focal(p, u, R, t, 800.0, principal_point=PP, sigma_px=1.0)
    assert r.success and r.sigma == 1.0 and not r.sigma_estimated and r.loss == "squared"
    C = r.covariance
    assert C.shape == (8, 8) and not C.flags.writeable
    np.testing.assert_array_equal(C, C.T)
    assert np.all(np.linalg.eigvalsh(C[:7, :7]) > 0) and np.all(C[7] == 0) and np.all(C[:, 7] == 0)
    assert 0.1 < np.sqrt(C[6, 6]) < 20.0  # pixels
    assert r.camera_center_covariance.shape == (3, 3)
    np.testing.assert_array_equal(r.principal_point, PP)
    assert "FocalResult(success=True" in repr(r)
    again = pickle.loads(pickle.dumps(r))
    assert again.focal_px == r.focal_px and again.camera.fx == r.focal_px
    np.testing.assert_array_equal(again.covariance, C)
    assert isinstance(r, napose.FocalResult)
    huber = napose.refine_focal(p, u, R, t, 800.0, principal_point=PP, loss="huber")
    assert huber.success and huber.loss == "huber"


def test_statuses(rng):
    for f in (300.0, 3000.0):
        p, u, R, t = _scene(rng, f, "frontal")
        for radial in (False, True):
            assert napose.solve_focal(p, u, principal_point=PP, refine_radial=radial).status == (
                "degenerate"
            )
        assert napose.refine_focal(p, u, R, t, 1.2 * f, principal_point=PP).status == "degenerate"
    p, u, R, t = _scene(rng, 800.0, n=4)
    assert napose.solve_focal(p, u, principal_point=PP).success
    r = napose.solve_focal(p, u, principal_point=PP, refine_radial=True)
    assert not r.success and r.status == "too_few_points"
    r = napose.solve_focal(p[:3], u[:3], principal_point=PP)
    assert r.status == "too_few_points"
    assert napose.solve_focal(p, np.tile(PP, (4, 1)), principal_point=PP).status == "degenerate"
    r = napose.refine_focal(p, u, R, t - [0, 0, 30], 800.0, principal_point=PP)
    assert r.status == "behind_camera"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"principal_point": [np.nan, 0.0]}, "^principal_point: contains NaN or Inf$"),
        ({"principal_point": [1.0, 2.0, 3.0]}, r"^principal_point: expected shape \(2,\)"),
        ({"principal_point": None}, "^principal_point: "),
        ({"focal_px": 0.0}, r"^focal_px: must be a finite number > 0 \(got 0.0\)$"),
        ({"focal_px": -3.0}, r"^focal_px: must be a finite number > 0 \(got -3.0\)$"),
        ({"focal_px": np.inf}, "^focal_px: must be a finite number > 0"),
        ({"focal_px": np.nan}, "^focal_px: must be a finite number > 0"),
        ({"focal_px": "800"}, "^focal_px: "),
        ({"k1": np.nan}, "^k1: must be finite"),
        ({"refine_radial": 1}, "^refine_radial: "),
        ({"loss": "l1"}, "^loss: unknown loss 'l1'"),
        ({"loss_scale_px": 0.0}, "^loss_scale_px: "),
        ({"max_iterations": 0}, "^max_iterations: "),
        ({"sigma_px": -1.0}, "^sigma_px: "),
        ({"weights": -np.ones(10)}, "^weights: must be >= 0"),
        ({"R": np.eye(3) * 2}, "^R: is not a rotation"),
        ({"t": [0.0, np.nan, 1.0]}, "^t: contains NaN or Inf"),
    ],
)
def test_refine_focal_errors(rng, kwargs, message):
    p, u, R, t = _scene(rng, 800.0, n=10)
    arguments = {"R": R, "t": t, "focal_px": 800.0, "principal_point": PP} | kwargs
    R, t, focal_px = arguments.pop("R"), arguments.pop("t"), arguments.pop("focal_px")
    with pytest.raises(ValueError, match=message):
        napose.refine_focal(p, u, R, t, focal_px, **arguments)


def test_solve_focal_errors(rng):
    p, u, _, _ = _scene(rng, 800.0, n=10)
    for kwargs, message in (
        ({"principal_point": [0.0, np.inf]}, "^principal_point: contains NaN or Inf$"),
        ({"principal_point": np.zeros((2, 1))}, "^principal_point: expected shape"),
        ({"principal_point": PP, "refine_radial": "yes"}, "^refine_radial: "),
        ({"principal_point": PP, "weights": np.zeros(10)}, "^weights: are all zero"),
    ):
        with pytest.raises(ValueError, match=message):
            napose.solve_focal(p, u, **kwargs)
    with pytest.raises(ValueError, match="^image_points: "):
        napose.solve_focal(p, u[:9], principal_point=PP)
    with pytest.raises(ValueError, match=r"^object_points: contains NaN or Inf \(row 2\)"):
        q = p.copy()
        q[2, 1] = np.nan
        napose.solve_focal(q, u, principal_point=PP)
    with pytest.raises(TypeError):
        napose.solve_focal(p, u)
