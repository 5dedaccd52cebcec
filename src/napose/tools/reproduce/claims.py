"""The claims a reproduction run checks: the paper's, and where napose's default should beat it.

Each claim: {"id", "table", "claim", "holds" (True / False / None when it cannot be evaluated,
e.g. without the peers), "detail"}.
"""

from __future__ import annotations

import numpy as np

from napose.tools.common import rms
from napose.tools.reproduce.methods import PAPER_METHODS, PRINTED
from napose.tools.reproduce.runner import TableRun
from napose.tools.reproduce.tables import PAPER

_ITER_COLUMN = {"I": "affine+iter", "II": "perspective+iter"}

# "No worse" allows 1 %: auto converges to the minimum of J, which is not the maximum-likelihood
# estimate, and a column stopped early lands as often a hair closer to the truth as farther.
RMS_MARGIN = 1.01


def paired_rms_theta(run: TableRun, a: str, b: str) -> tuple[float | None, float | None, int]:
    """RMS rotation errors of a and b over the trials where neither is erroneous, and how many."""
    limit = run.protocol.erroneous_deg
    both = ~run.methods[a].erroneous(limit) & ~run.methods[b].erroneous(limit)
    if not np.any(both):
        return None, None, 0

    return (
        rms(run.methods[a].rotation_deg[both]),
        rms(run.methods[b].rotation_deg[both]),
        int(np.sum(both)),
    )


def _claim(claim_id: str, table: str, text: str, holds: bool | None, detail: str) -> dict:
    return {"id": claim_id, "table": table, "claim": text, "holds": holds, "detail": detail}


def evaluate(runs: dict[str, TableRun]) -> list[dict]:
    claims = []
    for table, run in runs.items():
        s = run.summaries()
        column = _ITER_COLUMN[table]
        if (
            column in s
            and "lhm" in s
            and s[column]["mean_iterations"]
            and s["lhm"]["mean_iterations"] is not None
        ):
            ratio = s["lhm"]["mean_iterations"] / s[column]["mean_iterations"]
            claims.append(
                _claim(
                    "iteration-ratio",
                    table,
                    f"LHM needs >= 10 times the iterations of {column} (paper: "
                    f"{PAPER[table]['lhm']['mean_iterations']:g} / "
                    f"{PAPER[table][column]['mean_iterations']:g})",
                    bool(ratio >= 10.0),
                    f"{s['lhm']['mean_iterations']:.3g} / {s[column]['mean_iterations']:.3g} "
                    f"= {ratio:.3g}",
                )
            )
            mine, theirs, count = paired_rms_theta(run, column, "lhm")
            if mine is not None:
                claims.append(
                    _claim(
                        "iter-matches-lhm",
                        table,
                        f"{column} is as accurate as LHM (RMS theta within 5 %, on the {count} "
                        "trials where neither is erroneous)",
                        bool(mine <= 1.05 * theirs),
                        f"{mine:.4g} deg vs {theirs:.4g} deg",
                    )
                )
        if "auto" not in s:
            continue
        auto = s["auto"]
        paper_columns = [m for m in PAPER_METHODS if m in s]
        if table == "I":
            claims.append(
                _claim(
                    "auto-no-erroneous",
                    table,
                    "napose auto: 0 % erroneous",
                    auto["erroneous"] == 0,
                    f"{auto['erroneous']} of {run.trials} erroneous",
                )
            )
        else:
            fewest = min(paper_columns, key=lambda m: s[m]["erroneous_pct"])
            published = min(PAPER[table][m]["erroneous_pct"] for m in PRINTED[table])
            claims.append(
                _claim(
                    "auto-fewer-erroneous",
                    table,
                    "napose auto: fewer erroneous trials than every paper column (reproduced and "
                    "published)",
                    bool(
                        auto["erroneous_pct"] < s[fewest]["erroneous_pct"]
                        and auto["erroneous_pct"] < published
                    ),
                    f"{auto['erroneous_pct']:.3g} % vs {fewest} {s[fewest]['erroneous_pct']:.3g} %"
                    f" (published best {published:.3g} %)",
                )
            )
        sqpnp = s.get("opencv-sqpnp")
        claims.append(
            _claim(
                "auto-vs-sqpnp",
                table,
                "napose auto: erroneous % at or below OpenCV SQPNP's (refusals count as erroneous)",
                None if sqpnp is None else bool(auto["erroneous_pct"] <= sqpnp["erroneous_pct"]),
                "OpenCV not run"
                if sqpnp is None
                else f"{auto['erroneous_pct']:.3g} % vs {sqpnp['erroneous_pct']:.3g} % "
                f"({sqpnp['refused']} refused)",
            )
        )
        published_lhm = PAPER[table]["lhm"]["mean_iterations"]
        if auto["mean_iterations"] is None:
            continue
        claims.append(
            _claim(
                "auto-iterations",
                table,
                f"napose auto: mean iterations of the winning start <= the paper's LHM "
                f"({published_lhm:g})",
                bool(auto["mean_iterations"] <= published_lhm),
                f"{auto['mean_iterations']:.3g} (all starts together: "
                f"{auto['mean_total_iterations']:.3g}; the paper's new method: "
                f"{PAPER[table][column]['mean_iterations']:g})",
            )
        )
        paired = {m: paired_rms_theta(run, "auto", m) for m in paper_columns}
        paired = {m: v for m, v in paired.items() if v[0] is not None}
        claims.append(
            _claim(
                "auto-rms-theta",
                table,
                "napose auto: RMS theta no worse than any paper column (within 1 %), each "
                "compared on the trials where neither is erroneous",
                bool(all(mine <= theirs * RMS_MARGIN for mine, theirs, _ in paired.values()))
                if paired
                else None,
                "; ".join(
                    f"{mine:.4g} vs {m} {theirs:.4g} deg ({count} trials)"
                    for m, (mine, theirs, count) in paired.items()
                ),
            )
        )
    return claims
