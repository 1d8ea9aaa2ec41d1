"""The statistics and Markdown pieces every study kind shares.

With three runs a percentile bootstrap's "95%" interval is about [lowest run, highest run] and
covers far less than 95%, so the tables give Student-t intervals and every run's value (t assumes
roughly normal scores; with so few runs nothing assumption-free can do better). Verdicts on an
ordering name the smallest p their rank test can reach and how many orderings were tested.

Grid steps: each evaluation sits at the grid step that scheduled it (``reports.load.grid_step``);
the authors' code evaluated on its own cadence, so its points are binned the same way onto the
2000-step grid.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

from harness.core.tasks import TASKS
from reports.load import UNRECORDED, SweepResults, split_by_provenance
from reports.stats import probability_of_improvement, smallest_p, t_interval, welch_interval
from reports.studies.study import Study, StudyError, Window

GRID = 2000

SMALL_SAMPLE_NOTE = ("with three runs a percentile bootstrap's interval is about [lowest run, highest run] and covers "
                     "far less than 95%, and the IQM of three runs is their mean")
"""why the tables give a t-interval and every run's value rather than bootstrap intervals and an IQM"""

FEW = 5
"""runs a side at or below which a comparison table says what its p and bootstrap interval cannot show"""

ORDERING_P = 0.05
"""one-sided rank-test level an ordering must also pass: with 3 runs a side only complete
separation does (exact p = 1/20), so a bootstrap interval of a few runs, which collapses to
[1, 1] once the runs separate, cannot call an ordering on its own"""


# ---------------------------------------------------------------------- statistics
def window_means(frame: pd.DataFrame, lo: int, hi: int, by: str = "run") -> pd.Series:
    """Each run's mean evaluation return over steps ``lo``–``hi`` (runs with no point there are
    left out); ``by`` names the column that tells runs apart (``trial_id`` for a sweep's)."""
    inside = frame[frame["step"].between(lo, hi)]
    return inside.groupby(by)["return"].mean()


