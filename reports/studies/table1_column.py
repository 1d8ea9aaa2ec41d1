"""Kind ``table1``: one method's column of the paper's Table 1 at the paper's budget, per task.

Options: ``name`` (the configuration, e.g. "paper text"), ``method`` (its row of the paper's
Table 1, ``reports.table1.PAPER_TABLE1``), ``tasks`` and ``seeds`` (the design: a seed that has not
finished is counted as missing, not left out silently), ``final_steps`` (the end of a trial).
Per task, from the finished trials only: Table 1's surpass step (``reports.table1``'s rule) of the
seed mean and of each seed, the evaluated performance (the seed mean's last evaluation ÷ the basic
reward), the 95% Student-t interval of the seeds' own and each seed's, beside the paper's values;
and the share of each seed's evaluations over its last ``final_steps`` that are above the basic
reward. The surpass rule is censored at the end of the run: a curve that ends just above the line
"surpasses" it from its last dip, however short the hold, and the share says whether the curve
settled above the line or at it. The sweep's committed report (``harness report`` of its folder) is
linked, and called out of date when a trial finished after it was drawn.
"""

from __future__ import annotations

from dataclasses import replace

import pandas as pd

from harness.core.tasks import TASKS
from reports.load import DEFAULT_VARIANT, FINISHED, NOT_STARTED, method_label
from reports.stats import t_interval
from reports.studies.data import Evidence
from reports.studies.study import Option, Schema, Study, is_positive_int, is_text, one_of, seed_list, task_list
from reports.studies.sweeps import committed_report_block, provenance_note, surpass_steps
from reports.studies.tables import for_task
from reports.table1 import PAPER_TABLE1, format_steps, table1

SCHEMA = Schema({"name": Option(is_text), "method": Option(one_of(tuple(PAPER_TABLE1))), "tasks": Option(task_list),
                 "seeds": Option(seed_list), "final_steps": Option(is_positive_int)}, reads_runs=False)


def waiting(trials: pd.DataFrame, seeds: list[int]) -> str:
    """The declared seeds with no finished trial, grouped by where they stand: "seeds 20, 30: none
    committed; seed 10: unfinished at 276k"."""
    labels: dict[str, list[int]] = {}
    for seed in seeds:
        mine = trials[trials["seed"] == seed]
        if (mine["status"] == FINISHED).any():
            continue
        if mine.empty:
            text = "none committed"
        else:
            status, step = mine["status"].iloc[0], mine["step"].iloc[0]
            text = f"{status} at {format_steps(step)}" if pd.notna(step) and status != NOT_STARTED else status
        labels.setdefault(text, []).append(seed)
    return "; ".join(f"seed{'s' * (len(s) > 1)} {', '.join(map(str, s))}: {text}" for text, s in labels.items())


def column(study: Study, evidence: Evidence) -> list[dict]:
    """One row per task: the finished seeds, ours (seed mean and per seed) and the paper's."""
    results = evidence.sweep(study.folder)
    method, seeds = study.option("method"), study.option("seeds")
    rows = []
    for task in study.option("tasks"):
        paper_performance, paper_step = PAPER_TABLE1[method][task]
        row = {"task": task, "basic": TASKS[task].basic_reward, "paper_performance": paper_performance,
               "paper_step": paper_step, "seeds": []}
        mine = for_task(results, task) if results is not None else None
        trials = (mine.trials[(mine.trials["algo"] == method) & mine.trials["seed"].isin(seeds)] if mine
                  else pd.DataFrame(columns=["trial_id", "seed", "status", "step"]))
        done = trials[trials["status"] == FINISHED].sort_values("seed", kind="stable")
        twice = sorted(set(done.loc[done["seed"].duplicated(), "seed"]))
        if twice:
            raise study.error("seeds", f"{task}: more than one finished {method} trial of seed {twice[0]} in "
                              f"{study.folder}/: one configuration per study")
        row["waiting"] = waiting(trials, seeds)
        for trial in done.itertuples():
            evals = mine.evals[mine.evals["trial_id"] == trial.trial_id].sort_values("x", kind="stable")
            final = evals.loc[evals["x"] > evals["x"].iloc[-1] - study.option("final_steps"), "return"]
            row["seeds"].append({"seed": int(trial.seed), "step": surpass_steps(evals, row["basic"]),
                                 "performance": float(evals["return"].iloc[-1]) / row["basic"],
                                 "above": float((final > row["basic"]).mean())})
        if len(done):
            cell = table1(replace(mine, trials=done, evals=mine.evals[mine.evals["trial_id"].isin(done["trial_id"])]))
            row.update(mean_step=format_steps(cell["surpass_step"].iloc[0]),
                       mean_performance=float(cell["performance"].iloc[0]), at_step=int(cell["at_step"].iloc[0]),
                       mean_above=sum(s["above"] for s in row["seeds"]) / len(row["seeds"]))
        rows.append(row)
    return rows


