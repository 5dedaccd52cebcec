"""``napose reproduce``: the paper's Tables I and II reproduced, with napose auto and the peers.

Runs the reconstructed protocol of Section V (see docs/reproduction.md) on the same trials for the
paper's columns (Affine, Perspect, AF+iter, Per+iter, LHM), napose's ``auto`` and the peers
(OpenCV SQPNP / EPNP / ITERATIVE, PoseLib), and prints each table in the paper's layout with every
cell as "reproduced / published". Deterministic for a given seed, whatever the number of workers.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from napose.tools.console import wide_console
from napose.tools.reproduce import claims as claims_module
from napose.tools.reproduce.calibration import DEFAULT_CALIBRATION_TRIALS, Calibration, calibrate
from napose.tools.reproduce.methods import (
    LHM_MAX_ITERATIONS,
    NAPOSE_METHODS,
    PAPER_METHODS,
    POSELIB_BUNDLE,
    POSELIB_RANSAC,
    PRINTED,
    peer_availability,
    versions,
)
from napose.tools.reproduce.protocol import TABLES, Protocol
from napose.tools.reproduce.runner import SWEEP_FACTORS, TableRun, make_pool, run_sweep, run_table
from napose.tools.reproduce.tables import HEADERS, PAPER, ROWS, number, others_table, paper_table

# The default run's time: docs/reproduction.md (Time).
DEFAULT_TRIALS = 10_000
DEFAULT_SWEEP_TRIALS = 2_000

_DEFAULTS = Protocol()


def _table_choice(value: str) -> str:
    if value.lower() == "both":
        return "both"
    if value.upper() in TABLES:
        return value.upper()
    raise argparse.ArgumentTypeError(f"expected I, II or both, got {value!r}")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = __doc__
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    run = parser.add_argument_group("run")
    run.add_argument(
        "--trials",
        type=int,
        default=DEFAULT_TRIALS,
        help=f"trials per table (default {DEFAULT_TRIALS})",
    )
    run.add_argument("--seed", type=int, default=0, help="random seed, >= 0 (default 0)")
    run.add_argument(
        "--table", type=_table_choice, default="both", help="I, II or both (default both)"
    )
    run.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: min(2, CPUs)); results do not depend on it",
    )
    run.add_argument(
        "--no-peers",
        action="store_true",
        help="do not run OpenCV and PoseLib (also the behaviour when missing)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    protocol = parser.add_argument_group("protocol (defaults: the reconstruction)")
    protocol.add_argument(
        "--n",
        type=int,
        default=_DEFAULTS.n,
        help=f"correspondences per trial (default {_DEFAULTS.n})",
    )
    protocol.add_argument(
        "--sigma-i",
        type=float,
        default=_DEFAULTS.sigma_i,
        help=f"Table I image noise, f = 1 (default {_DEFAULTS.sigma_i:g})",
    )
    protocol.add_argument(
        "--sigma-ii",
        type=float,
        default=_DEFAULTS.sigma_ii,
        help=f"Table II image noise, f = 1 (default {_DEFAULTS.sigma_ii:g})",
    )
    protocol.add_argument(
        "--erroneous-deg",
        type=float,
        default=_DEFAULTS.erroneous_deg,
        help=f"erroneous above this rotation error (default {_DEFAULTS.erroneous_deg:g})",
    )
    tolerance = parser.add_argument_group("Theorem 6 tolerance of the AF+iter / Per+iter columns")
    tolerance.add_argument(
        "--tol-iter", type=float, default=None, help="use this tolerance instead of the calibration"
    )
    tolerance.add_argument(
        "--calibration-trials",
        type=int,
        default=DEFAULT_CALIBRATION_TRIALS,
        help=f"trials of the calibration set (default {DEFAULT_CALIBRATION_TRIALS})",
    )
    tolerance.add_argument(
        "--calibrate",
        action="store_true",
        help="only calibrate: print the whole calibration grid and stop",
    )
    output = parser.add_argument_group("output")
    output.add_argument("--json", type=Path, metavar="PATH", help="write every result as JSON")
    output.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="write figures (PNG, needs matplotlib) and CSV files",
    )
    output.add_argument(
        "--sweep",
        action="store_true",
        help="also sweep the noise level (x "
        + ", ".join(f"{f:g}" for f in SWEEP_FACTORS)
        + " of each table's sigma)",
    )
    output.add_argument(
        "--sweep-trials",
        type=int,
        default=DEFAULT_SWEEP_TRIALS,
        help=f"trials per noise level of the sweep (default {DEFAULT_SWEEP_TRIALS})",
    )


def _fail(message: str) -> SystemExit:
    return SystemExit(f"napose reproduce: {message}")


def _check(args: argparse.Namespace) -> Protocol:
    for name in ("trials", "workers", "calibration_trials", "sweep_trials"):
        if getattr(args, name) < 1:
            raise _fail(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.seed < 0:
        raise _fail(f"--seed must be >= 0, got {args.seed}")
    if args.tol_iter is not None and not args.tol_iter > 0:
        raise _fail(f"--tol-iter must be > 0, got {args.tol_iter}")
    if args.n < 4:
        raise _fail(f"--n must be >= 4, got {args.n} (Perspect needs 6 and refuses fewer)")
    try:
        protocol = Protocol(
            n=args.n, sigma_i=args.sigma_i, sigma_ii=args.sigma_ii, erroneous_deg=args.erroneous_deg
        )
    except ValueError as error:
        raise _fail(str(error)) from None
    if args.out is not None and importlib.util.find_spec("matplotlib") is None:
        raise _fail("--out needs matplotlib: pip install 'napose[plot]'")
    return protocol


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces this run (every option that shapes the results)."""
    words = [
        "napose",
        "reproduce",
        "--trials",
        str(args.trials),
        "--seed",
        str(args.seed),
        "--table",
        args.table,
        "--n",
        str(args.n),
        "--sigma-i",
        f"{args.sigma_i:g}",
        "--sigma-ii",
        f"{args.sigma_ii:g}",
        "--erroneous-deg",
        f"{args.erroneous_deg:g}",
    ]
    if args.tol_iter is not None:
        words += ["--tol-iter", f"{args.tol_iter:g}"]
    else:
        words += ["--calibration-trials", str(args.calibration_trials)]
    if args.no_peers:
        words.append("--no-peers")
    if args.sweep:
        words += ["--sweep", "--sweep-trials", str(args.sweep_trials)]
    return " ".join(words)


