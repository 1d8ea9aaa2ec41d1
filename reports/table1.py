"""Seed-mean curves, the one smoothing rule, the surpass step, and Table 1 beside the paper's.

Table 1 of the paper, for each algorithm × task (docs/reports.md, "Definitions", which also lists
the paper's values of ``PAPER_TABLE1``):

- Evaluated Performance = the seed-mean evaluation return at the last evaluation (the budget;
  500k steps in the paper) / the task's basic reward. Not smoothed.
- Surpass the Basic Reward = the first step after which the *smoothed* seed-mean evaluation
  curve stays above the basic reward for the rest of training; "No" if it never does.

The smoothing rule, stated once (``SMOOTHING_RULE``, printed under the table): a trailing
moving average over the last ``SMOOTHING_WINDOW`` evaluations of the seed-mean curve (fewer at
the start). Trailing, so the smoothed value at a step uses no later evaluation: a curve that
jumps above the line is credited a few evaluations late. The step given is that evaluation's grid
step (``reports.load.grid_step``: the multiple of ``eval_every`` at or below the step it was logged
at, an evaluation running at the first episode end past each multiple), so it can precede the
logged step by up to one evaluation interval.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from harness.core.tasks import TASKS
from reports.load import FINISHED, TASK_ORDER, SweepResults, method_sort_key, ordered

SMOOTHING_WINDOW = 5
SMOOTHING_RULE = (
    f"Smoothing (surpass step only): trailing mean over the last {SMOOTHING_WINDOW} evaluations of the "
    "seed-mean curve (fewer at the start). Surpass step = first evaluation step after which the smoothed "
    "curve stays strictly above the basic reward until the end of training; 'No' if it ends at or below it. "
    "Evaluated performance = unsmoothed seed-mean return at the last evaluation / basic reward."
)

# The paper's Table 1: (evaluated performance, surpass step or None for "No"), by algorithm and task.
PAPER_TABLE1: dict[str, dict[str, tuple[float, int | None]]] = {
    "redq": {"Ant-v5": (1.17, 340_000), "HalfCheetah-v5": (1.13, 320_000),
             "Hopper-v5": (0.95, None), "Walker2d-v5": (1.09, 410_000)},
    "redq_bc": {"Ant-v5": (1.20, 380_000), "HalfCheetah-v5": (1.25, 180_000),
                "Hopper-v5": (1.01, 420_000), "Walker2d-v5": (1.20, 260_000)},
    "redq_lfd": {"Ant-v5": (1.22, 210_000), "HalfCheetah-v5": (1.46, 120_000),
                 "Hopper-v5": (1.02, 240_000), "Walker2d-v5": (1.37, 200_000)},
    "asilfd": {"Ant-v5": (1.24, 180_000), "HalfCheetah-v5": (1.48, 120_000),
               "Hopper-v5": (1.05, 180_000), "Walker2d-v5": (1.43, 130_000)},
}


def smooth(values: np.ndarray, window: int = SMOOTHING_WINDOW) -> np.ndarray:
    """Trailing moving average: ``out[i] = mean(values[max(0, i-window+1) : i+1])``."""
    values = np.asarray(values, dtype=float)
    csum = np.concatenate([[0.0], np.cumsum(values)])
    i = np.arange(len(values))
    start = np.maximum(0, i - window + 1)
    return (csum[i + 1] - csum[start]) / (i + 1 - start)


def surpass_step(steps, values, threshold: float, window: int = SMOOTHING_WINDOW) -> int | None:
    """First step after which ``smooth(values)`` stays above ``threshold`` to the end, else None."""
    steps, values = np.asarray(steps), np.asarray(values, dtype=float)
    if len(values) == 0:
        return None
    above = smooth(values, window) > threshold
    if not above[-1]:
        return None
    below = np.flatnonzero(~above)
    return int(steps[below[-1] + 1] if len(below) else steps[0])


def format_steps(step: float | None) -> str:
    """180000 → '180k' (Table 1's style); None → 'No'."""
    if step is None or (isinstance(step, float) and math.isnan(step)):
        return "No"
    if step >= 10_000:
        return f"{step / 1000:.0f}k"
    if step >= 1000:
        return f"{step / 1000:.1f}k"
    return f"{int(step)}"


def seed_curves(evals: pd.DataFrame) -> pd.DataFrame:
    """One cell's evaluations → a grid-step × seed table of returns. A seed missing a grid step
    inside its own range (an episode spanned two evaluation points) is interpolated linearly;
    beyond its last evaluation it stays NaN."""
    wide = (evals.drop_duplicates(["seed", "x"], keep="last")
            .pivot(index="x", columns="seed", values="return").sort_index())
    return wide.interpolate(method="index", limit_area="inside")


def seed_mean_curve(evals: pd.DataFrame) -> pd.DataFrame:
    """x, mean, std (ddof=1; NaN for one seed), n (seeds with a value at x)."""
    wide = seed_curves(evals)
    return pd.DataFrame({"x": wide.index.to_numpy(), "mean": wide.mean(axis=1).to_numpy(),
                         "std": wide.std(axis=1, ddof=1).to_numpy(), "n": wide.notna().sum(axis=1).to_numpy()})


def table1(results: SweepResults, basic_rewards: dict[str, float] | None = None) -> pd.DataFrame:
    """Long Table 1: one row per method × demos × task, ours and the paper's values.

    A cell whose trials have not all finished is computed over the steps every seed reached
    (``complete`` False, ``at_step`` says where it ends) and marked in the rendered table.
    """
    basic = {t: s.basic_reward for t, s in TASKS.items()} | (basic_rewards or {})
    rows = []
    trials, all_evals = results.by_demo_set(results.trials), results.by_demo_set(results.evals)
    for (method, demos, task), cell in trials.groupby(["method", "demos", "task"]):
        algo, variant, label = cell["algo"].iloc[0], cell["variant"].iloc[0], cell["label"].iloc[0]
        evals = all_evals[(all_evals["method"] == method) & (all_evals["demos"] == demos)
                          & (all_evals["task"] == task)]
        finished = int((cell["status"] == FINISHED).sum())
        row = {"method": method, "label": label, "algo": algo, "variant": variant, "demos": demos, "task": task,
               "basic_reward": basic[task], "seeds_expected": len(cell), "seeds_finished": finished,
               "seeds_with_data": int(evals["seed"].nunique()), "complete": finished == len(cell)}
        paper = PAPER_TABLE1.get(algo, {}).get(task) if variant == "default" else None
        row["paper_performance"] = paper[0] if paper else math.nan
        row["paper_surpass_step"] = paper[1] if paper else math.nan
        row["paper"] = f"{paper[0]:.2f}/{format_steps(paper[1])}" if paper else ""
        if evals.empty:
            rows.append({**row, "at_step": math.nan, "final_return": math.nan, "performance": math.nan,
                         "surpass_step": math.nan, "ours": "missing", "seeds": "", "performance_per_seed": "",
                         "surpass_per_seed": ""})
            continue
        curve = seed_mean_curve(evals)
        # the range every seed with data reached: up to the earliest last evaluation among seeds
        end = evals.groupby("seed")["x"].max().min()
        common = curve[(curve["x"] <= end) & (curve["n"] == row["seeds_with_data"])]
        if common.empty:  # the seeds share no evaluation step (cannot happen for finished trials)
            common = curve[curve["n"] == curve["n"].max()]
        final = float(common["mean"].iloc[-1])
        step = surpass_step(common["x"].to_numpy(), common["mean"].to_numpy(), basic[task])
        performance = final / basic[task]
        # each seed's own curve by the same rules, to the same end: the spread behind the seed mean
        wide = seed_curves(evals)
        per_seed = {seed: wide.loc[wide.index <= common["x"].iloc[-1], seed].dropna() for seed in wide.columns}
        rows.append({**row, "at_step": int(common["x"].iloc[-1]), "final_return": final,
                     "performance": performance, "surpass_step": math.nan if step is None else step,
                     "ours": f"{performance:.2f}/{format_steps(step)}",
                     "seeds": " / ".join(str(seed) for seed in per_seed),
                     "performance_per_seed": " / ".join(f"{curve.iloc[-1] / basic[task]:.2f}"
                                                        for curve in per_seed.values()),
                     "surpass_per_seed": " / ".join(
                         format_steps(surpass_step(curve.index.to_numpy(), curve.to_numpy(), basic[task]))
                         for curve in per_seed.values())})
    frame = pd.DataFrame(rows)
    order = sorted({(m, a, v) for m, a, v in zip(frame["method"], frame["algo"], frame["variant"])},
                   key=lambda t: method_sort_key(t[1], t[2]))
    frame["_m"] = frame["method"].map({m: i for i, (m, _, _) in enumerate(order)})
    frame["_t"] = frame["task"].map({t: i for i, t in enumerate(ordered(frame["task"], TASK_ORDER))})
    return frame.sort_values(["demos", "_m", "_t"]).drop(columns=["_m", "_t"]).reset_index(drop=True)


def table1_wide(table: pd.DataFrame, demos: str) -> pd.DataFrame:
    """The display form for one demo set: rows = methods, columns = (task, ours | paper)."""
    part = table[table["demos"] == demos]
    tasks = ordered(part["task"], TASK_ORDER)
    labels = list(dict.fromkeys(part["label"]))
    out = pd.DataFrame(index=labels)
    for task in tasks:
        cells = part[part["task"] == task].set_index("label")
        marked = [f"{o}{'' if c else ' †'}" for o, c in zip(cells["ours"], cells["complete"])]
        out[(task, "ours")] = pd.Series(marked, index=cells.index)
        out[(task, "paper")] = cells["paper"]
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    return out.fillna("–").replace("", "–")


def partial_note(table: pd.DataFrame) -> str:
    """The † footnote, listing incomplete cells (empty when every cell is complete)."""
    bad = table[~table["complete"]]
    if bad.empty:
        return ""
    items = [f"{r.label} {r.task} {r.demos}: {r.seeds_finished}/{r.seeds_expected} seeds finished"
             + ("" if math.isnan(r.at_step) else f", computed to step {int(r.at_step):,}") for r in bad.itertuples()]
    return "† incomplete cell — " + "; ".join(items)


def table1_markdown(table: pd.DataFrame) -> str:
    lines = ["# Table 1: evaluated performance / surpass the basic reward", ""]
    for demos in ordered(table["demos"], ("expert", "mixed", "imperfect")):
        wide = table1_wide(table, demos)
        tasks = list(dict.fromkeys(t for t, _ in wide.columns))
        basic = table.drop_duplicates("task").set_index("task")["basic_reward"]
        lines += [f"## demos: {demos}", "",
                  "| method | " + " | ".join(f"{t} ours | {t} paper" for t in tasks) + " |",
                  "|---|" + "---|---|" * len(tasks),
                  "| basic reward | " + " | ".join(f"{basic[t]:.0f} | {basic[t]:.0f}" for t in tasks) + " |"]
        for label, row in wide.iterrows():
            lines.append(f"| {label} | " + " | ".join(str(v) for v in row.to_numpy()) + " |")
        part = table[(table["demos"] == demos) & (table["seeds"] != "")]
        lines += ["", "Each seed's own curve by the same rules (the seed mean's performance is the mean of these; its "
                  "surpass step, on the smoothed seed mean, is not):", "",
                  "| method | task | seeds | evaluated performance per seed | surpass step per seed |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r.label} | {r.task} | {r.seeds} | {r.performance_per_seed} | {r.surpass_per_seed} |"
                  for r in part.itertuples()]
        lines.append("")
    note = partial_note(table)
    lines += [SMOOTHING_RULE, "", PAPER_NOTE] + ([note] if note else [])
    return "\n".join(lines) + "\n"


PER_SEED_NOTE = ("Each seed's own evaluated performance and surpass step, by the same rules: table1.md and "
                 "table1.csv (performance_per_seed, surpass_per_seed).")
PAPER_NOTE = ("Paper values: Table 1 of the paper (v2 tasks, 500k steps, seeds 10/20/30; the paper does not "
              "state the demo set, the paper_table1 sweep uses expert demos). 'Ours' at this sweep's budget.")
