"""Kind ``table1``: one method's column of the paper's Table 1 at the paper's budget, per task.

Options: ``name`` (the configuration, e.g. "paper text"), ``method`` (its row of the paper's
Table 1, ``reports.table1.PAPER_TABLE1``), ``tasks`` and ``seeds`` (the design: a seed that has not
finished is counted as missing, not left out silently). Per task, from the finished trials only:
Table 1's surpass step (``reports.table1``'s rule) of the seed mean and of each seed, and the
evaluated performance (the seed mean's last evaluation ÷ the basic reward) and each seed's, beside
the paper's values.
"""

from __future__ import annotations

from dataclasses import replace

from harness.core.tasks import TASKS
from harness.trial.registry import ALGORITHMS
from reports.load import FINISHED, SweepResults
from reports.studies.data import Evidence
from reports.studies.study import Study
from reports.studies.sweeps import surpass_steps
from reports.studies.tables import for_task
from reports.table1 import PAPER_TABLE1, format_steps, table1

OPTIONS = frozenset({"name", "method", "tasks", "seeds"})


def finished_only(results: SweepResults) -> SweepResults:
    done = results.trials[results.trials["status"] == FINISHED]
    return replace(results, trials=done, evals=results.evals[results.evals["trial_id"].isin(done["trial_id"])])


def column(study: Study, evidence: Evidence) -> list[dict]:
    """One row per task: the finished seeds, ours (seed mean and per seed) and the paper's."""
    results = evidence.sweep(study.folder)
    done = finished_only(results) if results is not None else None
    method, seeds, tasks = study.option("method", str), study.option("seeds", list), study.option("tasks", list)
    if method not in PAPER_TABLE1:
        raise study.error("method", f"not a row of the paper's Table 1 (rows: {', '.join(PAPER_TABLE1)})")
    unknown = sorted(set(tasks) - set(PAPER_TABLE1[method]))
    if unknown:
        raise study.error("tasks", f"not columns of the paper's Table 1: {unknown}")
    rows = []
    for task in tasks:
        paper_performance, paper_step = PAPER_TABLE1[method][task]
        row = {"task": task, "basic": TASKS[task].basic_reward, "paper_performance": paper_performance,
               "paper_step": paper_step, "seeds": [], "running": []}
        if results is not None:
            mine = for_task(results, task)
            running = mine.trials[(mine.trials["status"] != FINISHED) & mine.trials["seed"].isin(seeds)]
            row["running"] = [(int(r.seed), int(r.step)) for r in running.itertuples() if r.step == r.step]
        if done is not None:
            mine = for_task(done, task)
            trials = mine.trials[mine.trials["seed"].isin(seeds)].sort_values("seed")
            for trial in trials.itertuples():
                evals = mine.evals[mine.evals["trial_id"] == trial.trial_id].sort_values("x")
                row["seeds"].append({"seed": int(trial.seed), "step": surpass_steps(evals, row["basic"]),
                                     "performance": float(evals["return"].iloc[-1]) / row["basic"]})
            if len(trials):
                cell = table1(replace(mine, trials=trials, evals=mine.evals[mine.evals["trial_id"].isin(
                    trials["trial_id"])]))
                row["mean_step"] = format_steps(cell["surpass_step"].iloc[0])
                row["mean_performance"] = float(cell["performance"].iloc[0])
                row["budget"] = int(trials["steps"].max())
        rows.append(row)
    return rows


def label(study: Study) -> str:
    method = study.option("method", str)
    return ALGORITHMS[method].label if method in ALGORITHMS else method


def per_seed(row: dict, key: str, fmt: str = "{}") -> str:
    return " / ".join(fmt.format(s[key]) for s in row["seeds"])


def render(study: Study, evidence: Evidence) -> list[str] | None:
    rows = column(study, evidence)
    seeds = study.option("seeds", list)
    lines = [study.prose(), "",
             "| task | seeds finished | surpass the basic reward: seed mean (per seed) | paper | evaluated "
             "performance: seed mean (per seed) | paper | not finished |", "|---|---|---|---|---|---|---|"]
    for row in rows:
        running = ", ".join(f"seed {s} at {format_steps(step)}" for s, step in row["running"]) or "–"
        paper = (format_steps(row["paper_step"]), f"{row['paper_performance']:.2f}")
        if not row["seeds"]:
            lines.append(f"| {row['task']} | 0 of {len(seeds)} | – | {paper[0]} | – | {paper[1]} | {running} |")
            continue
        finished = ", ".join(str(s["seed"]) for s in row["seeds"])
        lines.append(f"| {row['task']} | {len(row['seeds'])} of {len(seeds)} ({finished}) | {row['mean_step']} "
                     f"({per_seed(row, 'step')}) | {paper[0]} | {row['mean_performance']:.2f} "
                     f"({per_seed(row, 'performance', '{:.2f}')}) | {paper[1]} | {running} |")
    return [*lines, ""]


def summary(study: Study, evidence: Evidence) -> list[str]:
    """Per task with a finished seed: does it surpass the basic reward, when per seed, and its
    evaluated performance beside the paper's; then the tasks still to run."""
    rows, seeds, name = column(study, evidence), study.option("seeds", list), study.option("name", str)
    lines, waiting = [], [row["task"] for row in rows if not row["seeds"]]
    for row in rows:
        if not row["seeds"]:
            continue
        surpassed = row["mean_step"] != "No"
        lines.append(
            f"- **Table 1's {label(study)} column, {name}, {row['budget'] // 1000}k steps** "
            f"({row['task']}, {len(row['seeds'])} of {len(seeds)} seeds finished): "
            + (f"surpasses the basic reward {row['basic']:g} from {row['mean_step']}" if surpassed
               else f"does not stay above the basic reward {row['basic']:g}")
            + f" (per seed {per_seed(row, 'step')}; the paper: {format_steps(row['paper_step'])}); evaluated "
            f"performance {row['mean_performance']:.2f} (per seed {per_seed(row, 'performance', '{:.2f}')}) against "
            f"the paper's {row['paper_performance']:.2f}.")
    if waiting:
        lines.append(f"- **Table 1's {label(study)} column, {name}**: no finished seed yet on "
                     + ", ".join(waiting) + ".")
    return lines