def _calibrate_job(job: tuple) -> Calibration:
    protocol, table, seed, trials = job
    return calibrate(protocol, table, seed, trials)


def _calibrate_all(jobs: list[tuple], pool) -> list[Calibration]:
    return (
        list(pool.map(_calibrate_job, jobs))
        if pool is not None
        else [_calibrate_job(job) for job in jobs]
    )


def _calibration_grid_table(c: Calibration) -> Table:
    out = Table(
        title=(
            f"Table {c.table}: calibration of the {c.column} tolerance on {c.kept} of {c.trials} "
            f"calibration trials. LHM (objpose.m defaults): {c.lhm_mean_iterations:.3g} "
            f"iterations, median {c.lhm_median_deg:.3g} deg (RMS {c.lhm_rms_deg:.3g} deg) from "
            f"its own fixed point"
        ),
        title_justify="left",
    )
    for header in (
        "tol",
        "mean iterations",
        "median to fixed point [deg]",
        "RMS to fixed point [deg]",
        "median translation [m]",
        "",
    ):
        out.add_column(Text(header), justify="right")
    for row in c.grid:
        out.add_row(
            f"{row.tol:.3g}",
            f"{row.mean_iterations:.3f}",
            f"{row.median_deg:.3g}",
            f"{row.rms_deg:.3g}",
            f"{row.median_translation_m:.3g}",
            "<- chosen" if row.tol == c.tol else "",
        )
    return out


