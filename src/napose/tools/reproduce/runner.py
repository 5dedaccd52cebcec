"""Run the trials of a table with every column, possibly over a process pool, and summarize them.

Each trial is drawn from its own generator (protocol.trial_rng), and results are gathered in trial
order, so a run is the same for any number of worker processes.
"""

from __future__ import annotations

import multiprocessing
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from napose.tools.common import rms, rotation_error_deg
from napose.tools.reproduce.calibration import Calibration
from napose.tools.reproduce.methods import build_methods
from napose.tools.reproduce.protocol import Protocol, scene

Progress = Callable[[int], None]


@dataclass
class MethodTrials:
    """One column's results over the trials of a table (NaN where the method gave no answer)."""

    rotation_deg: np.ndarray  # (N,)
    translation_error_m: np.ndarray  # (N, 3): estimate - truth, per axis
    iterations: np.ndarray  # (N,) float, NaN when refused or not reported
    total_iterations: np.ndarray  # (N,)
    status: list[str]
    refusal: list[str | None]

    @property
    def refused(self) -> np.ndarray:
        return np.array([reason is not None for reason in self.refusal], dtype=bool)

    def erroneous(self, limit_deg: float) -> np.ndarray:
        """Refused trials and answers off by more than limit_deg."""
        with np.errstate(invalid="ignore"):
            return self.refused | ~(self.rotation_deg <= limit_deg)

    def summary(self, limit_deg: float) -> dict:
        """The table's statistics: the paper's rows, and what the paper does not print."""
        erroneous = self.erroneous(limit_deg)
        good = ~erroneous
        answered = ~self.refused

        def mean_of(values: np.ndarray) -> float | None:
            known = values[answered & np.isfinite(values)]
            return float(np.mean(known)) if known.size else None

        return {
            "erroneous_pct": float(100.0 * np.mean(erroneous)),
            "mean_iterations": mean_of(self.iterations),
            "rms_theta_deg": rms(self.rotation_deg[good]),
            "rms_x_m": rms(self.translation_error_m[good, 0]),
            "rms_y_m": rms(self.translation_error_m[good, 1]),
            "rms_z_m": rms(self.translation_error_m[good, 2]),
            "refused": int(np.sum(self.refused)),
            "erroneous": int(np.sum(erroneous)),
            "median_theta_deg": (
                float(np.median(self.rotation_deg[good])) if np.any(good) else None
            ),
            "mean_total_iterations": mean_of(self.total_iterations),
            "statuses": dict(sorted(Counter(self.status).items())),
            "refusal_reasons": dict(
                sorted(Counter(r for r in self.refusal if r is not None).items())
            ),
        }


@dataclass
class TableRun:
    """All columns of one table over the same trials."""

    table: str
    protocol: Protocol
    seed: int
    trials: int
    iter_tol: float
    methods: dict[str, MethodTrials]
    points_behind_camera: int  # trials whose true pose puts a point at depth <= 0
    calibration: Calibration | None = field(default=None)

    def summaries(self) -> dict[str, dict]:
        return {
            name: trials.summary(self.protocol.erroneous_deg)
            for name, trials in self.methods.items()
        }


def _run_chunk(job: tuple) -> tuple[dict[str, tuple], int]:
    """Trials [start, stop) of a table with every named column (also run in worker processes)."""
    protocol, seed, table, start, stop, names, iter_tol = job
    methods = build_methods(names, iter_tol)
    count = stop - start
    out = {}
    behind = 0
    scenes = [scene(protocol, seed, table, trial) for trial in range(start, stop)]
    for s in scenes:
        behind += int(np.any((s.object_points @ s.R.T + s.t)[:, 2] <= 0.0))
    for name, method in methods.items():
        rot = np.full(count, np.nan)
        dt = np.full((count, 3), np.nan)
        iterations = np.full(count, np.nan)
        total = np.full(count, np.nan)
        status: list[str] = []
        refusal: list[str | None] = []
        for k, s in enumerate(scenes):
            outcome = method(s.object_points, s.image_points)
            status.append(outcome.status)
            refusal.append(outcome.refusal)
            if outcome.refusal is not None:
                continue
            rot[k] = rotation_error_deg(outcome.R, s.R)
            dt[k] = outcome.t - s.t
            if outcome.iterations is not None:
                iterations[k] = outcome.iterations
            if outcome.total_iterations is not None:
                total[k] = outcome.total_iterations
        out[name] = (rot, dt, iterations, total, status, refusal)
    return out, behind


