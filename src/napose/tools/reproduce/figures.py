"""Figures (PNG, matplotlib) and CSV files of a reproduction run (``napose reproduce --out DIR``).

matplotlib is imported only here, and only the object-oriented API is used (no pyplot, no global
backend change).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from napose.tools.reproduce.runner import TableRun
from napose.tools.reproduce.tables import HEADERS, PAPER, ROWS

_STYLE = {
    "affine": ("tab:blue", ":"),
    "perspective": ("tab:orange", ":"),
    "affine+iter": ("tab:blue", "--"),
    "perspective+iter": ("tab:orange", "--"),
    "lhm": ("tab:green", "-"),
    "auto": ("black", "-"),
    "opencv-sqpnp": ("tab:red", "-."),
    "opencv-epnp": ("tab:purple", "-."),
    "opencv-iterative": ("tab:brown", "-."),
    "poselib": ("tab:olive", "-."),
}


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def write_trials_csv(path: Path, runs: Sequence[TableRun]) -> None:
    """One row per (table, trial, method): the errors, iterations, status, refusal."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [
                "table",
                "trial",
                "method",
                "rotation_error_deg",
                "error_x_m",
                "error_y_m",
                "error_z_m",
                "iterations",
                "total_iterations",
                "status",
                "refusal",
            ]
        )
        for run in runs:
            for name, trials in run.methods.items():
                for k in range(run.trials):
                    dt = trials.translation_error_m[k]
                    writer.writerow(
                        [
                            run.table,
                            k,
                            name,
                            _csv_number(trials.rotation_deg[k]),
                            _csv_number(dt[0]),
                            _csv_number(dt[1]),
                            _csv_number(dt[2]),
                            _csv_number(trials.iterations[k]),
                            _csv_number(trials.total_iterations[k]),
                            trials.status[k],
                            trials.refusal[k] or "",
                        ]
                    )


def _csv_number(value: float) -> str:
    return "" if not np.isfinite(value) else repr(float(value))


def write_summary_csv(path: Path, runs: Sequence[TableRun]) -> None:
    """One row per (table, method): the table's rows, next to the published cells."""
    keys = [key for key, _ in ROWS]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["table", "method", *keys, "refused", *(f"paper_{key}" for key in keys)])
        for run in runs:
            for name, summary in run.summaries().items():
                published = PAPER[run.table].get(name, {})
                writer.writerow(
                    [
                        run.table,
                        name,
                        *(_csv_value(summary[key]) for key in keys),
                        summary["refused"],
                        *(_csv_value(published.get(key)) for key in keys),
                    ]
                )


