"""Nearly flat objects (issue 13, item 1): a success of `auto` is never a pose whose J is
materially above the global minimum of J among the poses with every point in front.

Objects whose thickness is 1e-6 .. 1e-1 of their width lie between the planar threshold
(docs/math.md#sec-6-1) and a well-conditioned general Omega: Omega's smallest eigenvalues are those
of the plane (tiny) and of vec(R) (the noise), and the eigenvector starts are mixtures. Before the
fix, about 4 % of such scenes at 0.5-2 px gave `ok` with rotations 60-166 degrees off and 10-500
times the J of the right pose: the right minimum had been reached only as its flip, behind the
camera, and `auto` preferred a candidate in front of much larger J (docs/math.md#sec-7-3).

The reference is computed here, independently of the library: Omega = F^T F from the paper's F
(scenes.theorem5_F; for bearings the same with B_i = I - b_i b_i^T), and Theorem 6's update from
REFERENCE_STARTS random rotations, vectorized, keeping the least J with every point in front.
"""

from __future__ import annotations

import numpy as np
import pytest

import napose

N_POINTS = 50
F_PX = 800.0
DISTANCE = 6.0
REFERENCE_STARTS = 64
REFERENCE_ITERATIONS = 60
# A success may cost more than the reference by no more than the data can tell apart: the
# ambiguity statistic (docs/math.md#sec-6-6), J < (1 + 6 / (2n - 6)) J_ref (1.064 at n = 50), plus
# the rounding of J (1e-12 of Omega's trace) for noise-free data, where J_ref is about 0. The
# failures this test is for cost 10 to 500 times J_ref.
COST_RATIO = 1.0 + 6.0 / (2 * N_POINTS - 6)
ROUNDING = 1e-12


def _hat_batch(W: np.ndarray) -> np.ndarray:
    H = np.zeros(W.shape[:-1] + (3, 3))
    H[..., 0, 1], H[..., 0, 2], H[..., 1, 2] = -W[..., 2], W[..., 1], -W[..., 0]
    return H - np.swapaxes(H, -1, -2)


