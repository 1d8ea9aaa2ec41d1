"""Figures: learning curves (the paper's Figure 4), the ablations (Figures 5 and 6) and the
aggregate statistics. Built on ``matplotlib.figure.Figure`` directly (no pyplot, no global
backend), so a report can be built inside any process.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from harness.core.tasks import TASKS
from reports.load import DEMOS_ORDER, FINISHED, TASK_ORDER, SweepResults, method_sort_key, ordered
from reports.stats import POOLED, SCORES, t_interval
from reports.table1 import PAPER_TABLE1, seed_curves

PAGE = (11.69, 8.27)  # A4 landscape, inches
PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"]
REFERENCE_COLOR = "#d62728"  # A-SILfD (default) is always red
ASILFD_RATIO = 0.25  # A-SILfD's default ratio α (algorithms/asilfd.py; not imported: it imports torch)
OFF_SCALE = 1 / 3  # the basic-reward line is left off a panel whose data stay below this share of it
PAPER_FIGURE4 = ("asilfd", "redq", "awac", "iql", "sail", "opolo", "dac")
"""the algorithms of the paper's Figure 4: A-SILfD and its baselines table (REDQ, AWAC, IQL, SAIL,
OPOLO, DAC); its Table 1 compares A-SILfD with REDQ, REDQ-BC and REDQ-LfD (``PAPER_TABLE1``)"""
FENCE = 3.0
"""a run's return lies outside a panel's y-range when it is more than FENCE × max(P90 − P10, the
basic reward) beyond the panel's 10th–90th percentile of run returns"""


def steps_formatter(value: float, _pos=None) -> str:
    if value == 0:
        return "0"
    if abs(value) >= 1000:
        return f"{value / 1000:g}k"
    return f"{value:g}"


def method_colors(methods: list[tuple[str, str, str]]) -> dict[str, str]:
    """(method, algo, variant) → a colour, stable for a method across all figures of a report."""
    colors, i = {}, 0
    for method, algo, variant in sorted(methods, key=lambda t: method_sort_key(t[1], t[2])):
        if algo == "asilfd" and variant == "default":
            colors[method] = REFERENCE_COLOR
        else:
            colors[method] = PALETTE[i % len(PALETTE)]
            i += 1
    return colors


def panel_notes(trials: pd.DataFrame, has_evals: set[tuple[str, str]],
                labels: dict) -> dict[tuple[str, str], str]:
    """Per (demos, task) panel: what is missing there. ``trials`` has group, demos, task, status."""
    out = {}
    for (demos, task), cell in trials.groupby(["demos", "task"]):
        if (demos, task) not in has_evals:
            counts = cell["status"].value_counts()
            out[(demos, task)] = "no evaluations yet:\n" + ", ".join(f"{n} {s}" for s, n in counts.items())
            continue
        lines = [f"† {labels.get(g, g)}: {int((part['status'] == FINISHED).sum())}/{len(part)} seeds finished"
                 for g, part in cell.groupby("group", sort=False) if (part["status"] != FINISHED).any()]
        if lines:
            out[(demos, task)] = "\n".join(lines)
    return out


SHORT_CURVE = 25  # evaluations; curves this short get a marker at each point
RUN_LINE = "run"
MEAN_LINE = "mean"
BAND = "band"
"""gids of a curve figure's artists: one thin line per run, the mean line, the t-interval band"""


def run_band(evals: pd.DataFrame) -> pd.DataFrame:
    """x, mean, low, high, n: at every grid step the mean over the runs that have a value there,
    with its 95% Student-t interval (``reports.stats.t_interval``, the tables' interval; nan
    bounds where one run has a value)."""
    wide = seed_curves(evals)
    rows = [t_interval(row.dropna().to_numpy()) for _, row in wide.iterrows()]
    band = pd.DataFrame(rows, columns=["mean", "low", "high"])
    return band.assign(x=wide.index.to_numpy(), n=wide.notna().sum(axis=1).to_numpy())[
        ["x", "mean", "low", "high", "n"]]