def _calibration_line(c: Calibration) -> str:
    chosen = c.chosen()
    return (
        f"Table {c.table}: Theorem 6 tol {c.tol:.3g} (calibrated on {c.kept} trials): {c.column} "
        f"ends a median {chosen.median_deg:.3g} deg from its fixed point in "
        f"{chosen.mean_iterations:.3g} iterations; LHM (defaults) ends {c.lhm_median_deg:.3g} "
        f"deg from its own in {c.lhm_mean_iterations:.3g}."
    )


def _sweep_table(rows: list[dict], table: str, names: list[str]) -> Table:
    out = Table(
        title=f"Noise sweep, Table {table}: % erroneous / RMS theta [deg]", title_justify="left"
    )
    out.add_column("sigma", justify="right")
    out.add_column("tol", justify="right")
    for name in names:
        out.add_column(HEADERS[name], justify="right")
    for sigma in sorted({r["sigma"] for r in rows if r["table"] == table}):
        level = {r["method"]: r for r in rows if r["table"] == table and r["sigma"] == sigma}
        tol = next(iter(level.values()))["iter_tol"]
        out.add_row(
            f"{sigma:.3g}",
            f"{tol:.3g}",
            *(
                f"{number(level[m]['erroneous_pct'])} / {number(level[m]['rms_theta_deg'])}"
                for m in names
            ),
        )
    return out


def _status(console: Console, text: str, quiet: bool):
    """A spinner while something runs (nothing with --quiet)."""
    return contextlib.nullcontext() if quiet else console.status(text)


@dataclass(frozen=True)
class _Plan:
    """What a run does: the protocol, the tables, the columns, the peers found and the notes."""

    protocol: Protocol
    tables: list[str]
    names: list[str]
    availability: dict[str, str | None]
    notes: list[str]


def _plan(args: argparse.Namespace) -> _Plan:
    protocol = _check(args)
    tables = list(TABLES) if args.table == "both" else [args.table]
    availability = {} if args.no_peers else peer_availability()
    peers = [name for name, missing in availability.items() if missing is None]
    notes = []
    if args.no_peers:
        notes.append("Peers not run (--no-peers).")
    for name, missing in availability.items():
        if missing is not None:
            notes.append(f"{name} not run: {missing}.")
    return _Plan(protocol, tables, [*PAPER_METHODS, *NAPOSE_METHODS, *peers], availability, notes)


def _calibrate_tables(args, plan: _Plan, pool, console: Console) -> dict[str, Calibration]:
    """The Theorem 6 tolerance of each table, unless --tol-iter fixes it (and --calibrate is off)."""
    if args.tol_iter is not None and not args.calibrate:
        return {}
    jobs = [(plan.protocol, t, args.seed, args.calibration_trials) for t in plan.tables]
    with _status(console, "calibrating the Theorem 6 tolerance ...", args.quiet):
        return dict(zip(plan.tables, _calibrate_all(jobs, pool)))


def _report_calibration(args, plan: _Plan, calibrations, console: Console) -> None:
    """--calibrate: the whole calibration grid of each table, and its JSON."""
    for table in plan.tables:
        console.print(_calibration_grid_table(calibrations[table]))
    if args.json is not None:
        protocol = _protocol_json(
            args,
            plan.protocol,
            plan.tables,
            {},
            calibrations,
            plan.names,
            plan.availability,
            with_grid=True,
        )
        _write_json(args.json, {"protocol": protocol})


