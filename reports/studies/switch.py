"""Kind ``switch``: runs with one switch on, each paired with the run of the same seed without it.

Options: ``against`` (a source: the runs without the switch), ``name`` (the switch's column
header), ``baseline`` (the other's, default "default"), ``columns`` (extra columns, from
``COLUMNS``), ``by_task`` (one table per task). A seed's two runs are identical until the switch
first acts, so each row gives that evaluation and the difference over the last window. Prose
values: ``{admissions}`` (a sentence: where the runs without the switch first admitted an episode into
B_e, from which the switch acts).
"""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd

from reports.studies.data import Evidence
from reports.studies.study import Option, Schema, Study, distinct_list, is_flag, is_text, one_of, source_check
from reports.studies.tables import Extra, fmt, paired_block


def first_admissions(runs: pd.DataFrame) -> pd.Series:
    """Per seed, the first evaluation step at which B_e had admitted an episode (seeds with none left out)."""
    return runs[runs["insertions"] > 0].groupby("seed")["step"].min()


def admissions_text(runs: pd.DataFrame, name: str) -> str:
    first = first_admissions(runs)
    if first.empty:
        return "None of our runs above admitted an episode into B_e."
    return (f"In {len(first)} of our {runs['seed'].nunique()} runs above B_e first admits an episode before the end "
            f"(seeds {', '.join(map(str, first.index))}: at the evaluations of steps "
            f"{', '.join(f'{s:,}' for s in first)}), so the {name} changes their data from there on.")


def first_admission(default: pd.DataFrame, name: str, baseline: str) -> Extra:
    admitted = first_admissions(default)

    def cell(mine: pd.DataFrame, _: pd.DataFrame) -> str:
        seed = mine["seed"].iloc[0]
        return f"{admitted[seed]:,}" if seed in admitted else "none"

    return "first admission into B_e (evaluation step)", cell


def experience_buffer_sizes(default: pd.DataFrame, name: str, baseline: str) -> Extra:
    def cell(mine: pd.DataFrame, other: pd.DataFrame) -> str:
        return f"{fmt(mine['size_e'].iloc[-1])} / {fmt(other['size_e'].iloc[-1])}"

    return f"B_e at the end, {baseline} / {name}", cell


COLUMNS: dict[str, Callable[[pd.DataFrame, str, str], Extra]] = {
    "first_admission": first_admission, "experience_buffer_sizes": experience_buffer_sizes}
"""the extra columns a switch study may ask for, each made from the runs without the switch"""
SCHEMA = Schema({"against": Option(source_check()), "name": Option(is_text), "baseline": Option(is_text, "default"),
                 "columns": Option(distinct_list(one_of(tuple(COLUMNS))), []), "by_task": Option(is_flag, False)},
                needs_windows=True)


def render(study: Study, evidence: Evidence) -> list[str]:
    switched, default = evidence.gather(study.runs, study), evidence.select(study.source("against"), study, "against")
    name, baseline = study.option("name"), study.option("baseline")
    extra = [COLUMNS[c](default, name, baseline) for c in study.option("columns")]
    lines = [study.prose(admissions=admissions_text(default, name)), ""]
    if not study.option("by_task"):
        return [*lines, *paired_block(study, default, switched, name, study.windows[-1], extra, baseline)]
    for task in sorted(switched["task"].unique()):
        lines += [f"{'#' * (study.level + 1)} {task}", "",
                  *paired_block(study, default[default["task"] == task], switched[switched["task"] == task], name,
                                study.windows[-1], extra, baseline)]
    return lines