def robust_range(values: np.ndarray, scale: float) -> tuple[float, float]:
    """The range of ``values`` that a diverging run does not set: of the values within ``FENCE`` ×
    max(P90 − P10, ``scale``) of their 10th–90th percentile (nearest rank, so that one value among a
    few does not move a percentile)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    p10, p90 = np.percentile(values, [10, 90], method="nearest")
    reach = FENCE * max(p90 - p10, scale)
    inside = values[(values >= p10 - reach) & (values <= p90 + reach)]
    return float(inside.min()), float(inside.max())


def precision_text(trials: pd.DataFrame) -> str:
    """The precision of a line's trials: 'bf16', or 'bf16 ×2, fp32 ×1' where they mix ('?': not recorded)."""
    counts = trials.drop_duplicates("trial_id")["precision"].fillna("?").astype(str).value_counts().sort_index()
    if len(counts) == 1:
        return str(counts.index[0])
    return ", ".join(f"{precision} ×{n}" for precision, n in counts.items())


def curves_figure(evals: pd.DataFrame, trials: pd.DataFrame, groups: list[tuple], title: str,
                  notes: list[str] | None = None) -> Figure:
    """A demos × task grid of panels; per panel and group one thin line per run (seed) and the mean
    over runs with its 95% t-interval band (``run_band``), on a y-range a diverging run does not set
    (``robust_ylim``; a panel names the runs it cuts).

    ``evals`` needs the columns group, demos, task, seed, x, return; ``trials`` (trial_id, group,
    demos, task, status, and precision where known: the legend gives each group's) says what is
    missing or unfinished in each panel; ``groups`` lists (group, legend label, colour) in legend order.
    """
    demos_rows = ordered(trials["demos"].unique(), DEMOS_ORDER)
    task_cols = ordered(trials["task"].unique(), TASK_ORDER)
    marks = panel_notes(trials, set(zip(evals["demos"], evals["task"])), {g: label for g, label, _ in groups})
    legends = {g: f"{label} — {precision_text(trials[trials['group'] == g])}" if "precision" in trials else label
               for g, label, _ in groups}
    fig = Figure(figsize=PAGE, layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(demos_rows), len(task_cols), squeeze=False))
    handles = {}
    for r, demos in enumerate(demos_rows):
        for c, task in enumerate(task_cols):
            ax = axes[r, c]
            cell = evals[(evals["demos"] == demos) & (evals["task"] == task)]
            basic = TASKS[task].basic_reward
            runs = {}
            for group, label, color in groups:
                part = cell[cell["group"] == group]
                if part.empty:
                    continue
                wide, band = seed_curves(part), run_band(part)
                runs[label] = wide
                for seed in wide.columns:
                    ax.plot(wide.index, wide[seed], color=color, lw=0.6, alpha=0.35, gid=RUN_LINE, zorder=1)
                # Markers on short curves, so that a single evaluation still shows as a point.
                marker = "o" if len(band) <= SHORT_CURVE else None
                (line,) = ax.plot(band["x"], band["mean"], color=color, lw=1.6, label=legends[group], marker=marker,
                                  ms=3, gid=MEAN_LINE, zorder=3)
                ax.fill_between(band["x"], band["low"], band["high"], color=color, alpha=0.18, lw=0, gid=BAND,
                                zorder=2)
                handles[legends[group]] = line
            if cell.empty:
                ax.text(0.5, 0.5, marks.get((demos, task), "no evaluations"), ha="center", va="center",
                        transform=ax.transAxes, color="0.4")
            else:
                low, high = robust_range(np.concatenate([w.to_numpy().ravel() for w in runs.values()]), basic)
                if high >= OFF_SCALE * basic:
                    handles["basic reward"] = ax.axhline(basic, color="0.25", ls="--", lw=1.0, label="basic reward")
                    low, high = min(low, basic), max(high, basic)
                else:
                    ax.text(0.98, 0.97, f"basic reward {basic:.0f} off scale ↑", ha="right", va="top",
                            transform=ax.transAxes, fontsize=7, color="0.35")
                pad = 0.05 * (high - low) or 0.05 * max(abs(high), 1.0)
                low, high = low - pad, high + pad
                ax.set_ylim(low, high)
                cut = [f"{label} seed {seed}: {wide[seed].min():.3g} to {wide[seed].max():.3g}"
                       for label, wide in runs.items() for seed in wide.columns
                       if wide[seed].max() > high or wide[seed].min() < low]
                if cut:
                    ax.text(0.02, 0.97, "clipped (beyond the y-range):\n" + "\n".join(cut), ha="left", va="top",
                            transform=ax.transAxes, fontsize=6.5, color="#a04000", gid="clipped",
                            bbox={"facecolor": "white", "alpha": 0.75, "lw": 0})
                if (demos, task) in marks:
                    ax.text(0.02, 0.03, marks[(demos, task)], ha="left", va="bottom", transform=ax.transAxes,
                            fontsize=7, color="#a04000", bbox={"facecolor": "white", "alpha": 0.75, "lw": 0})
            ax.xaxis.set_major_formatter(FuncFormatter(steps_formatter))
            ax.xaxis.set_major_locator(MaxNLocator(5))
            ax.yaxis.set_major_locator(MaxNLocator(5))
            ax.tick_params(labelsize=8)
            ax.grid(alpha=0.25, lw=0.5)
            if cell.empty:
                ax.set_xticks([])
                ax.set_yticks([])
            if r == 0:
                ax.set_title(task, fontsize=10)
            if c == 0:
                ax.set_ylabel(f"{demos} demos\nevaluation return", fontsize=9)
            if r == len(demos_rows) - 1:
                ax.set_xlabel("environment steps", fontsize=9)
    labels = [legends[g] for g, _, _ in groups if legends[g] in handles]
    labels += ["basic reward"] if "basic reward" in handles else []
    ncol = len(labels) if len(labels) <= 6 else math.ceil(len(labels) / 2)
    below_title = 0.028 * title.count("\n")
    fig.legend([handles[k] for k in labels], labels, loc="upper center", bbox_to_anchor=(0.5, 0.968 - below_title),
               ncol=ncol, fontsize=9, frameon=False)
    _title_and_notes(fig, title, notes or [], top=0.965 - below_title - 0.032 * math.ceil(len(labels) / ncol))
    return fig


