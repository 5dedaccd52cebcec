"""``napose reproduce``: the paper's experiment end to end, on a few hundred trials.

The full-size run (docs/reproduction.md) is not a test; these runs are small, so the bounds on the
reproduced cells are generous. They check the JSON schema, determinism, the calibration, the
figures and CSV files, and the qualitative claims: LHM needs >= 10 times the iterations of the new
iteration, Table I affine and napose auto have 0 % erroneous, and in Table II napose auto has
fewer erroneous trials than every paper column.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

import napose
from napose.tools.cli import main
from napose.tools.common import exp_so3, rotation_error_deg
from napose.tools.reproduce import cli as reproduce_cli
from napose.tools.reproduce.calibration import TOL_GRID, calibrate
from napose.tools.reproduce.methods import PAPER_METHODS, PEER_METHODS, build_methods
from napose.tools.reproduce.protocol import Protocol, scene
from napose.tools.reproduce.runner import make_pool, run_table

TRIALS = 300
METHODS_JSON = (
    "affine",
    "perspective",
    "affine+iter",
    "perspective+iter",
    "lhm",
    "auto",
    "opencv-sqpnp",
    "opencv-epnp",
    "opencv-iterative",
    "poselib",
)
CELLS = (
    "erroneous_pct",
    "mean_iterations",
    "rms_theta_deg",
    "rms_x_m",
    "rms_y_m",
    "rms_z_m",
    "refused",
)
HAVE_PEERS = all(importlib.util.find_spec(m) is not None for m in ("cv2", "poselib"))


@pytest.fixture(scope="module")
def full_run(tmp_path_factory) -> dict:
    """Both tables, all columns (peers when installed), 2 workers, as the console script runs."""
    path = tmp_path_factory.mktemp("reproduce") / "run.json"
    code = main(
        [
            "reproduce",
            "--trials",
            str(TRIALS),
            "--seed",
            "3",
            "--workers",
            "2",
            "--calibration-trials",
            "200",
            "--quiet",
            "--json",
            str(path),
        ]
    )
    assert code == 0
    return json.loads(path.read_text())


# ---------------------------------------------------------------------------------------------
# the JSON document
# ---------------------------------------------------------------------------------------------


def test_json_schema(full_run):
    protocol = full_run["protocol"]
    for key in (
        "n",
        "point_sd",
        "txy_sd",
        "tz_mean_i",
        "tz_sd",
        "sigma_i",
        "sigma_ii",
        "erroneous_deg",
        "seed",
        "trials",
        "versions",
        "iter_tol",
        "calibration",
        "command",
        "distribution",
    ):
        assert key in protocol, key
    assert protocol["seed"] == 3 and protocol["trials"] == TRIALS
    assert protocol["n"] == 6 and protocol["sigma_i"] == 2e-5 and protocol["sigma_ii"] == 1e-3
    assert protocol["versions"]["napose"] == napose.__version__
    expected = METHODS_JSON if HAVE_PEERS else METHODS_JSON[:6]
    assert set(full_run["tables"]) == {"I", "II"}
    for table in ("I", "II"):
        assert tuple(full_run["tables"][table]) == expected
        for method, cells in full_run["tables"][table].items():
            for key in CELLS:
                assert key in cells, (table, method, key)
            assert 0.0 <= cells["erroneous_pct"] <= 100.0
            assert isinstance(cells["refused"], int)
        assert 0 < protocol["iter_tol"][table] <= 1.0
        assert protocol["calibration"][table]["tol"] == protocol["iter_tol"][table]
    paper = full_run["paper"]
    assert paper["I"]["affine+iter"]["mean_iterations"] == 1.00
    assert paper["I"]["lhm"]["mean_iterations"] == 32.7
    assert paper["II"]["perspective+iter"]["erroneous_pct"] == 6.95
    assert paper["II"]["lhm"]["mean_iterations"] == 42.2
    assert paper["printed"]["I"] == ["affine", "perspective", "affine+iter", "lhm"]
    assert paper["printed"]["II"] == ["affine", "perspective", "perspective+iter", "lhm"]
    assert all(set(c) == {"id", "table", "claim", "holds", "detail"} for c in full_run["claims"])


def test_command_reproduces_itself(full_run):
    command = full_run["protocol"]["command"]
    assert command.startswith("napose reproduce --trials 300 --seed 3 ")


# ---------------------------------------------------------------------------------------------
# the paper's claims and where napose beats it (generous bounds: 300 trials)
# ---------------------------------------------------------------------------------------------


def test_iteration_ratio(full_run):
    for table, column in (("I", "affine+iter"), ("II", "perspective+iter")):
        cells = full_run["tables"][table]
        ratio = cells["lhm"]["mean_iterations"] / cells[column]["mean_iterations"]
        assert ratio >= 10.0, (table, ratio)
        assert 1.0 <= cells[column]["mean_iterations"] <= 3.0
        assert 20.0 <= cells["lhm"]["mean_iterations"] <= 70.0


def test_paper_columns_land_near_the_paper(full_run):
    one, two = full_run["tables"]["I"], full_run["tables"]["II"]
    assert one["affine"]["erroneous_pct"] == 0.0
    assert one["affine+iter"]["erroneous_pct"] == 0.0
    assert one["lhm"]["erroneous_pct"] <= 1.0
    assert 55.0 <= one["perspective"]["erroneous_pct"] <= 85.0
    assert 1.5 <= one["affine"]["rms_theta_deg"] <= 2.5
    assert 0.9 <= one["affine+iter"]["rms_theta_deg"] <= 1.5
    assert 10.0 <= one["affine"]["rms_z_m"] <= 17.0
    assert 6.0 <= one["affine+iter"]["rms_z_m"] <= 10.5
    assert 35.0 <= two["affine"]["erroneous_pct"] <= 65.0
    assert 3.0 <= two["perspective"]["erroneous_pct"] <= 16.0
    assert 2.0 <= two["perspective+iter"]["erroneous_pct"] <= 12.0
    assert 8.0 <= two["lhm"]["erroneous_pct"] <= 22.0
    assert two["perspective+iter"]["rms_theta_deg"] <= 1.0


def test_the_iteration_is_as_accurate_as_lhm(full_run):
    one = full_run["tables"]["I"]
    assert one["affine+iter"]["rms_theta_deg"] <= 1.05 * one["lhm"]["rms_theta_deg"]
    claims = {(c["id"], c["table"]): c for c in full_run["claims"]}
    assert claims[("iter-matches-lhm", "I")]["holds"] is True
    assert claims[("iter-matches-lhm", "II")]["holds"] is True


def test_auto_beats_the_paper(full_run):
    one, two = full_run["tables"]["I"], full_run["tables"]["II"]
    assert one["auto"]["erroneous_pct"] == 0.0
    paper_columns = [two[m]["erroneous_pct"] for m in PAPER_METHODS]
    assert two["auto"]["erroneous_pct"] < min(paper_columns)
    assert two["auto"]["erroneous_pct"] < 6.95
    for table in ("I", "II"):
        best = min(full_run["tables"][table][m]["rms_theta_deg"] for m in PAPER_METHODS)
        assert full_run["tables"][table]["auto"]["rms_theta_deg"] <= 1.2 * best
        assert full_run["tables"][table]["auto"]["mean_iterations"] <= 32.7


@pytest.mark.skipif(not HAVE_PEERS, reason="OpenCV and PoseLib are not installed")
def test_peers_on_the_same_trials(full_run):
    one, two = full_run["tables"]["I"], full_run["tables"]["II"]
    # OpenCV's SQPNP refuses Table I's tiny image spread: reported, counted as erroneous.
    assert one["opencv-sqpnp"]["refused"] > 0
    assert one["opencv-sqpnp"]["erroneous_pct"] >= 100.0 * one["opencv-sqpnp"]["refused"] / TRIALS
    assert one["opencv-sqpnp"]["refusal_reasons"]
    assert two["auto"]["erroneous_pct"] <= two["opencv-sqpnp"]["erroneous_pct"] + 1.0
    for method in PEER_METHODS:
        assert two[method]["mean_iterations"] is None


# ---------------------------------------------------------------------------------------------
# protocol, determinism, calibration
# ---------------------------------------------------------------------------------------------


def test_trials_are_independent_and_repeatable():
    protocol = Protocol()
    a = scene(protocol, 5, "II", 17)
    b = scene(protocol, 5, "II", 17)
    c = scene(protocol, 5, "II", 18)
    d = scene(protocol, 5, "I", 17)
    np.testing.assert_array_equal(a.image_points, b.image_points)
    assert not np.allclose(a.object_points, c.object_points)
    assert not np.allclose(a.object_points, d.object_points)
    assert a.object_points.shape == (6, 3) and a.image_points.shape == (6, 2)
    assert 950.0 < d.t[2] < 1050.0 and a.t[2] >= 0.0


def test_noise_free_scenes_are_solved_exactly():
    protocol = Protocol(sigma_i=0.0, sigma_ii=0.0)
    for table in ("I", "II"):
        s = scene(protocol, 0, table, 1)
        result = napose.solve(s.object_points, s.image_points, method="perspective+iter")
        assert rotation_error_deg(result.R, s.R) < 1e-5


def test_noise_sweep_keeps_geometry():
    base = scene(Protocol(), 2, "I", 4)
    louder = scene(Protocol().with_sigma("I", 4e-5), 2, "I", 4)
    np.testing.assert_array_equal(base.object_points, louder.object_points)
    x_cam = base.object_points @ base.R.T + base.t
    clean = x_cam[:, :2] / x_cam[:, 2:]
    np.testing.assert_allclose(
        louder.image_points - clean, 2.0 * (base.image_points - clean), rtol=1e-6, atol=1e-12
    )


def test_rotation_error_is_precise_for_small_angles():
    R = exp_so3(np.array([0.3, -1.0, 2.0]))
    dR = exp_so3(np.array([1e-9, 0.0, 0.0]))
    assert rotation_error_deg(dR @ R, R) == pytest.approx(np.degrees(1e-9), rel=1e-6)
    assert rotation_error_deg(exp_so3(np.array([0.0, np.pi, 0.0])), np.eye(3)) == pytest.approx(180)


def test_results_do_not_depend_on_the_workers():
    names = ("perspective+iter", "lhm", "auto")
    alone = run_table(Protocol(), 7, "II", 60, names, 0.03)
    with make_pool(2) as pool:
        pooled = run_table(Protocol(), 7, "II", 60, names, 0.03, pool)
    for name in names:
        np.testing.assert_array_equal(
            alone.methods[name].rotation_deg, pooled.methods[name].rotation_deg
        )
        np.testing.assert_array_equal(
            alone.methods[name].iterations, pooled.methods[name].iterations
        )
    assert alone.summaries() == pooled.summaries()


def test_calibration_matches_lhm_accuracy():
    c = calibrate(Protocol(), "II", seed=0, trials=120)
    assert c.tol in TOL_GRID
    assert c.kept > 60
    rows = sorted(c.grid, key=lambda r: r.tol)
    chosen = rows.index(c.chosen())
    assert all(r.median_deg <= c.lhm_median_deg for r in rows[: chosen + 1])
    if chosen + 1 < len(rows):
        assert rows[chosen + 1].median_deg > c.lhm_median_deg
    assert c.lhm_mean_iterations > 10.0 * c.chosen().mean_iterations


# ---------------------------------------------------------------------------------------------
# the command line: options, peers missing, figures, errors
# ---------------------------------------------------------------------------------------------


def _raise(error: Exception):
    def call(*args, **kwargs):
        raise error

    return call


def test_opencv_refusing_the_data_is_a_refused_trial(monkeypatch):
    cv2 = pytest.importorskip("cv2")
    trial = scene(Protocol(), 0, "I", 0)
    monkeypatch.setattr(cv2, "solvePnP", _raise(cv2.error("the data")))
    outcome = build_methods(["opencv-sqpnp"], 1e-6)["opencv-sqpnp"](
        trial.object_points, trial.image_points
    )
    assert outcome.status == "refused" and "the data" in outcome.refusal


@pytest.mark.parametrize(
    ("method", "module", "function"),
    [
        ("opencv-sqpnp", "cv2", "solvePnP"),
        ("poselib", "poselib", "estimate_absolute_pose"),
    ],
)
def test_a_peer_raising_unexpectedly_is_an_error_of_the_command(
    monkeypatch, method, module, function
):
    peer = pytest.importorskip(module)
    trial = scene(Protocol(), 0, "I", 0)
    monkeypatch.setattr(peer, function, _raise(TypeError("an API that changed")))
    with pytest.raises(TypeError, match="an API that changed"):
        build_methods([method], 1e-6)[method](trial.object_points, trial.image_points)


def test_without_peers(tmp_path, monkeypatch, capsys):
    missing = {name: "not installed (test)" for name in PEER_METHODS}
    monkeypatch.setattr(reproduce_cli, "peer_availability", lambda: missing)
    path = tmp_path / "run.json"
    assert (
        main(
            [
                "reproduce",
                "--trials",
                "40",
                "--table",
                "I",
                "--workers",
                "1",
                "--tol-iter",
                "0.03",
                "--quiet",
                "--json",
                str(path),
            ]
        )
        == 0
    )
    document = json.loads(path.read_text())
    assert list(document["tables"]) == ["I"]
    assert tuple(document["tables"]["I"]) == METHODS_JSON[:6]
    assert document["protocol"]["peers"] == missing
    assert document["protocol"]["iter_tol"] == {"I": 0.03}
    output = capsys.readouterr().out
    assert "opencv-sqpnp not run" in output and "reproduced / published" in output


def test_no_peers_option(tmp_path):
    path = tmp_path / "run.json"
    assert (
        main(
            [
                "reproduce",
                "--trials",
                "30",
                "--table",
                "ii",
                "--no-peers",
                "--workers",
                "1",
                "--tol-iter",
                "0.03",
                "--quiet",
                "--json",
                str(path),
            ]
        )
        == 0
    )
    document = json.loads(path.read_text())
    assert tuple(document["tables"]["II"]) == METHODS_JSON[:6]
    assert "--no-peers" in document["protocol"]["command"]


def test_out_writes_figures_and_csv(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    path = tmp_path / "run.json"
    assert (
        main(
            [
                "reproduce",
                "--trials",
                "40",
                "--no-peers",
                "--workers",
                "1",
                "--tol-iter",
                "0.03",
                "--sweep",
                "--sweep-trials",
                "20",
                "--quiet",
                "--out",
                str(out),
                "--json",
                str(path),
            ]
        )
        == 0
    )
    for name in (
        "rotation_error_table_I.png",
        "rotation_error_table_II.png",
        "iterations.png",
        "sweep.png",
    ):
        assert (out / name).stat().st_size > 1000, name
    with (out / "trials.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 40 * 6
    with (out / "tables.csv").open() as handle:
        summary = list(csv.DictReader(handle))
    assert {row["method"] for row in summary} == set(METHODS_JSON[:6])
    sweep = json.loads(path.read_text())["sweep"]
    assert len(sweep) == 2 * 7 * 6
    assert {row["factor"] for row in sweep} == {0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0}


def test_calibrate_option_prints_the_grid(capsys):
    assert (
        main(
            [
                "reproduce",
                "--calibrate",
                "--table",
                "I",
                "--calibration-trials",
                "30",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    output = capsys.readouterr().out
    assert "calibration of the affine+iter tolerance" in output and "<- chosen" in output


@pytest.mark.parametrize(
    "argv",
    [
        ["--trials", "0"],
        ["--seed", "-1"],
        ["--tol-iter", "0"],
        ["--n", "3"],
        ["--sigma-ii", "-1"],
        ["--workers", "0"],
    ],
)
def test_bad_options_are_refused(argv):
    with pytest.raises(SystemExit) as raised:
        main(["reproduce", *argv, "--quiet"])
    assert "napose reproduce:" in str(raised.value.code)


def test_bad_table_is_refused(capsys):
    with pytest.raises(SystemExit):
        main(["reproduce", "--table", "III"])
    assert "expected I, II or both" in capsys.readouterr().err


def test_python_dash_m(tmp_path):
    path = tmp_path / "run.json"
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "napose",
            "reproduce",
            "--trials",
            "25",
            "--table",
            "I",
            "--no-peers",
            "--workers",
            "1",
            "--tol-iter",
            "0.03",
            "--quiet",
            "--json",
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert "Table I" in completed.stdout
    assert json.loads(path.read_text())["tables"]["I"]["auto"]["erroneous_pct"] == 0.0