def _sweep_tolerances(args, plan: _Plan, pool, console: Console) -> dict[tuple[str, float], float]:
    """--sweep: the tolerance of each (table, noise level), calibrated or --tol-iter."""
    if not args.sweep:
        return {}
    protocol = plan.protocol
    levels = [
        (t, protocol.with_sigma(t, protocol.sigma(t) * f))
        for t in plan.tables
        for f in SWEEP_FACTORS
    ]
    if args.tol_iter is not None:
        return {(t, level.sigma(t)): args.tol_iter for t, level in levels}
    with _status(console, "calibrating the sweep's noise levels ...", args.quiet):
        found = _calibrate_all(
            [(level, t, args.seed, args.calibration_trials) for t, level in levels], pool
        )
    return {(t, level.sigma(t)): c.tol for (t, level), c in zip(levels, found)}


def _run_trials(
    args, plan: _Plan, tols, sweep_tols, calibrations, pool
) -> tuple[dict[str, TableRun], list[dict]]:
    """Every table's trials, then the noise sweep's (--sweep), under one progress bar."""
    total = args.trials * len(plan.tables)
    if args.sweep:
        total += args.sweep_trials * len(plan.tables) * len(SWEEP_FACTORS)
    runs = {}
    sweep_rows: list[dict] = []
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        disable=args.quiet,
        transient=True,
    ) as progress:
        task = progress.add_task("trials", total=total)

        def advance(count: int) -> None:
            progress.advance(task, count)

        for table in plan.tables:
            progress.update(task, description=f"Table {table}")
            runs[table] = run_table(
                plan.protocol, args.seed, table, args.trials, plan.names, tols[table], pool, advance
            )
            runs[table].calibration = calibrations.get(table)
        if args.sweep:
            progress.update(task, description="noise sweep")
            sweep_rows = run_sweep(
                plan.protocol,
                args.seed,
                plan.tables,
                args.sweep_trials,
                plan.names,
                lambda level, t: sweep_tols[(t, level.sigma(t))],
                SWEEP_FACTORS,
                pool,
                advance,
            )
    return runs, sweep_rows


def _results_json(args, plan: _Plan, tols, calibrations, runs, sweep_rows, claims) -> dict:
    document = {
        "protocol": _protocol_json(
            args, plan.protocol, plan.tables, tols, calibrations, plan.names, plan.availability
        ),
        "tables": {t: run.summaries() for t, run in runs.items()},
        "paper": {
            "I": PAPER["I"],
            "II": PAPER["II"],
            "printed": {t: list(v) for t, v in PRINTED.items()},
        },
        "claims": claims,
        "diagnostics": {
            t: {"trials_with_true_points_behind_camera": run.points_behind_camera}
            for t, run in runs.items()
        },
    }
    if args.sweep:
        document["sweep"] = sweep_rows
    return document


def run(args: argparse.Namespace) -> int:
    plan = _plan(args)
    console = wide_console(170)
    started = time.perf_counter()
    pool = make_pool(args.workers) if args.workers > 1 else None
    try:
        calibrations = _calibrate_tables(args, plan, pool, console)
        if args.calibrate:
            _report_calibration(args, plan, calibrations, console)
            return 0
        tols = {
            t: args.tol_iter if args.tol_iter is not None else calibrations[t].tol
            for t in plan.tables
        }
        sweep_tols = _sweep_tolerances(args, plan, pool, console)
        runs, sweep_rows = _run_trials(args, plan, tols, sweep_tols, calibrations, pool)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    elapsed = time.perf_counter() - started

    claims = claims_module.evaluate(runs)
    _print_results(console, args, plan.protocol, runs, calibrations, plan.names, claims, plan.notes)
    if args.sweep:
        for table in plan.tables:
            console.print(_sweep_table(sweep_rows, table, plan.names))
    console.print(f"Command: {command_line(args)}  ({elapsed:.1f} s, {args.workers} worker(s))")
    if args.json is not None:
        _write_json(
            args.json, _results_json(args, plan, tols, calibrations, runs, sweep_rows, claims)
        )
    if args.out is not None:
        _write_out(
            args.out,
            list(runs.values()),
            sweep_rows,
            {t: plan.protocol.sigma(t) for t in plan.tables},
        )
        console.print(f"Figures and CSV files written to {args.out}")
    return 0