def compare(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Group a against group b: means, Welch's 95% t-interval of mean(a) − mean(b), the two-sided
    Mann-Whitney U p-value and P(a > b) with its bootstrap interval."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff, lo, hi = welch_interval(a, b)
    p_improve, p_lo, p_hi = probability_of_improvement([a], [b])
    return {"n_a": len(a), "n_b": len(b), "mean_a": a.mean(), "mean_b": b.mean(),
            "diff": diff, "diff_lo": lo, "diff_hi": hi,
            "p_mannwhitney": mannwhitneyu(a, b, alternative="two-sided").pvalue,
            "p_improve": p_improve, "p_improve_lo": p_lo, "p_improve_hi": p_hi}


def curve(frame: pd.DataFrame) -> pd.DataFrame:
    """Mean evaluation return across runs at each grid step, with its 95% t-interval
    (``reports.stats.t_interval``). A run with several points in one grid cell contributes
    their mean."""
    binned = frame.assign(x=(frame["step"] // GRID) * GRID).groupby(["x", "run"])["return"].mean()
    rows = []
    for x, values in binned.groupby(level="x"):
        mean, lo, hi = t_interval(values.to_numpy())
        rows.append({"x": int(x), "runs": len(values), "mean": mean, "lo": lo, "hi": hi})
    return pd.DataFrame(rows)


def normalised_scores(frame: pd.DataFrame, task: str, last: Window) -> list[np.ndarray]:
    """Each run's mean return over the window ``last`` ÷ the task's basic reward (one stratum)."""
    return [window_means(frame, *last).to_numpy() / TASKS[task].basic_reward]


def window_comparisons(a: pd.DataFrame, b: pd.DataFrame,
                       windows: Sequence[Window]) -> list[tuple[int, int, pd.Series, pd.Series, dict | None]]:
    """For each window: its bounds, each group's per-run means, and ``compare`` of them (None where
    a group has fewer than two runs there)."""
    out = []
    for lo, hi in windows:
        ma, mb = window_means(a, lo, hi), window_means(b, lo, hi)
        out.append((lo, hi, ma, mb, compare(ma.to_numpy(), mb.to_numpy()) if min(len(ma), len(mb)) >= 2 else None))
    return out


def verdict(lo: float, hi: float, p_greater: float, p_less: float) -> str:
    if lo > 0.5 and p_greater <= ORDERING_P:
        return "holds"
    if hi < 0.5 and p_less <= ORDERING_P:
        return "reversed"
    return "not resolved"


@dataclass(frozen=True)
class Ordering:
    """A > B on per-run scores: P(A > B) with its bootstrap interval, the one-sided rank test, the verdict."""

    a: str
    b: str
    scores_a: np.ndarray
    scores_b: np.ndarray

    @property
    def ran(self) -> bool:
        return len(self.scores_a) > 0 and len(self.scores_b) > 0

    @cached_property
    def probability(self) -> tuple[float, float, float]:
        return probability_of_improvement([self.scores_a], [self.scores_b])

    def rank_test(self, alternative: str) -> float:
        # Exact even with ties: the normal approximation scipy falls back to could let 2 runs against
        # 3 reach p < 0.05, which no arrangement of them can.
        return mannwhitneyu(self.scores_a, self.scores_b, alternative=alternative, method="exact").pvalue

    @cached_property
    def p_greater(self) -> float:
        return self.rank_test("greater")

    @property
    def p_text(self) -> str:
        """The one-sided p beside the least p these numbers of runs can give: at 3 runs a side p 0.05
        is complete separation, and at 1 or 2 runs against 3 no result can reach 0.05."""
        return f"p {self.p_greater:.2f}, lowest possible {smallest_p(len(self.scores_a), len(self.scores_b)):.2f}"

    @property
    def verdict(self) -> str:
        if not self.ran:
            return "not run yet"
        _, lo, hi = self.probability
        return verdict(lo, hi, self.p_greater, self.rank_test("less"))


def for_task(results: SweepResults, task: str) -> SweepResults:
    return replace(results, trials=results.trials[results.trials["task"] == task],
                   evals=results.evals[results.evals["task"] == task])


# ---------------------------------------------------------------------- Markdown
def fmt(v: float, digits: int = 0) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def window(lo: int, hi: int) -> str:
    return f"{lo / 1000:g}k–{hi / 1000:g}k"


def runs_text(n: int) -> str:
    return f"{n} run" + "s" * (n != 1)


def mean_cell(values: np.ndarray) -> str:
    """The runs' mean with its 95% t-interval, then each run's value; one run has no interval."""
    if len(values) == 0:
        return "–"
    per_run = " / ".join(f"{float(v):.3f}" for v in values)
    if len(values) == 1:
        return f"{per_run} (1 run)"
    mean, lo, hi = t_interval(values)
    return f"{mean:.3f} [{lo:.3f}, {hi:.3f}] ({per_run})"


def provenance_line(frame: pd.DataFrame, whose: str) -> list[str]:
    """What the runs of ``frame`` trained on, from their provenance.json: the runs sharing a code
    version, CPU, CPU flags, torch and precision named together; those made before runs recorded it
    counted."""
    recorded, missing = split_by_provenance(frame.drop_duplicates("run"))
    fields = ["commit", "cpu", "cpu_flags", "torch", "precision"]
    parts = [f"{', '.join(f'`{r}`' for r in group['run'])} at `{commit}` on {cpu} (flags {flags}; torch {torch}; "
             f"{precision})" for (commit, cpu, flags, torch, precision), group
             in recorded.groupby(fields, sort=False, dropna=False)]
    if missing:
        parts.append(f"{'all ' if recorded.empty else 'the other '}{missing} {UNRECORDED}")
    return [f"What {whose} trained on (`provenance.json`): " + "; ".join(parts) + ".", ""] if parts else []


def missing(groups: Sequence[tuple[str, pd.DataFrame]]) -> list[str]:
    """A line for each group with no finished run (so a partial RESULTS.md says what it lacks)."""
    return [f"Not run yet: no finished run of *{name}*." for name, frame in groups if frame.empty]


def comparison_table(groups: Sequence[tuple[str, pd.DataFrame]], windows: Sequence[Window]) -> list[str]:
    """Two groups of runs: per-run window means, then the statistics for each window."""
    if missing(groups):
        return missing(groups)
    (name_a, a), (name_b, b) = groups
    comparisons = window_comparisons(a, b, windows)
    lines = []
    for lo, hi, ma, mb, _ in comparisons:
        lines.append(f"- {window(lo, hi)}: {name_a} " + " / ".join(fmt(v) for v in ma)
                     + f" (mean {fmt(ma.mean())}); {name_b} " + " / ".join(fmt(v) for v in mb)
                     + f" (mean {fmt(mb.mean())})")
    lines += ["", f"| window | runs {name_a} / {name_b} | mean {name_a} | mean {name_b} | difference [95% Welch t] "
              f"| Mann-Whitney p | P({name_a} > {name_b}) [95% CI] |", "|---|---|---|---|---|---|---|"]
    for lo, hi, ma, mb, c in comparisons:
        if c is None:
            lines.append(f"| {window(lo, hi)} | {len(ma)} / {len(mb)} | (statistics need two runs a side) ||||| ")
            continue
        lines.append(f"| {window(lo, hi)} | {c['n_a']} / {c['n_b']} | {fmt(c['mean_a'])} | "
                     f"{fmt(c['mean_b'])} | {fmt(c['diff'])} [{fmt(c['diff_lo'])}, {fmt(c['diff_hi'])}] | "
                     f"{c['p_mannwhitney']:.2f} | {c['p_improve']:.2f} [{c['p_improve_lo']:.2f}, "
                     f"{c['p_improve_hi']:.2f}] |")
    sizes = sorted({(c["n_a"], c["n_b"]) for *_, c in comparisons if c is not None and min(c["n_a"], c["n_b"]) <= FEW})
    if sizes:
        floors = ", ".join(f"{min(1.0, 2 * smallest_p(n_a, n_b)):.2f} at {n_a} against {n_b}" for n_a, n_b in sizes)
        lines += ["", f"With so few runs the two-sided Mann-Whitney p cannot fall below {floors}, and P({name_a} > "
                  f"{name_b})'s percentile-bootstrap interval spans about what the runs span: it covers less than 95%."]
    return lines


def curve_table(groups: Sequence[tuple[str, pd.DataFrame]]) -> list[str]:
    groups = [(name, frame) for name, frame in groups if not frame.empty]
    if not groups:
        return []
    curves = [(name, curve(frame).set_index("x")) for name, frame in groups]
    steps = sorted(set().union(*(c.index for _, c in curves)))
    lines = ["| step | " + " | ".join(f"{name} mean [95% t] (runs)" for name, _ in curves) + " |",
             "|---|" + "---|" * len(curves)]
    for x in steps:
        cells = []
        for _, c in curves:
            if x in c.index:
                r = c.loc[x]
                cells.append(f"{fmt(r['mean'])} [{fmt(r['lo'])}, {fmt(r['hi'])}] ({int(r['runs'])})")
            else:
                cells.append("")
        lines.append(f"| {x // 1000}k | " + " | ".join(cells) + " |")
    return lines


Extra = tuple[str, Callable[[pd.DataFrame, pd.DataFrame], str]]
"""a column of ``paired_block``: its header, and its cell from a seed's default and switched runs"""


def first_difference(a: pd.DataFrame, b: pd.DataFrame) -> str:
    """The first evaluation at which two runs differ, in return or in the step it fell on (runs
    evaluate at episode ends, so diverged runs evaluate at other steps); runs identical until a
    switch first acts are identical row by row until then."""
    pairs = zip(a[["step", "return"]].itertuples(index=False), b[["step", "return"]].itertuples(index=False))
    for (step_a, return_a), (step_b, return_b) in pairs:
        if (step_a, return_a) != (step_b, return_b):
            return f"{min(step_a, step_b):,}"
    if len(a) == len(b):
        return "never"
    shorter, longer = sorted((a, b), key=len)
    return f"{longer['step'].iloc[len(shorter)]:,} (the other run had ended)"


def paired_block(study: Study, default: pd.DataFrame, switched: pd.DataFrame, name: str, last: Window,
                 extra: Sequence[Extra] = (), baseline: str = "default") -> list[str]:
    """One switch against a baseline, seed by seed, on the window ``last``. A seed's two runs are
    identical until the switch first acts, so the pair differs only in what comes after it."""
    if switched.empty:
        return ["No finished run of it yet.", ""]
    lo, hi = last
    lines = ["| seed | " + "".join(f"{header} | " for header, _ in extra) + "first evaluation that differs | "
             f"{window(lo, hi)} {baseline} | {name} | {name} − {baseline} |", "|---|" + "---|" * (len(extra) + 4)]
    diffs = []
    for seed, other in switched.groupby("seed"):
        mine = default[default["seed"] == seed]
        if max(mine["run"].nunique(), other["run"].nunique()) > 1:
            raise StudyError(f"{study.path}: seed {seed} has more than one run of a kind "
                             f"({sorted({*mine['run'], *other['run']})}): pair them by hand, or filter with 'where'")
        a, b = window_means(mine, lo, hi), window_means(other, lo, hi)
        if a.empty:
            lines.append(f"| {seed} | " + "– | " * (len(extra) + 1) + f"(no {baseline} run) | {fmt(b.iloc[0])} | – |")
            continue
        diffs.append(b.iloc[0] - a.iloc[0])
        cells = [cell(mine, other) for _, cell in extra]
        lines.append(f"| {seed} | " + "".join(f"{c} | " for c in cells) + f"{first_difference(mine, other)} | "
                     f"{fmt(a.iloc[0])} | {fmt(b.iloc[0])} | {fmt(diffs[-1])} |")
    if len(diffs) >= 2:
        mean, d_lo, d_hi = t_interval(diffs)
        lines += ["", f"Mean paired difference ({name} − {baseline}) over {len(diffs)} seeds: {fmt(mean)} "
                  f"[{fmt(d_lo)}, {fmt(d_hi)}] (95% t-interval over seeds)."]
    return [*lines, ""]


def orderings_note(tested: int) -> str:
    """How many orderings a section tests, and what their verdicts can and cannot say."""
    return (f"{tested} orderings are tested here, each at p ≤ {ORDERING_P} without a correction for testing "
            f"several: were none of them true, about {tested * ORDERING_P:.1f} would still \"hold\" by chance. The "
            "smallest p column is the smallest one-sided p the exact test can give with these numbers of runs "
            "(3 against 3: 0.05), so \"holds\" at 3 runs a side means complete separation, the most 3 runs can show.")