def _exp_batch(W: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(W, axis=-1)[..., None, None]
    H = _hat_batch(W)
    safe = np.where(theta > 1e-12, theta, 1.0)
    a = np.where(theta > 1e-12, np.sin(theta) / safe, 1.0)
    b = np.where(theta > 1e-12, (1.0 - np.cos(theta)) / safe**2, 0.5)
    return np.eye(3) + a * H + b * (H @ H)


def _random_rotations(rng: np.random.Generator, k: int) -> np.ndarray:
    q = rng.normal(size=(k, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = 2.0 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), q[:, 0])[:, None]
    axis = q[:, 1:] / np.linalg.norm(q[:, 1:], axis=1, keepdims=True)
    return _exp_batch(axis * w)


def _system(p: np.ndarray, B: np.ndarray):
    """(Omega, t(R)) of J = sum_i |B_i (R p_i + t)|^2 (eq. 13 with Q_i = B_i^T B_i): pinhole,
    B_i = P2 - d_i zeta^T; bearings, B_i = I - b_i b_i^T."""
    Q = np.swapaxes(B, 1, 2) @ B
    N = np.zeros((len(p), 3, 9))
    for r in range(3):
        N[:, r, 3 * r : 3 * r + 3] = p
    QN = Q @ N
    beta = np.linalg.inv(Q.sum(axis=0))
    T = QN.sum(axis=0)
    omega = np.einsum("nki,nkj->ij", N, QN) - T.T @ beta @ T
    return 0.5 * (omega + omega.T), lambda R: -beta @ T @ R.reshape(9)


def reference_cost(p: np.ndarray, B: np.ndarray, depth, rng: np.random.Generator) -> float:
    """The least J over Theorem 6's limits from REFERENCE_STARTS random starts among the poses
    (R, t(R)) with depth(X) > 0 for every point X = R p_i + t: the global minimum of J among the
    poses with every point in front, up to the density of the starts."""
    omega, translation = _system(p, B)
    R = _random_rotations(rng, REFERENCE_STARTS)
    E = _hat_batch(np.eye(3))
    for _ in range(REFERENCE_ITERATIONS):
        L = np.concatenate(
            [(E[None] @ R[:, None]).reshape(len(R), 3, 9), R.reshape(len(R), 1, 9)], axis=1
        )
        _, V = np.linalg.eigh(L @ omega @ np.swapaxes(L, 1, 2))
        q = V[:, :, 0] * np.where(V[:, 3:, 0] < 0.0, -1.0, 1.0)
        norm = np.linalg.norm(q[:, :3], axis=1, keepdims=True)
        angle = np.arctan2(norm, q[:, 3:])
        R = _exp_batch(q[:, :3] / np.where(norm > 0.0, norm, 1.0) * angle) @ R
    costs = np.einsum("ki,ij,kj->k", R.reshape(-1, 9), omega, R.reshape(-1, 9))
    for k in np.argsort(costs):
        if (depth(p @ R[k].T + translation(R[k])) > 0.0).all():
            return float(costs[k]), float(np.trace(omega))
    return np.inf, float(np.trace(omega))


NUM_SCENES = 160


def _scenes():
    """(p, pixels, K, thickness): 50 points uniform in [-1, 1]^2 x [-h, h], thickness 2h of
    1e-6 .. 1e-1 of the width 2 (log-uniform), a uniform random rotation, DISTANCE in front of an
    f = 800 px camera, noise 0 (one scene in 8) or uniform in 0 .. 2 px."""
    rng = np.random.default_rng(13)
    K = np.array([[F_PX, 0.0, 320.0], [0.0, F_PX, 240.0], [0.0, 0.0, 1.0]])
    out = []
    for k in range(NUM_SCENES):
        ratio = 10.0 ** rng.uniform(-6.0, -1.0)
        p = rng.uniform(-1.0, 1.0, (N_POINTS, 3)) * [1.0, 1.0, ratio]
        R = _random_rotations(rng, 1)[0]
        X = p @ R.T + [0.0, 0.0, DISTANCE]
        noise = 0.0 if k % 8 == 0 else rng.uniform(0.0, 2.0)
        pixels = X[:, :2] / X[:, 2:] * F_PX + K[:2, 2] + rng.normal(0.0, noise, (N_POINTS, 2))
        out.append((p, pixels, K, ratio))
    return out


SCENES = _scenes()


def _pinhole_B(d: np.ndarray) -> np.ndarray:
    B = np.zeros((len(d), 2, 3))
    B[:, 0, 0] = B[:, 1, 1] = 1.0
    B[:, :, 2] = -d
    return B


@pytest.fixture(scope="module")
def pinhole_references():
    rng = np.random.default_rng(131)
    out = []
    for p, pixels, K, _ in SCENES:
        d = (pixels - K[:2, 2]) / F_PX
        out.append(reference_cost(p, _pinhole_B(d), lambda X: X[:, 2], rng))
    return out


def _unit_bearings(pixels: np.ndarray, K: np.ndarray) -> np.ndarray:
    b = np.column_stack([(pixels - K[:2, 2]) / F_PX, np.ones(len(pixels))])
    return b / np.linalg.norm(b, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def bearing_references():
    rng = np.random.default_rng(132)
    out = []
    for p, pixels, K, _ in SCENES:
        b = _unit_bearings(pixels, K)
        B = np.eye(3) - b[:, :, None] * b[:, None, :]
        out.append(reference_cost(p, B, lambda X, b=b: (X * b).sum(axis=1), rng))
    return out


def _false_successes(successes, costs, references) -> list[str]:
    """The scenes whose success costs more than the reference allows."""
    bad = []
    for k, (success, cost, (reference, trace)) in enumerate(zip(successes, costs, references)):
        if success and cost > COST_RATIO * reference + ROUNDING * trace:
            bad.append(
                f"scene {k} (thickness {SCENES[k][3]:.1e}): J {cost:.3e}, reference {reference:.3e}"
            )
    return bad


def test_solve_success_is_never_above_the_global_minimum_in_front(pinhole_references):
    results = [napose.solve(p, pixels, K) for p, pixels, K, _ in SCENES]
    bad = _false_successes(
        [r.success for r in results], [r.cost for r in results], pinhole_references
    )
    assert not bad, "\n".join(bad)


def test_solve_batch_success_is_never_above_the_global_minimum_in_front(pinhole_references):
    batch = napose.solve_batch(
        [s[0] for s in SCENES], [s[1] for s in SCENES], np.array([s[2] for s in SCENES])
    )
    bad = _false_successes(batch.success, batch.cost, pinhole_references)
    assert not bad, "\n".join(bad)


def test_solve_bearings_success_is_never_above_the_global_minimum_in_front(bearing_references):
    results = [napose.solve_bearings(p, _unit_bearings(pixels, K)) for p, pixels, K, _ in SCENES]
    bad = _false_successes(
        [r.success for r in results], [r.cost for r in results], bearing_references
    )
    assert not bad, "\n".join(bad)


def test_a_pose_in_front_far_above_one_behind_is_no_success():
    """The images of the mirror image of an object (a left-handed world frame, say): no pose in
    front fits them, and a pose behind the camera fits them exactly (the mirror's points
    reflected through the camera centre, -X, are a rotation of the object's). Before the rule of
    docs/math.md#sec-7-2, `auto` returned the best pose in front as a success (4.8 to 21 px RMS,
    median 17, at f = 800 px with 0.5 px of noise)."""
    rng = np.random.default_rng(1302)
    for _ in range(30):
        n = int(rng.integers(6, 60))
        p = rng.uniform(-1.0, 1.0, (n, 3))
        X = (p * [1.0, 1.0, -1.0]) @ _random_rotations(rng, 1)[0].T + [0.0, 0.0, DISTANCE]
        d = X[:, :2] / X[:, 2:] + rng.normal(0.0, 0.5 / F_PX, (n, 2))
        b = np.column_stack([d, np.ones(n)])
        for r in (napose.solve(p, d), napose.solve_bearings(p, b)):
            assert r.status == "behind_camera"
            assert len(r.alternatives) == 1 and r.alternatives[0].status == "ok"
            assert r.alternatives[0].cost > 2.0 * r.cost


# The single-start methods (docs/math.md#sec-7-7) are the paper's: they may converge to a local
# minimum, but not with status ok when the flip or the mirror of their pose reaches a pose in front
# far below it (docs/math.md#sec-7-2: J_high - J_low > F(1, k; 1 - 1e-6) J_low / k, k = 2n - 6;
# the quantile as far_below_statistic, solve.hpp, gives 1.292 at n = 50). Before the fix, 37 of
# these 160 scenes gave affine+iter (pinhole) an ok above that; 7 perspective+iter, 4 lhm (J 0.3
# to 6.5, 24 to 470 times the reference or on exact data), and with bearings 36 and 6.
SINGLE_START_METHODS = ("affine+iter", "perspective+iter", "lhm")
_K = 2 * N_POINTS - 6
FAR_BELOW_RATIO = 1.0 + (23.93 + 300.0 / _K + 2800.0 / _K**2) / _K
# LHM stops at a relative decrease of 1e-5 (objpose.m's TOL), which on exact data leaves its J at
# up to 1e-8 above 0: the floor of a success's J for LHM.
LHM_FLOOR = 1e-6


def _check_single_start(results, references) -> list[str]:
    """The scenes whose success costs far more than the reference, and the local minima whose
    alternative is not a better pose in front."""
    bad = []
    for k, (r, (reference, trace)) in enumerate(zip(results, references)):
        floor = LHM_FLOOR if r.method == "lhm" else ROUNDING * trace
        if r.success and r.cost > FAR_BELOW_RATIO * reference + floor:
            bad.append(
                f"scene {k} (thickness {SCENES[k][3]:.1e}): {r.method} ok with J "
                f"{r.cost:.3e}, reference {reference:.3e}"
            )
        if r.status == "local_minimum":
            if not (
                len(r.alternatives) == 1
                and r.alternatives[0].status == "ok"
                and r.alternatives[0].cost < r.cost
            ):
                bad.append(f"scene {k}: local_minimum without a better alternative in front")
    return bad


@pytest.mark.parametrize("method", SINGLE_START_METHODS)
def test_single_start_success_is_never_far_above_the_global_minimum_in_front(
    method, pinhole_references
):
    results = [napose.solve(p, pixels, K, method=method) for p, pixels, K, _ in SCENES]
    bad = _check_single_start(results, pinhole_references)
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("method", ("affine+iter", "perspective+iter"))
def test_single_start_bearings_success_is_never_far_above_the_global_minimum_in_front(
    method, bearing_references
):
    results = [
        napose.solve_bearings(p, _unit_bearings(pixels, K), method=method)
        for p, pixels, K, _ in SCENES
    ]
    bad = _check_single_start(results, bearing_references)
    assert not bad, "\n".join(bad)
