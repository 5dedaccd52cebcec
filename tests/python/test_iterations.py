"""The paper's iteration-count claim (Section V): the new iteration needs about one or two steps
on average where Lu-Hager-Mjolsness needs tens (Table I: AF+iter 1.00 vs LHM 32.7; Table II:
Per+iter 1.54 vs LHM 42.2).

Protocol (the issue's choice; the paper gives no n or noise level): f = 1, n = 6, p ~ N(0, I),
t_x, t_y ~ N(0, 10^2); Table I: t_z = 1000 + N(0, 10^2), noise 2e-5; Table II: t_z = |N(0, 10^2)|,
noise 1e-3 (scenes.make_paper_scene).

Tolerance: the paper stops Theorem 6 "to match the default accuracy of" LHM, without a number.
napose's default (|w|/alpha < 1e-12) is far stricter than LHM's (relative decrease of its error
< 1e-5), so the comparison with LHM uses a loosely calibrated MATCHED_TOL = 1e-2 on |w|/alpha, and
test_matched_tol_is_at_least_as_accurate_as_lhm checks the calibration: at that tol Theorem 6 ends
at least as close to its own converged answer as LHM's default run ends to LHM's converged answer
(median and mean over the same scenes). The default tol is checked separately with a looser bound.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scenes

import napose

TRIALS = 200
MATCHED_TOL = 1e-2
PAPER_METHOD = {"I": "affine+iter", "II": "perspective+iter"}


@functools.cache
def _paper_scenes(table):
    rng = np.random.default_rng({"I": 101, "II": 202}[table])
    return tuple(scenes.make_paper_scene(rng, table) for _ in range(TRIALS))


def _runs(table, method, **kwargs):
    return [
        napose.solve(s.object_points, s.image_points, method=method, **kwargs)
        for s in _paper_scenes(table)
    ]


def _mean_iterations(table, method, **kwargs):
    return float(np.mean([r.iterations for r in _runs(table, method, **kwargs)]))


def _distances(a, b):
    return np.array([scenes.rotation_angle(x.R, y.R) for x, y in zip(a, b)])


@pytest.mark.parametrize("table", ["I", "II"])
def test_matched_tol_is_at_least_as_accurate_as_lhm(table):
    method = PAPER_METHOD[table]
    ours = _distances(_runs(table, method, tol=MATCHED_TOL), _runs(table, method))
    lhm = _distances(_runs(table, "lhm"), _runs(table, "lhm", tol=1e-14, max_iterations=100000))
    assert np.median(ours) <= np.median(lhm), (np.median(ours), np.median(lhm))
    assert np.mean(ours) <= np.mean(lhm), (np.mean(ours), np.mean(lhm))


@pytest.mark.parametrize("table, method", [("I", "affine+iter"), ("II", "perspective+iter")])
def test_theorem6_needs_one_or_two_steps_at_matched_tolerance(table, method):
    mean = _mean_iterations(table, method, tol=MATCHED_TOL)
    assert 1.0 <= mean <= 2.5, f"table {table} {method}: mean iterations {mean:.2f}"


@pytest.mark.parametrize("table", ["I", "II"])
def test_lhm_needs_tens_of_steps(table):
    mean = _mean_iterations(table, "lhm")
    assert mean >= 10.0, f"table {table} lhm: mean iterations {mean:.2f}"


@pytest.mark.parametrize("table, method", [("I", "affine+iter"), ("II", "perspective+iter")])
def test_theorem6_far_fewer_steps_than_lhm(table, method):
    ours = _mean_iterations(table, method, tol=MATCHED_TOL)
    lhm = _mean_iterations(table, "lhm")
    assert ours * 5.0 < lhm, f"table {table}: {method} {ours:.2f} vs lhm {lhm:.2f}"


@pytest.mark.parametrize("table, method", [("I", "affine+iter"), ("II", "perspective+iter")])
def test_theorem6_default_tol_mean_is_small(table, method):
    mean = _mean_iterations(table, method)
    assert mean < 10.0, f"table {table} {method}: mean iterations {mean:.2f} at the default tol"


def test_closed_forms_count_no_iterations(rng):
    for table in ("I", "II"):
        scene = scenes.make_paper_scene(rng, table)
        for method in ("affine", "perspective"):
            res = napose.solve(scene.object_points, scene.image_points, method=method)
            assert res.iterations == 0
            assert res.total_iterations == 0


def test_iterations_respect_max_iterations(rng):
    """max_iterations caps the count, and hitting the cap before the stopping rule holds is
    reported as not_converged (tol is tiny so that a single step cannot satisfy it)."""
    hit_cap = 0
    for _ in range(30):
        scene = scenes.make_scene(rng, 10, distance="near", fov="wide", relative_noise=1e-2)
        for method in ("perspective+iter", "affine+iter", "lhm"):
            res = napose.solve(
                scene.object_points, scene.image_points, method=method, max_iterations=1, tol=1e-300
            )
            assert res.iterations <= 1
            if res.iterations == 1:
                hit_cap += 1
                assert res.status == "not_converged", (method, res.status)
                assert not res.success
    assert hit_cap > 0


def test_auto_total_iterations_cover_its_refinements(rng):
    for _ in range(20):
        scene = scenes.make_paper_scene(rng, "II")
        res = napose.solve(scene.object_points, scene.image_points)
        assert res.total_iterations >= res.iterations >= 0