def per_seed(row: dict, key: str, template: str = "{}") -> str:
    return " / ".join(template.format(s[key]) for s in row["seeds"])


def interval(row: dict) -> str:
    """The 95% t-interval of the seeds' evaluated performance, "[0.36, 1.64]"; "" for one seed."""
    if len(row["seeds"]) < 2:
        return ""
    _, low, high = t_interval([s["performance"] for s in row["seeds"]])
    return f"[{low:.2f}, {high:.2f}]"


def render(study: Study, evidence: Evidence) -> list[str] | None:
    rows = column(study, evidence)
    seeds = study.option("seeds")
    results = evidence.sweep(study.folder)
    final = format_steps(study.option("final_steps"))
    notes = ([*provenance_note(results), *committed_report_block(results, f"{study.option('name')} trials")]
             if results is not None else [])
    lines = [study.prose(), "", *notes,
             "| task | seeds finished | surpass the basic reward: seed mean (per seed) | paper | evaluated "
             "performance: seed mean [95% t-interval] (per seed) | paper | evaluations above the basic reward in the "
             f"last {final}: mean of the seeds (per seed) | not finished |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        running = row["waiting"] or "–"
        paper = (format_steps(row["paper_step"]), f"{row['paper_performance']:.2f}")
        if not row["seeds"]:
            lines.append(f"| {row['task']} | 0 of {len(seeds)} | – | {paper[0]} | – | {paper[1]} | – | {running} |")
            continue
        done = ", ".join(str(s["seed"]) for s in row["seeds"])
        performance = " ".join(filter(None, (f"{row['mean_performance']:.2f}", interval(row),
                                             f"({per_seed(row, 'performance', '{:.2f}')})")))
        lines.append(f"| {row['task']} | {len(row['seeds'])} of {len(seeds)} ({done}) | {row['mean_step']} "
                     f"({per_seed(row, 'step')}) | {paper[0]} | {performance} | {paper[1]} | {row['mean_above']:.0%} "
                     f"({per_seed(row, 'above', '{:.0%}')}) | {running} |")
    return [*lines, ""]


def summary(study: Study, evidence: Evidence) -> list[str]:
    """Per task with a finished seed: does it surpass the basic reward, when per seed, and its
    evaluated performance beside the paper's; then the tasks still to run."""
    rows, seeds, name = column(study, evidence), study.option("seeds"), study.option("name")
    label = method_label(study.option("method"), DEFAULT_VARIANT)
    lines, unstarted = [], [row["task"] for row in rows if not row["seeds"]]
    for row in rows:
        if not row["seeds"]:
            continue
        surpassed, spread = row["mean_step"] != "No", interval(row)
        lines.append(
            f"- **Table 1's {label} column, {name}, {row['at_step'] // 1000}k steps** "
            f"({row['task']}, {len(row['seeds'])} of {len(seeds)} seeds finished): "
            + (f"surpasses the basic reward {row['basic']:g} from {row['mean_step']}" if surpassed
               else f"does not stay above the basic reward {row['basic']:g}")
            + f" (per seed {per_seed(row, 'step')}; the paper: {format_steps(row['paper_step'])}); evaluated "
            f"performance {row['mean_performance']:.2f} ("
            + (f"95% t-interval {spread}; " if spread else "")
            + f"per seed {per_seed(row, 'performance', '{:.2f}')}) against the paper's {row['paper_performance']:.2f}; "
            f"{row['mean_above']:.0%} of its evaluations in the last {format_steps(study.option('final_steps'))} "
            f"are above the basic reward (per seed {per_seed(row, 'above', '{:.0%}')}).")
    if unstarted:
        lines.append(f"- **Table 1's {label} column, {name}**: no finished seed yet on " + ", ".join(unstarted) + ".")
    return lines