def paper_methods(methods: list[tuple[str, str, str]]) -> str:
    """Which of (label, algo, variant) are the paper's Figure 4's methods and which its Table 1's
    (the configuration its figures name: default variants only), which are one of those in another
    configuration (the paper-text variant, an ablation's), and which are not in the paper."""
    kinds: dict[str, list[str]] = {}
    for label, algo, variant in methods:
        default = variant == "default"
        kind = ("in the paper's Figure 4 and Table 1" if default and algo in PAPER_FIGURE4 and algo in PAPER_TABLE1
                else "only in its Figure 4" if default and algo in PAPER_FIGURE4
                else "only in its Table 1" if default and algo in PAPER_TABLE1
                else "a paper method in another configuration" if algo in PAPER_FIGURE4 or algo in PAPER_TABLE1
                else "not in the paper")
        kinds.setdefault(kind, []).append(label)
    order = ("in the paper's Figure 4 and Table 1", "only in its Figure 4", "only in its Table 1",
             "a paper method in another configuration", "not in the paper")
    return "; ".join(f"{kind}: {', '.join(kinds[kind])}" for kind in order if kind in kinds)


def _title_and_notes(fig: Figure, title: str, notes: list[str], note_size: float = 7.5, top: float = 0.965) -> None:
    """A title above the layout (a legend may sit between it and ``top``) and notes below it."""
    fig.text(0.5, 0.995, title, ha="center", va="top", fontsize=12, weight="bold")
    notes = [line for note in notes for line in textwrap.wrap(note, int(1400 / note_size))]
    if notes:
        fig.text(0.01, 0.004, "\n".join(notes), fontsize=note_size, color="0.25", va="bottom")
    bottom = 0.022 * len(notes)
    fig.get_layout_engine().set(rect=(0, bottom, 1, top - bottom))


