"""The report's learning-curve and statistics figures, on fabricated evaluations and scores: the
band is the tables' t-interval, every run is drawn, a diverging run does not set the y-range, each
line's precision is in the legend, and per-task P(A > B) stands before the pooled one."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PolyCollection

from reports import stats
from reports.figures import BAND, MEAN_LINE, RUN_LINE, curves_figure, paper_methods, run_band, stats_figure

STEPS = np.arange(1, 11) * 1000
RETURNS = {10: 900.0, 20: 1000.0, 30: 1150.0}  # Hopper's basic reward is 3500


def fabricated(returns: dict[int, float], group: str = "asilfd", task: str = "Hopper-v5",
               precision: dict[int, str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(evals, trials) of one group: seed → a return that rises with the step (× step / 10k)."""
    evals = pd.DataFrame([{"trial_id": f"{group}_s{seed}", "group": group, "demos": "expert", "task": task,
                           "seed": seed, "x": int(x), "return": value * x / STEPS[-1]}
                          for seed, value in returns.items() for x in STEPS])
    trials = pd.DataFrame([{"trial_id": f"{group}_s{seed}", "group": group, "demos": "expert", "task": task,
                            "status": "finished", "precision": (precision or {}).get(seed, "bf16")}
                           for seed in returns])
    return evals, trials


def panel(evals: pd.DataFrame, trials: pd.DataFrame, groups=(("asilfd", "A-SILfD", "red"),)):
    fig = curves_figure(evals, trials, list(groups), "t")
    return fig, fig.axes[0]


def test_the_band_is_the_t_interval_of_the_runs_mean():
    evals, trials = fabricated(RETURNS)
    band = run_band(evals)
    for row in band.itertuples():
        mean, low, high = stats.t_interval([v * row.x / STEPS[-1] for v in RETURNS.values()])
        assert (row.mean, row.low, row.high, row.n) == pytest.approx((mean, low, high, 3))
    _, ax = panel(evals, trials)
    (poly,) = [c for c in ax.collections if isinstance(c, PolyCollection) and c.get_gid() == BAND]
    ys = poly.get_paths()[0].vertices[:, 1]
    assert ys.max() == pytest.approx(band["high"].max()) and ys.min() == pytest.approx(band["low"].min())


def test_one_run_has_no_band():
    band = run_band(fabricated({10: 1000.0})[0])
    assert band["low"].isna().all() and band["high"].isna().all()


def test_every_run_is_a_thin_line_beneath_the_mean():
    evals, trials = fabricated(RETURNS)
    more, more_trials = fabricated({10: 500.0, 20: 600.0}, group="redq")
    _, ax = panel(pd.concat([evals, more]), pd.concat([trials, more_trials]),
                  (("asilfd", "A-SILfD", "red"), ("redq", "REDQ", "blue")))
    runs = [line for line in ax.lines if line.get_gid() == RUN_LINE]
    means = [line for line in ax.lines if line.get_gid() == MEAN_LINE]
    assert len(runs) == 5 and len(means) == 2
    assert all(r.get_linewidth() < m.get_linewidth() and r.get_zorder() < m.get_zorder()
               for r in runs for m in means)
    assert sorted(line.get_ydata()[-1] for line in runs) == sorted([900, 1000, 1150, 500, 600])


def test_a_diverging_run_does_not_set_the_y_range_and_is_named():
    evals, trials = fabricated(RETURNS)
    evals.loc[(evals["seed"] == 30) & (evals["x"] == STEPS[-1]), "return"] = 1e6
    _, ax = panel(evals, trials)
    low, high = ax.get_ylim()
    assert high < 4000 and low < 90  # the basic reward (3500) and the first evaluations stay in view
    (note,) = [t.get_text() for t in ax.texts if t.get_gid() == "clipped"]
    assert "A-SILfD seed 30" in note and "1e+06" in note and "seed 10" not in note
    # without it, nothing is clipped
    _, ax = panel(*fabricated(RETURNS))
    assert not [t for t in ax.texts if t.get_gid() == "clipped"]


def test_the_legend_gives_each_lines_precision():
    evals, trials = fabricated(RETURNS, precision={30: "fp32"})
    more, more_trials = fabricated({10: 500.0, 20: 600.0}, group="redq")
    fig, _ = panel(pd.concat([evals, more]), pd.concat([trials, more_trials]),
                   (("asilfd", "A-SILfD", "red"), ("redq", "REDQ", "blue")))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:2] == ["A-SILfD — bf16 ×2, fp32 ×1", "REDQ — bf16"]


def test_the_title_says_which_methods_are_the_papers_figure_4_and_table_1():
    text = paper_methods([("REDQ", "redq", "default"), ("REDQ-BC", "redq_bc", "default"),
                          ("IQL", "iql", "default"), ("A-SILfD", "asilfd", "default"),
                          ("A-SILfD [ratio=0.5]", "asilfd", "ratio=0.5"), ("PPO", "ppo", "default")])
    assert text == ("in the paper's Figure 4 and Table 1: REDQ, A-SILfD; only in its Figure 4: IQL; "
                    "only in its Table 1: REDQ-BC; a paper method in another configuration: A-SILfD [ratio=0.5]; "
                    "not in the paper: PPO")


def scores_with_a_reversal() -> pd.DataFrame:
    """A-SILfD below REDQ-LfD on Hopper in every pair, above it on Walker2d in every pair."""
    rows = []
    for task, ours, theirs in (("Hopper-v5", (0.3, 0.4, 0.5), (0.6, 0.7, 0.8)),
                               ("Walker2d-v5", (0.9, 1.0, 1.1), (0.2, 0.3, 0.4))):
        for algo, values in (("asilfd", ours), ("redq_lfd", theirs)):
            rows += [{"trial_id": f"{algo}_{task}_{seed}", "method": algo, "label": algo, "algo": algo,
                      "variant": "default", "task": task, "demos": "expert", "seed": seed, "final": v, "average": v}
                     for seed, v in zip((10, 20, 30), values)]
    return pd.DataFrame(rows)


def test_per_task_probabilities_stand_before_the_pooled_one():
    scores = scores_with_a_reversal()
    table = stats.improvement_by_task(scores, reps=50)
    final = table[table["score"] == "final"]
    assert list(zip(final["task"], final["probability"])) == [("Hopper-v5", 0.0), ("Walker2d-v5", 1.0),
                                                              (stats.POOLED, 0.5)]
    pooled = stats.improvement_table(scores, reps=50)
    assert final["probability"].iloc[-1] == pooled.loc[pooled["score"] == "final", "probability"].iloc[0]
    by_task = stats.task_table(scores)
    ours = by_task[(by_task["method"] == "asilfd") & (by_task["score"] == "final")]
    assert list(ours["estimate"]) == pytest.approx([0.4, 1.0])
    assert (ours["ci_low"].iloc[0], ours["ci_high"].iloc[0]) == pytest.approx(stats.t_interval([0.3, 0.4, 0.5])[1:])

    fig = stats_figure(stats.aggregate_table(scores, reps=50), table, {}, [], by_task)
    ax = fig.axes[3]  # the first score's P(A > Y) panel, after per task, IQM and mean
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ["Hopper-v5 · redq_lfd", "Walker2d-v5 · redq_lfd", "pooled (2 cells) · redq_lfd"]
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()][:2] == ["Hopper-v5 · redq_lfd (3)",
                                                                         "Hopper-v5 · asilfd (3)"]