def _csv_value(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def rotation_error_figure(path: Path, run: TableRun) -> None:
    """Cumulative distribution of the rotation error of every column.

    A refused trial has no error: a column with refusals ends below 100 %.
    """
    figure = _figure(8.0, 5.0)
    axes = figure.add_subplot()
    for name, trials in run.methods.items():
        errors = np.sort(trials.rotation_deg[np.isfinite(trials.rotation_deg)])
        color, style = _STYLE[name]
        refused = int(np.sum(trials.refused))
        label = HEADERS[name] + (f" ({refused} refused)" if refused else "")
        if errors.size == 0:
            axes.plot([], [], color=color, linestyle=style, label=label)
            continue
        share = 100.0 * np.arange(1, errors.size + 1) / run.trials
        axes.step(
            np.maximum(errors, 1e-6),
            share,
            where="post",
            color=color,
            linestyle=style,
            label=label,
        )
    axes.axvline(run.protocol.erroneous_deg, color="grey", linewidth=0.8)
    axes.set_xscale("log")
    axes.set_xlabel("rotation error [deg] (grey: erroneous threshold)")
    axes.set_ylabel("% of trials with a smaller error")
    axes.set_title(f"Table {run.table}: rotation error distribution ({run.trials} trials)")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(fontsize="small", loc="upper left")
    figure.savefig(path, dpi=120)


def iterations_figure(path: Path, runs: Sequence[TableRun]) -> None:
    """Histograms of the iteration counts: the +iter columns and napose auto versus LHM."""
    figure = _figure(5.0 * len(runs), 4.5)
    for index, run in enumerate(runs, start=1):
        axes = figure.add_subplot(1, len(runs), index)
        names = [m for m in ("affine+iter", "perspective+iter", "auto", "lhm") if m in run.methods]
        largest = max(
            (np.nanmax(run.methods[m].iterations) for m in names if run.methods[m].iterations.size),
            default=1.0,
        )
        bins = np.unique(np.round(np.geomspace(1.0, max(2.0, largest + 1.0), 40)))
        for name in names:
            counts = run.methods[name].iterations
            counts = counts[np.isfinite(counts)]
            color, style = _STYLE[name]
            axes.hist(
                np.maximum(counts, 1.0),
                bins=bins,
                histtype="step",
                color=color,
                linestyle=style,
                label=f"{HEADERS[name]} (mean {np.mean(counts):.3g})",
            )
        axes.set_xscale("log")
        axes.set_xlabel("iterations (napose auto: of the winning start)")
        axes.set_ylabel("trials")
        axes.set_title(f"Table {run.table}")
        axes.legend(fontsize="small")
    figure.savefig(path, dpi=120)


def write_sweep_csv(path: Path, rows: Sequence[dict]) -> None:
    fields = [
        "table",
        "sigma",
        "factor",
        "iter_tol",
        "method",
        "erroneous_pct",
        "rms_theta_deg",
        "mean_iterations",
        "refused",
    ]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({key: "" if row[key] is None else row[key] for key in fields})


def sweep_figure(path: Path, rows: Sequence[dict], protocol_sigma: dict[str, float]) -> None:
    """Erroneous % and RMS rotation error versus the image noise level, per table.

    ``protocol_sigma``: each table's noise level of the protocol (marked by a grey line).
    """
    from matplotlib.ticker import NullFormatter

    tables = sorted({row["table"] for row in rows}, key=len)
    figure = _figure(6.0 * len(tables), 8.5)
    handles = {}
    for column, table in enumerate(tables):
        mine = [row for row in rows if row["table"] == table]
        methods = list(dict.fromkeys(row["method"] for row in mine))
        top = figure.add_subplot(2, len(tables), column + 1)
        bottom = figure.add_subplot(2, len(tables), len(tables) + column + 1, sharex=top)
        for name in methods:
            points = sorted(
                (r["sigma"], r["erroneous_pct"], r["rms_theta_deg"])
                for r in mine
                if r["method"] == name
            )
            sigma = [p[0] for p in points]
            color, style = _STYLE[name]
            (line,) = top.plot(
                sigma,
                [p[1] for p in points],
                color=color,
                linestyle=style,
                marker="o",
                markersize=3,
            )
            handles[HEADERS[name]] = line
            rms = [np.nan if p[2] is None else p[2] for p in points]
            bottom.plot(sigma, rms, color=color, linestyle=style, marker="o", markersize=3)
        for axes in (top, bottom):
            axes.set_xscale("log")
            axes.xaxis.set_minor_formatter(NullFormatter())
            axes.grid(True, which="both", alpha=0.3)
            axes.axvline(protocol_sigma[table], color="grey", linewidth=0.8)
        bottom.set_yscale("log")
        top.set_title(f"Table {table} (grey: the protocol's noise level)")
        top.set_ylabel("% erroneous")
        bottom.set_ylabel("RMS rotation error [deg] (non-erroneous)")
        bottom.set_xlabel("image noise sigma (normalized coordinates, f = 1)")
    figure.legend(
        list(handles.values()), list(handles), loc="outside lower center", ncols=5, fontsize="small"
    )
    figure.savefig(path, dpi=120)
