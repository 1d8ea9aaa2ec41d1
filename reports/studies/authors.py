"""Kind ``authors_code``: our runs against runs of the paper authors' own code.

Options: ``ours`` (a source of our runs) and ``theirs`` (folders of CSVs of their code, each with
``described``: how the prose names them). Per window, each run's mean evaluation return, the
groups' means with Welch's 95% t-interval of their difference, a two-sided Mann-Whitney U test and
P(ours > theirs); again without their hand-noted runs where there are any. Prose values: in
``text``, ``{seeds}`` (ours) and ``{theirs}`` (their runs, as described); in ``notes``,
``{their_runs}`` and ``{their_seeds}`` (how many). ``described``: ``{n}`` and ``{runs}``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from reports.studies.data import Evidence
from reports.studies.study import Option, Schema, Study, fill, source_check, source_list
from reports.studies.tables import (
    GRID,
    ORDERING_P,
    comparison_table,
    curve_table,
    fmt,
    provenance_line,
    window,
    window_comparisons,
)

SCHEMA = Schema({"ours": Option(source_check()), "theirs": Option(source_list(described=True))},
                reads_runs=False, needs_windows=True)


def ours(study: Study, evidence: Evidence) -> pd.DataFrame:
    return evidence.select(study.source("ours"), study, "ours")


def theirs(study: Study, evidence: Evidence) -> pd.DataFrame:
    return evidence.reference([source.folder for source in study.sources("theirs")], study)


def fully_logged(reference: pd.DataFrame) -> pd.DataFrame:
    """The runs with every evaluation logged: the first within one grid step of the start and no
    gap above two (a run of a few hand-noted points, such as the reference's ``s10a``, is not)."""
    def logged(run: pd.DataFrame) -> bool:
        steps = np.sort(run["step"].to_numpy())
        return steps[0] <= GRID and (len(steps) == 1 or np.diff(steps).max() <= 2 * GRID)

    keep = [name for name, run in reference.groupby("run") if logged(run)]
    return reference[reference["run"].isin(keep)]


def theirs_text(study: Study, reference: pd.DataFrame) -> str:
    parts = []
    for source in study.sources("theirs"):
        names = sorted(set(reference.loc[reference["origin"].str.startswith(f"{source.folder}/"), "run"]))
        if names:
            parts.append(fill(source.described, f"{study.path}: theirs: described:", n=len(names),
                              runs=", ".join(names)))
    return " and ".join(parts)


def hand_noted_block(ours: pd.DataFrame, reference: pd.DataFrame, study: Study) -> list[str]:
    """The same comparison with the authors' fully logged runs only, where some were hand-noted."""
    logged = fully_logged(reference)
    noted = sorted(set(reference["run"]) - set(logged["run"]))
    if not noted:
        return []
    return [f"Without the hand-noted run{'s' * (len(noted) > 1)} {', '.join(noted)} (a few evaluations written down, "
            "not every one logged): the authors' fully logged runs only.", "",
            *comparison_table([("ours", ours), ("authors, fully logged", logged)], study.windows), ""]


def render(study: Study, evidence: Evidence) -> list[str]:
    mine, reference = ours(study, evidence), theirs(study, evidence)
    seeds = ", ".join(map(str, sorted(mine["seed"].unique()))) or "none finished yet"
    return [study.prose(seeds=seeds, theirs=theirs_text(study, reference)), "",
            *comparison_table([("ours", mine), ("authors", reference)], study.windows), "",
            *hand_noted_block(mine, reference, study),
            *curve_table([("ours", mine), ("authors", reference)]), "", *provenance_line(mine, "our runs"),
            *([study.prose("notes", their_runs=reference["run"].nunique(), their_seeds=reference["seed"].nunique()), ""]
              if study.notes else [])]


def summary(study: Study, evidence: Evidence) -> list[str]:
    """Ours against all their runs, then against the fully logged ones where that leaves some out."""
    mine, reference = ours(study, evidence), theirs(study, evidence)
    lines = []
    for their, which in ((reference, ""), (fully_logged(reference), " fully logged")):
        if mine.empty or their.empty or (which and len(their) == len(reference)):
            continue
        parts, beyond = [], []
        for lo, hi, _, _, c in window_comparisons(mine, their, study.windows):
            if c is None:
                continue
            if (c["diff_hi"] < 0 or c["diff_lo"] > 0) and c["p_mannwhitney"] <= ORDERING_P:
                beyond.append(f"{'lower' if c['diff'] < 0 else 'higher'} over {window(lo, hi)}")
            parts.append(f"{fmt(c['mean_a'])} against {fmt(c['mean_b'])} over {window(lo, hi)} (difference "
                         f"{fmt(c['diff'])} [{fmt(c['diff_lo'])}, {fmt(c['diff_hi'])}], p {c['p_mannwhitney']:.2f})")
        if parts:
            lines.append(f"- **Our A-SILfD against the authors' code** ({', '.join(sorted(mine['task'].unique()))}, "
                         f"{int(mine['budget'].max()) // 1000}k, {mine['run'].nunique()} runs "
                         f"against their {their['run'].nunique()}{which}): ours averages " + "; ".join(parts) + ". "
                         + (f"Beyond noise (an interval excluding 0 and a rank test at p ≤ {ORDERING_P}): ours "
                            + ", ".join(beyond) + "."
                            if beyond else "Not separated from the noise of the runs: no window has both an "
                            f"interval excluding 0 and a rank test at p ≤ {ORDERING_P}."))
    return lines