def _chunks(trials: int) -> list[tuple[int, int]]:
    """Trial ranges: about 16 per run (for the progress bar and the pool), 25 to 250 trials each."""
    size = max(25, min(250, trials // 16))
    return [(start, min(start + size, trials)) for start in range(0, trials, size)]


def run_table(
    protocol: Protocol,
    seed: int,
    table: str,
    trials: int,
    names: Sequence[str],
    iter_tol: float,
    pool=None,
    progress: Progress | None = None,
) -> TableRun:
    """Run every named column on trials 0 .. trials-1 of a table.

    ``pool``: a multiprocessing pool (make_pool) to spread the trials over, or None to run them in
    this process. ``progress`` is called with the number of trials finished after each chunk.
    """
    if trials < 1:
        raise ValueError(f"trials: must be >= 1, got {trials}")
    names = tuple(names)
    ranges = _chunks(trials)
    jobs = [(protocol, seed, table, start, stop, names, iter_tol) for start, stop in ranges]
    results = pool.imap(_run_chunk, jobs) if pool is not None else map(_run_chunk, jobs)
    parts = []
    for part, (start, stop) in zip(results, ranges):
        parts.append(part)
        if progress is not None:
            progress(stop - start)
    methods = {}
    for name in names:
        pieces = [part[0][name] for part in parts]
        methods[name] = MethodTrials(
            rotation_deg=np.concatenate([p[0] for p in pieces]),
            translation_error_m=np.concatenate([p[1] for p in pieces]),
            iterations=np.concatenate([p[2] for p in pieces]),
            total_iterations=np.concatenate([p[3] for p in pieces]),
            status=[s for p in pieces for s in p[4]],
            refusal=[r for p in pieces for r in p[5]],
        )
    behind = sum(part[1] for part in parts)
    return TableRun(table, protocol, seed, trials, iter_tol, methods, behind)


def make_pool(workers: int):
    """A pool of fresh interpreters ('spawn': no fork of a process that already runs threads)."""
    return multiprocessing.get_context("spawn").Pool(workers)


SWEEP_FACTORS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def run_sweep(
    protocol: Protocol,
    seed: int,
    tables: Sequence[str],
    trials: int,
    names: Sequence[str],
    tolerance: Callable[[Protocol, str], float],
    factors: Sequence[float] = SWEEP_FACTORS,
    pool=None,
    progress: Progress | None = None,
) -> list[dict]:
    """Erroneous % and RMS rotation error versus noise: each table's sigma times each factor.

    Every level runs the same trials (same geometry, same unit noise, scaled), and its Theorem 6
    tolerance comes from ``tolerance(protocol_at_that_level, table)`` (the calibration, or a fixed
    value). Returns one row per (table, level, method).
    """
    rows = []
    for table in tables:
        for factor in factors:
            level = protocol.with_sigma(table, protocol.sigma(table) * factor)
            tol = tolerance(level, table)
            run = run_table(level, seed, table, trials, names, tol, pool, progress)
            for name, summary in run.summaries().items():
                rows.append(
                    {
                        "table": table,
                        "sigma": level.sigma(table),
                        "factor": factor,
                        "iter_tol": tol,
                        "method": name,
                        "erroneous_pct": summary["erroneous_pct"],
                        "rms_theta_deg": summary["rms_theta_deg"],
                        "mean_iterations": summary["mean_iterations"],
                        "refused": summary["refused"],
                    }
                )
    return rows
