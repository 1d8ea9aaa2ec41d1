"""Kind ``precision``: the same runs in bf16 and in fp32, one block per task.

Options: ``tasks``. Per task, the window statistics of bf16 against fp32, the mean normalised
return over the last window with its t-interval and every run's value, and the curves.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from harness.core.tasks import TASKS
from reports.studies.data import Evidence
from reports.studies.study import Option, Schema, Study, Window, task_list
from reports.studies.tables import (
    SMALL_SAMPLE_NOTE,
    comparison_table,
    curve_table,
    mean_cell,
    missing,
    normalised_scores,
    window,
)

SCHEMA = Schema({"tasks": Option(task_list)}, needs_windows=True)


def precision_block(runs: pd.DataFrame, task: str, windows: Sequence[Window], level: str) -> list[str]:
    mine = runs[runs["task"] == task]
    fp32, bf16 = mine[mine["precision"] == "fp32"], mine[mine["precision"] == "bf16"]
    if fp32.empty and bf16.empty:
        return [f"{level} {task}", "", "Not run yet.", ""]
    if fp32.empty or bf16.empty:
        return [f"{level} {task}", "", *missing([("fp32", fp32), ("bf16", bf16)]), "",
                *curve_table([("bf16", bf16), ("fp32", fp32)]), ""]
    basic = TASKS[task].basic_reward
    lo, hi = windows[-1]
    lines = [f"{level} {task}", "", *comparison_table([("bf16", bf16), ("fp32", fp32)], windows), "",
             f"Normalised return (÷ basic reward {basic:g}) averaged over {window(lo, hi)}: the runs' mean "
             f"with its 95% t-interval, then each run's ({SMALL_SAMPLE_NOTE}):", "",
             "| precision | runs | mean [95% t] (per run) |", "|---|---|---|"]
    for name, frame in (("fp32", fp32), ("bf16", bf16)):
        (scores,) = normalised_scores(frame, task, windows[-1])
        lines.append(f"| {name} | {len(scores)} | {mean_cell(scores)} |")
    return [*lines, "", *curve_table([("bf16", bf16), ("fp32", fp32)]), ""]


def render(study: Study, evidence: Evidence) -> list[str]:
    runs = evidence.gather(study.runs, study)
    lines = [study.prose(), ""] if study.text else []
    for task in study.option("tasks"):
        lines += precision_block(runs, task, study.windows, "#" * (study.level + 1))
    return lines