def _print_results(console, args, protocol, runs, calibrations, names, claims, notes) -> None:
    console.print(
        f"Protocol: n = {protocol.n}, p_i ~ N(0, ({protocol.point_sd:g} m)^2 I), t_x, t_y ~ "
        f"N(0, ({protocol.txy_sd:g} m)^2), R = exp(hat(w)), w ~ N(0, I); Table I t_z = "
        f"{protocol.tz_mean_i:g} m + N(0, ({protocol.tz_sd:g} m)^2), sigma = "
        f"{protocol.sigma_i:g}; Table II t_z = |N(0, ({protocol.tz_sd:g} m)^2)|, sigma = "
        f"{protocol.sigma_ii:g} (f = 1); erroneous: > {protocol.erroneous_deg:g} deg; seed "
        f"{args.seed}."
    )
    for table, run in runs.items():
        c = calibrations.get(table)
        console.print(
            _calibration_line(c)
            if c is not None
            else f"Table {table}: Theorem 6 tol {run.iter_tol:g} (--tol-iter)."
        )
        summaries = run.summaries()
        console.print(paper_table(table, summaries, run.trials, run.iter_tol))
        others = [m for m in names if m not in PAPER_METHODS]
        console.print(others_table(table, summaries, others, run.trials))
        for name in names:
            for reason, count in summaries[name]["refusal_reasons"].items():
                console.print(f"  {name} refused {count} of {run.trials} trials: {reason}")
        console.print(
            f"  {run.points_behind_camera} of {run.trials} trials have a true point at depth "
            "<= 0 (t_z is positive, not every point's depth)."
        )
    console.print("Claims:")
    for claim in claims:
        mark = {
            True: "[green]holds[/]",
            False: "[red]does not hold[/]",
            None: "[yellow]not evaluated[/]",
        }[claim["holds"]]
        console.print(
            f"  Table {claim['table']}: {claim['claim']}: {mark} ({claim['detail']})",
            highlight=False,
        )
    for note in notes:
        console.print(f"Note: {note}")


def _protocol_json(
    args, protocol, tables, tols, calibrations, names, availability, with_grid: bool = False
) -> dict:
    return {
        **protocol.as_dict(),
        "seed": args.seed,
        "trials": args.trials,
        "tables": tables,
        "methods": names,
        "iter_tol": tols,
        "calibration": {t: c.as_dict(with_grid) for t, c in calibrations.items()},
        "lhm": {
            "tol": "napose's default (objpose.m's TOL 1e-5, EPSILON 1e-8)",
            "max_iterations": LHM_MAX_ITERATIONS,
        },
        "auto": 'napose.solve(method="auto", tol=iter_tol, max_iterations=100): the +iter columns\' stopping rule',
        "poselib": {"ransac": POSELIB_RANSAC, "bundle": POSELIB_BUNDLE},
        "opencv": "cv2.solvePnP with K = I, no distortion",
        "peers": {
            name: "run" if missing is None else missing for name, missing in availability.items()
        }
        or "not run (--no-peers)",
        "versions": versions(),
        "command": command_line(args),
        "rows": [key for key, _ in ROWS],
    }


def _write_json(path: Path, document: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")


def _write_out(directory: Path, runs, sweep_rows, sigma: dict[str, float]) -> None:
    from napose.tools.reproduce import figures

    directory.mkdir(parents=True, exist_ok=True)
    figures.write_trials_csv(directory / "trials.csv", runs)
    figures.write_summary_csv(directory / "tables.csv", runs)
    for run in runs:
        figures.rotation_error_figure(directory / f"rotation_error_table_{run.table}.png", run)
    figures.iterations_figure(directory / "iterations.png", runs)
    if sweep_rows:
        figures.write_sweep_csv(directory / "sweep.csv", sweep_rows)
        figures.sweep_figure(directory / "sweep.png", sweep_rows, sigma)
