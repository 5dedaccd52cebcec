"""The published cells of Tables I and II, and the reproduced tables in the paper's layout."""

from __future__ import annotations

from collections.abc import Sequence

from rich.table import Table
from rich.text import Text

from napose.tools.reproduce.methods import PAPER_METHODS, PRINTED

# The paper's rows, in its order: (JSON key, label).
ROWS = (
    ("erroneous_pct", "% Erroneous"),
    ("mean_iterations", "Mean Num. Iter."),
    ("rms_theta_deg", "RMS θ Error [°]"),
    ("rms_x_m", "RMS X error [m]"),
    ("rms_y_m", "RMS Y error [m]"),
    ("rms_z_m", "RMS Z error [m]"),
)

_KEYS = tuple(key for key, _ in ROWS)


def _cells(*values: float) -> dict[str, float]:
    return dict(zip(_KEYS, values))


# Section V of the paper, exactly as printed (Table I: Affine, Perspect, AF+iter, LHM;
# Table II: Affine, Perspect, Per+iter, LHM).
PAPER = {
    "I": {
        "affine": _cells(0.0, 0.0, 1.93, 0.136, 0.129, 13.7),
        "perspective": _cells(71.9, 0.0, 40.5, 1.15, 1.43, 119.0),
        "affine+iter": _cells(0.0, 1.00, 1.19, 0.081, 0.084, 8.12),
        "lhm": _cells(0.0, 32.7, 1.19, 0.081, 0.084, 8.14),
    },
    "II": {
        "affine": _cells(49.1, 0.0, 41.5, 2.85, 2.76, 2.04),
        "perspective": _cells(9.30, 0.0, 15.2, 0.945, 0.873, 1.15),
        "perspective+iter": _cells(6.95, 1.54, 0.507, 0.035, 0.033, 0.061),
        "lhm": _cells(14.2, 42.2, 1.69, 0.045, 0.038, 0.069),
    },
}

HEADERS = {
    "affine": "Affine",
    "perspective": "Perspect",
    "affine+iter": "AF+iter",
    "perspective+iter": "Per+iter",
    "lhm": "LHM",
    "auto": "napose auto",
    "opencv-sqpnp": "OpenCV SQPNP",
    "opencv-epnp": "OpenCV EPNP",
    "opencv-iterative": "OpenCV ITERATIVE",
    "poselib": "PoseLib",
}


def number(value: float | None) -> str:
    """Three significant digits, like the paper; "n/a" for a value that does not exist."""
    if value is None:
        return "n/a"
    if value == 0:
        return "0"
    magnitude = abs(value)
    if magnitude >= 1000:
        return f"{value:.0f}"
    if magnitude >= 100:
        return f"{value:.0f}."
    return f"{value:.3g}"


def paper_cell(table: str, method: str, key: str) -> float | None:
    return PAPER[table].get(method, {}).get(key)


def comparison_cell(table: str, method: str, key: str, value: float | None) -> str:
    """'value / paper value' where the paper printed the cell, else 'value'."""
    published = paper_cell(table, method, key)
    if published is None:
        return number(value)
    return f"{number(value)} / {number(published)}"


def _column_header(table: str, method: str) -> str:
    header = HEADERS[method]
    if method in PAPER_METHODS and method not in PRINTED[table]:
        header += "\n(not printed)"
    return header


def paper_table(table: str, summaries: dict[str, dict], trials: int, tol: float) -> Table:
    """The paper's own columns: each cell "reproduced / published"."""
    names = [m for m in PAPER_METHODS if m in summaries]
    out = Table(
        title=(
            f"Table {table}: the paper's methods, reproduced / published "
            f"({trials} trials, Theorem 6 tol {tol:.3g})"
        ),
        title_justify="left",
    )
    out.add_column("Characteristic")
    for method in names:
        out.add_column(_column_header(table, method), justify="right")
    for key, label in ROWS:
        cells = (comparison_cell(table, m, key, summaries[m][key]) for m in names)
        out.add_row(Text(label), *cells)
    out.add_row("Refused trials", *(str(summaries[m]["refused"]) for m in names))
    return out


def others_table(
    table: str, summaries: dict[str, dict], names: Sequence[str], trials: int
) -> Table:
    """napose's default and the peers on the same trials (the paper has no cells for them)."""
    out = Table(
        title=f"Table {table}: napose auto and the peers on the same {trials} trials",
        title_justify="left",
    )
    out.add_column("Characteristic")
    for method in names:
        out.add_column(HEADERS[method], justify="right")
    for key, label in ROWS:
        out.add_row(Text(label), *(number(summaries[m][key]) for m in names))
    out.add_row("Mean total iter.", *(number(summaries[m]["mean_total_iterations"]) for m in names))
    out.add_row("Refused trials", *(str(summaries[m]["refused"]) for m in names))
    return out
