"""The Theorem 6 stopping tolerance of the paper's +iter columns, matched to LHM's default accuracy.

The paper: "The stopping criteria for the new iterative method (3) is chosen to match the default
accuracy of method (4)". Accuracy here means how far a method stops from the point it converges to:

1. On a calibration set (trials of the table's distribution from a stream disjoint from the
   table's trials), run LHM with objpose.m's defaults and LHM run to convergence (relative error
   decrease below 1e-13); LHM's default accuracy is the median rotation angle between the two.
2. Run the +iter column the paper printed for that table (AF+iter for Table I, Per+iter for
   Table II; AF+iter when n < 6, where Per+iter has no answer) to convergence (Theorem 6 until
   |w| / alpha < 1e-14) and with every tolerance of a
   logarithmic grid; for each tolerance take the median rotation angle between the two.
3. The calibrated tolerance is the largest one of the grid below which every tolerance ends, in
   the median, no farther from its own fixed point than LHM does (the grid's smallest tolerance if
   none does). Both +iter columns of that table then run with it.

Trials where a converged answer is erroneous (off by more than the protocol's threshold) are left
out: there the question is not accuracy but the basin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import napose
from napose.tools.common import rms, rotation_error_deg
from napose.tools.reproduce.methods import LHM_MAX_ITERATIONS, NO_POSE_STATUSES
from napose.tools.reproduce.protocol import STREAM_CALIBRATION, Protocol, scene

LHM_CONVERGED_TOL = 1e-13
THEOREM6_CONVERGED_TOL = 1e-14
TOL_GRID = tuple(float(10.0 ** (k / 8.0)) for k in range(-48, 1))  # 1e-6 ... 1
CALIBRATED_COLUMN = {"I": "affine+iter", "II": "perspective+iter"}
DEFAULT_CALIBRATION_TRIALS = 500


@dataclass(frozen=True)
class GridRow:
    tol: float
    mean_iterations: float
    median_deg: float  # median rotation distance to the column's own fixed point
    rms_deg: float
    median_translation_m: float


@dataclass(frozen=True)
class Calibration:
    table: str
    column: str
    trials: int  # calibration trials drawn
    kept: int  # trials where both converged answers are not erroneous
    lhm_mean_iterations: float
    lhm_median_deg: float  # LHM (defaults) to LHM converged
    lhm_rms_deg: float
    lhm_median_translation_m: float
    tol: float  # the calibrated tolerance
    grid: tuple[GridRow, ...]

    def chosen(self) -> GridRow:
        return next(row for row in self.grid if row.tol == self.tol)

    def as_dict(self, with_grid: bool = True) -> dict:
        chosen = self.chosen()
        out = {
            "table": self.table,
            "column": self.column,
            "procedure": (
                "largest Theorem 6 tol of the grid up to which the median rotation distance to "
                "its own fixed point stays <= that of LHM (objpose.m defaults) to LHM's fixed "
                "point, on calibration trials"
            ),
            "trials": self.trials,
            "kept": self.kept,
            "lhm": {
                "mean_iterations": self.lhm_mean_iterations,
                "median_distance_deg": self.lhm_median_deg,
                "rms_distance_deg": self.lhm_rms_deg,
                "median_translation_distance_m": self.lhm_median_translation_m,
            },
            "tol": self.tol,
            "at_tol": {
                "mean_iterations": chosen.mean_iterations,
                "median_distance_deg": chosen.median_deg,
                "rms_distance_deg": chosen.rms_deg,
                "median_translation_distance_m": chosen.median_translation_m,
            },
        }
        if with_grid:
            out["grid"] = [row.__dict__ for row in self.grid]
        return out


def _solve(s, method: str, tol: float | None, max_iterations: int):
    return napose.solve(
        s.object_points, s.image_points, method=method, tol=tol, max_iterations=max_iterations
    )


def calibrate(
    protocol: Protocol,
    table: str,
    seed: int,
    trials: int = DEFAULT_CALIBRATION_TRIALS,
    grid: tuple[float, ...] = TOL_GRID,
) -> Calibration:
    """Calibrate the Theorem 6 tolerance of one table (see the module docstring)."""
    if trials < 1:
        raise ValueError(f"trials: must be >= 1, got {trials}")
    # Per+iter needs n >= 6; with fewer points Table II calibrates on AF+iter.
    column = CALIBRATED_COLUMN[table] if protocol.n >= 6 else "affine+iter"
    limit = protocol.erroneous_deg
    lhm_iterations, lhm_rot, lhm_trans = [], [], []
    iterations = [[] for _ in grid]
    rot = [[] for _ in grid]
    trans = [[] for _ in grid]
    for trial in range(trials):
        s = scene(protocol, seed, table, trial, STREAM_CALIBRATION)
        lhm_default = _solve(s, "lhm", None, LHM_MAX_ITERATIONS)
        lhm_converged = _solve(s, "lhm", LHM_CONVERGED_TOL, LHM_MAX_ITERATIONS)
        fixed = _solve(s, column, THEOREM6_CONVERGED_TOL, 100)
        if lhm_converged.status in NO_POSE_STATUSES or fixed.status in NO_POSE_STATUSES:
            continue
        if (
            rotation_error_deg(lhm_converged.R, s.R) > limit
            or rotation_error_deg(fixed.R, s.R) > limit
        ):
            continue
        lhm_iterations.append(lhm_default.iterations)
        lhm_rot.append(rotation_error_deg(lhm_default.R, lhm_converged.R))
        lhm_trans.append(float(np.linalg.norm(lhm_default.t - lhm_converged.t)))
        for k, tol in enumerate(grid):
            r = _solve(s, column, tol, 100)
            iterations[k].append(r.iterations)
            rot[k].append(rotation_error_deg(r.R, fixed.R))
            trans[k].append(float(np.linalg.norm(r.t - fixed.t)))
    if not lhm_rot:
        raise RuntimeError(f"Table {table}: no calibration trial has a non-erroneous answer")
    rows = tuple(
        GridRow(
            tol=tol,
            mean_iterations=float(np.mean(iterations[k])),
            median_deg=float(np.median(rot[k])),
            rms_deg=rms(rot[k]),
            median_translation_m=float(np.median(trans[k])),
        )
        for k, tol in enumerate(grid)
    )
    lhm_median = float(np.median(lhm_rot))
    chosen = rows[0].tol
    for row in sorted(rows, key=lambda r: r.tol):
        if row.median_deg > lhm_median:
            break
        chosen = row.tol
    return Calibration(
        table=table,
        column=column,
        trials=trials,
        kept=len(lhm_rot),
        lhm_mean_iterations=float(np.mean(lhm_iterations)),
        lhm_median_deg=lhm_median,
        lhm_rms_deg=rms(lhm_rot),
        lhm_median_translation_m=float(np.median(lhm_trans)),
        tol=chosen,
        grid=rows,
    )