# ---------------------------------------------------------------------- the three curve figures
def figure4(results: SweepResults, colors: dict[str, str], notes: list[str]) -> Figure:
    evals = results.by_demo_set(results.evals).assign(group=lambda f: f["method"])
    trials = results.by_demo_set(results.trials).assign(group=lambda f: f["method"])
    order = sorted(zip(trials["method"], trials["label"], trials["algo"], trials["variant"]),
                   key=lambda t: method_sort_key(t[2], t[3]))
    methods = list(dict.fromkeys(order))
    groups = [(m, label, colors[m]) for m, label, _, _ in methods]
    title = ("Figure 4: learning curves (mean over runs, 95% t-interval; thin lines: runs)\n"
             + paper_methods([(label, algo, variant) for _, label, algo, variant in methods]))
    return curves_figure(evals, trials, groups, title, notes)


def ablation(results: SweepResults, param: str, default: Any) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(evals, trials) of an ablation of A-SILfD's ``param``, with ``group`` = its resolved value.

    Trials are compared when their overrides (trial.json) are equal once ``param`` is left out,
    whatever their variants are named: budget scaling and sweep-wide parameters stay in both.
    Per task × demo set, the largest such family with two or more values of ``param`` is kept,
    one trial per (value, seed); cells without one are left out.
    """
    trials = results.trials[(results.trials["algo"] == "asilfd") & results.trials["task"].isin(TASKS)].copy()
    trials["group"] = [p.get(param, o.get(param, default)) for p, o in zip(trials["params"], trials["overrides"])]
    trials["rest"] = [json.dumps({k: v for k, v in o.items() if k != param}, sort_keys=True, default=str)
                      for o in trials["overrides"]]
    trials = trials.sort_values("variant", key=lambda v: v != "default", kind="stable")
    kept = []
    for _, cell in trials.groupby(["task", "demos"]):
        families = [f for _, f in cell.groupby("rest") if f["group"].nunique() > 1]
        if families:
            best = max(families, key=lambda f: (f["group"].nunique(), len(f)))
            kept.append(best.drop_duplicates(["group", "seed"]))
    if not kept:
        return results.evals.iloc[:0].assign(group=None), trials.iloc[:0]
    trials = pd.concat(kept)
    return results.evals.merge(trials[["trial_id", "group"]], on="trial_id"), trials


def figure5(results: SweepResults, notes: list[str]) -> Figure | None:
    """With and without the policy constraint (the paper's Figure 5), when both are in the sweep."""
    evals, trials = ablation(results, "constraint", True)
    if trials.empty or evals.empty:
        return None
    groups = [(True, "A-SILfD (with the policy constraint)", "black"),
              (False, "Basic (no policy constraint)", REFERENCE_COLOR)]
    return curves_figure(evals, trials, groups, "Figure 5: the importance of the policy constraint", notes)


def figure6(results: SweepResults, notes: list[str]) -> Figure | None:
    """A-SILfD at each value of the B_e ratio (the paper's Figure 6), when the sweep has several."""
    evals, trials = ablation(results, "ratio", ASILFD_RATIO)
    if trials.empty or evals.empty:
        return None
    trials["group"] = trials["group"].astype(float)
    evals["group"] = evals["group"].astype(float)
    values = sorted(trials["group"].unique())
    groups = [(v, f"ratio={v:g}" + (" (default)" if v == ASILFD_RATIO else ""), PALETTE[i % len(PALETTE)])
              for i, v in enumerate(values)]
    return curves_figure(evals, trials, groups, "Figure 6: share of each mini-batch drawn from B_e (ratio)", notes)


# ---------------------------------------------------------------------- statistics
def _intervals(ax, labels: list[str], est, lo, hi, colors: list[str], breaks: Sequence[int] = ()) -> None:
    """One bar per label, top to bottom, with a rule above each index in ``breaks`` (a new block)."""
    y = np.arange(len(labels))[::-1]
    ax.barh(y, np.asarray(hi) - np.asarray(lo), left=lo, height=0.55, color=colors, alpha=0.5)
    ax.scatter(est, y, marker="|", s=250, c="black", linewidths=2, zorder=3, clip_on=False)
    ax.set_yticks(y, labels, fontsize=7 if len(labels) > 8 else 8)
    ax.tick_params(axis="x", labelsize=8)
    ax.grid(axis="x", alpha=0.3, lw=0.5)
    ax.set_ylim(-0.7, len(labels) - 0.3)
    for i in breaks:
        ax.axhline(len(labels) - i - 0.5, color="0.4", lw=0.8)
    low, high = float(np.nanmin([*lo, *est])), float(np.nanmax([*hi, *est]))
    pad = 0.08 * (high - low) or 0.05 * max(abs(high), 1e-3)
    ax.set_xlim(low - pad, high + pad)


def _blocks(frame: pd.DataFrame) -> tuple[list[str], list[int]]:
    """A by-task frame's stratum names (the demo set too where the frame has several; 'pooled
    (N cells)' for ``POOLED`` rows) and the row indices where a stratum's block starts."""
    several = frame.loc[frame["task"] != POOLED, "demos"].nunique() > 1
    names = [f"pooled ({strata} cells)" if task == POOLED else f"{task} {demos}" if several else task
             for task, demos, strata in zip(frame["task"], frame["demos"], frame["strata"])]
    return names, [i for i in range(1, len(names)) if names[i] != names[i - 1]]


def stats_figure(aggregate: pd.DataFrame, improvement: pd.DataFrame, colors: dict[str, str],
                 notes: list[str], tasks: pd.DataFrame | None = None) -> Figure:
    """Per score, a row of panels: with ``tasks`` (``stats.task_table``) first each method's mean
    per task; then the pooled IQM and mean; last P(A-SILfD > Y), per task then pooled where
    ``improvement`` is ``stats.improvement_by_task`` (``improvement_table``: pooled only). The
    per-task values come first so that a pooled value cannot hide a reversal between tasks."""
    if "task" not in improvement:
        improvement = improvement.assign(task=POOLED, demos="")
    first = 0 if tasks is None else 1
    fig = Figure(figsize=PAGE, layout="constrained")
    axes = fig.subplots(len(SCORES), 3 + first, squeeze=False, width_ratios=[1.25] * first + [1, 1, 1.25])
    for r, score in enumerate(SCORES):
        if tasks is not None:
            ax = axes[r, 0]
            # stable: methods keep their order within a task
            part = tasks[tasks["score"] == score].sort_values(["task", "demos"], kind="stable").assign(strata=1)
            if part.empty:
                ax.set_axis_off()
            else:
                names, breaks = _blocks(part)
                _intervals(ax, [f"{n} · {label} ({runs})" for n, label, runs in zip(names, part["label"],
                                                                                    part["runs"])],
                           part["estimate"], part["ci_low"], part["ci_high"],
                           [colors.get(m, "0.5") for m in part["method"]], breaks)
                ax.set_title(f"per task: mean {score} score (runs), 95% t", fontsize=10)
                ax.set_xlabel("normalised score (÷ basic reward)", fontsize=8)
        for c, statistic in enumerate(("IQM", "Mean"), start=first):
            ax = axes[r, c]
            part = aggregate[(aggregate["score"] == score) & (aggregate["statistic"] == statistic)]
            if part.empty:
                ax.text(0.5, 0.5, "no finished trials", ha="center", va="center", transform=ax.transAxes)
                ax.set_axis_off()
                continue
            labels = [f"{label}\n({runs} run{'s' * (runs != 1)}, {strata} cell{'s' * (strata != 1)})"
                      for label, runs, strata in
                      zip(part["label"], part["runs"], part["strata"])]
            _intervals(ax, labels, part["estimate"], part["ci_low"], part["ci_high"],
                       [colors.get(m, "0.5") for m in part["method"]])
            ax.set_title(f"pooled {statistic}, {score}", fontsize=10)
            ax.set_xlabel("normalised score", fontsize=8)
            if c == first + 1:
                ax.tick_params(labelleft=False)
        ax = axes[r, first + 2]
        part = improvement[improvement["score"] == score]
        if part.empty:
            ax.text(0.5, 0.5, "P(A-SILfD > Y) needs finished runs of A-SILfD (default)\n"
                    "and of another method on the same task and demos",
                    ha="center", va="center", transform=ax.transAxes, fontsize=9)
            ax.set_axis_off()
            continue
        names, breaks = _blocks(part)
        _intervals(ax, [f"{n} · {other}" for n, other in zip(names, part["other"])], part["probability"],
                   part["ci_low"], part["ci_high"], [REFERENCE_COLOR] * len(part), breaks)
        ax.axvline(0.5, color="0.3", ls=":", lw=1)
        ax.set_xlim(-0.03, 1.03)
        ax.set_title(f"P({part['reference'].iloc[0]} > Y), {score} score", fontsize=10)
        ax.set_xlabel("probability of improvement", fontsize=8)
    _title_and_notes(fig, "Statistics per task, then pooled across tasks", notes)
    return fig


def efficiency_figure(curves: pd.DataFrame, profiles: pd.DataFrame, colors: dict[str, str],
                      notes: list[str]) -> Figure:
    """IQM and mean of the normalised return at every evaluation step with 95% CI bands, and the
    performance profile of the final score."""
    fig = Figure(figsize=PAGE, layout="constrained")
    axes = fig.subplots(1, 3, squeeze=False)[0]
    for ax, statistic in zip(axes[:2], ("IQM", "Mean")):
        part = curves[curves["statistic"] == statistic]
        for method, line in part.groupby("method", sort=False):
            color = colors.get(method, "0.5")
            # Markers on short lines: runs evaluated at one step only give one point, which a
            # line alone does not draw; its interval becomes an error bar.
            marker = "o" if len(line) <= SHORT_CURVE else None
            ax.plot(line["x"], line["estimate"], color=color, lw=1.6, label=line["label"].iloc[0], marker=marker,
                    ms=4)
            if len(line) == 1:
                below, above = line["estimate"] - line["ci_low"], line["ci_high"] - line["estimate"]
                ax.errorbar(line["x"], line["estimate"], yerr=[below.clip(lower=0), above.clip(lower=0)],
                            color=color, alpha=0.6, capsize=4, lw=1.2)
            else:
                ax.fill_between(line["x"], line["ci_low"], line["ci_high"], color=color, alpha=0.2, lw=0)
        ax.set_title(f"{statistic} of the normalised return", fontsize=10)
        ax.set_xlabel("environment steps", fontsize=8)
        ax.xaxis.set_major_formatter(FuncFormatter(steps_formatter))
    ax = axes[2]
    for method, line in profiles.groupby("method", sort=False):
        color = colors.get(method, "0.5")
        ax.plot(line["tau"], line["share"], color=color, lw=1.6, label=line["label"].iloc[0])
        ax.fill_between(line["tau"], line["ci_low"], line["ci_high"], color=color, alpha=0.2, lw=0, step=None)
    ax.axvline(1.0, color="0.3", ls=":", lw=1)
    ax.set_title("performance profile of the final score", fontsize=10)
    ax.set_xlabel("normalised score τ (1 = basic reward)", fontsize=8)
    ax.set_ylabel("share of runs with score > τ", fontsize=8)
    ax.set_ylim(-0.02, 1.02)
    for a in axes:
        a.grid(alpha=0.3, lw=0.5)
        a.tick_params(labelsize=8)
    if len(curves) or len(profiles):
        axes[2].legend(fontsize=7, loc="upper right")
    _title_and_notes(fig, "Sample efficiency and performance profiles (95% stratified-bootstrap CIs)", notes)
    return fig
