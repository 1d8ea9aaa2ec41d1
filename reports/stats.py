"""Aggregate statistics across tasks, the rliable way (Agarwal et al., NeurIPS 2021, "Deep RL at
the Edge of the Statistical Precipice"), on numpy and scipy.

The ``rliable`` package (1.2.0) installs beside numpy 2, but its ``arch`` 7.2 dependency fails
to import with pandas 3, and it brings arch, statsmodels, seaborn and absl-py for what is some
sixty lines here. The definitions follow its ``metrics.aggregate_iqm``, ``aggregate_mean`` and
``probability_of_improvement`` (whose point estimates these equal) and
``library.get_interval_estimates`` (percentile intervals of a stratified bootstrap).

Scores are normalised by the task's basic reward, one score per run (trial). A *stratum* is one
task × demo set; the stratified bootstrap resamples runs with replacement within each stratum
independently, so every resample keeps each stratum's number of runs.

- IQM: the mean of the middle 50% of all runs' scores pooled over strata
  (``scipy.stats.trim_mean(·, 0.25)``).
- Mean: the mean over strata of each stratum's mean score.
- P(X > Y): per stratum, the probability that a random run of X scores above a random run of Y
  (ties count one half: the Mann-Whitney U statistic over n·m), averaged over the strata both
  methods have.
- Median: the median over strata of each stratum's mean score.
- Optimality gap: γ − the mean over strata of each stratum's mean of min(score, γ), γ = 1 (the
  basic reward).
- Curves (``curve_table``): IQM and mean at every evaluation step, the bootstrap resampling
  whole runs (the same indices at every step), the curve form of rliable's sample-efficiency
  plots.
- Performance profile (``profile_table``): at each τ, the share of runs whose final score is
  above τ (strictly), averaged over strata: rliable's score distribution.
- 95% CI: the 2.5th and 97.5th percentiles of the statistic over ``REPS`` bootstrap resamples.

With the same number of runs in every stratum, the mean, median, optimality gap and profile
equal rliable's (which pools a runs × tasks matrix); with unequal numbers each stratum still
weighs the same here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import comb

import numpy as np
import pandas as pd
from scipy.stats import t as student_t
from scipy.stats import trim_mean

from harness.core.tasks import TASKS
from reports.load import DEFAULT_VARIANT, FINISHED, SweepResults, method_sort_key

REPS = 2000
LEVEL = 0.95
SEED = 0
REFERENCE = "asilfd"
"""the method whose improvement over every other method is estimated"""

Strata = Sequence[np.ndarray]  # one 1-D array of run scores per stratum


def iqm_of(resampled: Sequence[np.ndarray]) -> np.ndarray:
    """IQM of each resample; ``resampled[k]`` has shape (reps, runs in stratum k)."""
    return trim_mean(np.concatenate(resampled, axis=1), proportiontocut=0.25, axis=1)


def mean_of(resampled: Sequence[np.ndarray]) -> np.ndarray:
    return np.mean([r.mean(axis=1) for r in resampled], axis=0)


def median_of(resampled: Sequence[np.ndarray]) -> np.ndarray:
    return np.median([r.mean(axis=1) for r in resampled], axis=0)


GAMMA = 1.0
"""the optimality gap's target: the basic reward (a normalised score of 1)"""


def optimality_gap_of(resampled: Sequence[np.ndarray]) -> np.ndarray:
    """γ − the mean score after capping every run at γ: how far a method stays below the target."""
    return GAMMA - np.mean([np.minimum(r, GAMMA).mean(axis=1) for r in resampled], axis=0)


AGGREGATES: dict[str, Callable[[Sequence[np.ndarray]], np.ndarray]] = {
    "IQM": iqm_of, "Mean": mean_of, "Median": median_of, "Optimality gap": optimality_gap_of}


def _percentile_ci(samples: np.ndarray, level: float) -> tuple[float, float]:
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(samples, [tail, 100 - tail])
    return float(lo), float(hi)


def _resample(strata: Strata, reps: int, rng: np.random.Generator) -> list[np.ndarray]:
    return [s[rng.integers(0, len(s), size=(reps, len(s)))] for s in strata]


def interval_estimate(strata: Strata, statistic: Callable[[Sequence[np.ndarray]], np.ndarray],
                      reps: int = REPS, level: float = LEVEL, seed: int = SEED) -> tuple[float, float, float]:
    """(point estimate, CI low, CI high) of ``statistic`` under a stratified bootstrap."""
    strata = [np.asarray(s, dtype=float) for s in strata if len(s)]
    if not strata:
        return (np.nan, np.nan, np.nan)
    point = float(statistic([s[None, :] for s in strata])[0])
    boot = statistic(_resample(strata, reps, np.random.default_rng(seed)))
    return (point, *_percentile_ci(boot, level))


def interval_curve(strata: Sequence[np.ndarray], statistic: Callable[[Sequence[np.ndarray]], np.ndarray],
                   reps: int = REPS, level: float = LEVEL, seed: int = SEED) -> tuple[np.ndarray, ...]:
    """``interval_estimate`` at every evaluation step: ``strata[k]`` is (runs, steps), one
    normalised learning curve per run. The bootstrap resamples whole runs, one set of indices for
    every step, as rliable's sample-efficiency curves do. Returns point, CI low, CI high, each
    (steps,)."""
    strata = [np.asarray(s, dtype=float) for s in strata if len(s)]
    rng = np.random.default_rng(seed)
    index = [rng.integers(0, len(s), size=(reps, len(s))) for s in strata]
    tail = 100 * (1 - level) / 2
    out = np.empty((3, strata[0].shape[1]))
    for t in range(out.shape[1]):
        at_t = [s[:, t] for s in strata]
        boot = statistic([s[i] for s, i in zip(at_t, index)])
        out[0, t] = statistic([s[None, :] for s in at_t])[0]
        out[1:, t] = np.percentile(boot, [tail, 100 - tail])
    return out[0], out[1], out[2]


# ---------------------------------------------------------------------- a handful of runs
def t_interval(values: Sequence[float], level: float = LEVEL) -> tuple[float, float, float]:
    """(mean, low, high): the mean of the runs with its Student-t interval (n − 1 degrees of freedom).

    With a handful of runs a percentile bootstrap's interval is about [lowest run, highest run]
    (with 3 runs, one resample in 27 is each run alone) and covers far less than its nominal
    level; the t-interval widens as runs get fewer, at the price of assuming roughly normal scores.
    One run has no interval (nan).
    """
    x = np.asarray(values, float)
    if len(x) == 0:
        return (np.nan, np.nan, np.nan)
    if len(x) == 1:
        return (float(x[0]), np.nan, np.nan)
    half = student_t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
    return (float(x.mean()), float(x.mean() - half), float(x.mean() + half))


def welch_interval(a: Sequence[float], b: Sequence[float], level: float = LEVEL) -> tuple[float, float, float]:
    """(mean(a) − mean(b), low, high): Welch's t-interval of the difference (unequal variances,
    Welch–Satterthwaite degrees of freedom); nan bounds with fewer than two runs a side."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean()) if len(a) and len(b) else np.nan
    if min(len(a), len(b)) < 2:
        return (diff, np.nan, np.nan)
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    if va + vb == 0:
        return (diff, diff, diff)
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = student_t.ppf(0.5 + level / 2, dof) * np.sqrt(va + vb)
    return (diff, diff - half, diff + half)


def smallest_p(n_a: int, n_b: int) -> float:
    """The smallest one-sided p an exact rank test of n_a runs against n_b can give: every run of one
    group above every run of the other, 1 / C(n_a + n_b, n_a) (3 against 3: 0.05)."""
    return 1.0 / comb(n_a + n_b, n_a)


def profile_of(tau: float) -> Callable[[Sequence[np.ndarray]], np.ndarray]:
    """The score distribution at τ: the share of runs scoring above τ (mean over strata)."""
    return lambda resampled: np.mean([(r > tau).mean(axis=1) for r in resampled], axis=0)


def _p_greater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x (reps, n), y (reps, m) → per resample P(X > Y) + P(X = Y)/2."""
    diff = x[:, :, None] - y[:, None, :]
    return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(1, 2))


def probability_of_improvement(x: Strata, y: Strata, reps: int = REPS, level: float = LEVEL,
                               seed: int = SEED) -> tuple[float, float, float]:
    """P(X > Y) averaged over paired strata (``x[k]`` and ``y[k]`` are the same task), with its CI."""
    pairs = [(np.asarray(a, float), np.asarray(b, float)) for a, b in zip(x, y) if len(a) and len(b)]
    if not pairs:
        return (np.nan, np.nan, np.nan)
    point = float(np.mean([_p_greater(a[None], b[None])[0] for a, b in pairs]))
    rng = np.random.default_rng(seed)
    boot = np.mean([_p_greater(*_resample([a, b], reps, rng)) for a, b in pairs], axis=0)
    return (point, *_percentile_ci(boot, level))


# ---------------------------------------------------------------------- from a sweep
SCORES = {"final": "normalised return at the last evaluation",
          "average": "normalised return averaged over all evaluations (area under the curve / budget)"}


def run_scores(results: SweepResults) -> pd.DataFrame:
    """One row per finished trial: method, label, task, demos, seed, final, average (÷ basic reward)."""
    done = results.trials[results.trials["status"] == FINISHED]
    evals = results.evals[results.evals["trial_id"].isin(done["trial_id"])]
    rows = []
    for trial_id, run in evals.groupby("trial_id"):
        run = run.drop_duplicates("x", keep="last").sort_values("x")
        basic = TASKS[run["task"].iloc[0]].basic_reward
        first = run.iloc[0]
        rows.append({"trial_id": trial_id, "method": first["method"], "label": first["label"],
                     "algo": first["algo"], "variant": first["variant"], "task": first["task"],
                     "demos": first["demos"], "seed": first["seed"],
                     "final": run["return"].iloc[-1] / basic, "average": run["return"].mean() / basic})
    return pd.DataFrame(rows, columns=["trial_id", "method", "label", "algo", "variant", "task", "demos", "seed",
                                       "final", "average"])


def _strata(scores: pd.DataFrame, method: str, score: str, keys: list[tuple[str, str]]) -> list[np.ndarray]:
    mine = scores[scores["method"] == method]
    return [mine.loc[(mine["task"] == t) & (mine["demos"] == d), score].to_numpy() for t, d in keys]


def _methods(scores: pd.DataFrame) -> list[tuple[str, str]]:
    firsts = scores.drop_duplicates("method")
    order = sorted(zip(firsts["algo"], firsts["variant"], firsts["method"], firsts["label"]),
                   key=lambda t: method_sort_key(t[0], t[1]))
    return [(m, label) for _, _, m, label in order]


def aggregate_table(scores: pd.DataFrame, reps: int = REPS) -> pd.DataFrame:
    """method × score × statistic → estimate and 95% CI over that method's strata."""
    rows = []
    for method, label in _methods(scores):
        mine = scores[scores["method"] == method]
        keys = sorted(set(zip(mine["task"], mine["demos"])))
        for score in SCORES:
            strata = _strata(scores, method, score, keys)
            for name, statistic in AGGREGATES.items():
                point, lo, hi = interval_estimate(strata, statistic, reps=reps)
                rows.append({"method": method, "label": label, "score": score, "statistic": name,
                             "estimate": point, "ci_low": lo, "ci_high": hi,
                             "runs": int(sum(map(len, strata))), "strata": len(keys)})
    return pd.DataFrame(rows, columns=["method", "label", "score", "statistic", "estimate", "ci_low", "ci_high",
                                       "runs", "strata"])


def _comparisons(scores: pd.DataFrame) -> list[tuple[str, str, str, str, list[tuple[str, str]]]]:
    """(reference method, its label, other method, its label, the strata both have) for every
    other method sharing a stratum with A-SILfD (default variant); none without A-SILfD."""
    reference = scores[(scores["algo"] == REFERENCE) & (scores["variant"] == DEFAULT_VARIANT)]
    if reference.empty:
        return []
    ref_method, ref_label = reference["method"].iloc[0], reference["label"].iloc[0]
    ref_keys = set(zip(reference["task"], reference["demos"]))
    out = []
    for method, label in _methods(scores):
        mine = scores[scores["method"] == method]
        keys = sorted(ref_keys & set(zip(mine["task"], mine["demos"])))
        if method != ref_method and keys:
            out.append((ref_method, ref_label, method, label, keys))
    return out


def improvement_table(scores: pd.DataFrame, reps: int = REPS) -> pd.DataFrame:
    """P(A-SILfD > other) for every other method, over the strata both have."""
    columns = ["reference", "other", "score", "probability", "ci_low", "ci_high", "strata"]
    rows = []
    for ref_method, ref_label, method, label, keys in _comparisons(scores):
        for score in SCORES:
            p, lo, hi = probability_of_improvement(_strata(scores, ref_method, score, keys),
                                                   _strata(scores, method, score, keys), reps=reps)
            rows.append({"reference": ref_label, "other": label, "score": score, "probability": p,
                         "ci_low": lo, "ci_high": hi, "strata": len(keys)})
    return pd.DataFrame(rows, columns=columns)


POOLED = "pooled"
"""the ``task`` of a by-task table's row over all strata"""


def improvement_by_task(scores: pd.DataFrame, reps: int = REPS) -> pd.DataFrame:
    """P(A-SILfD > other) per stratum (task × demo set), each from that stratum's runs alone, then
    the pooled value of ``improvement_table`` (task ``POOLED``, demos empty) after them: a pooled
    probability can hide a reversal between tasks (0.11 on one and 1.00 on another pool into 0.56)."""
    columns = ["reference", "other", "score", "task", "demos", "probability", "ci_low", "ci_high", "strata", "runs",
               "other_runs"]
    per_task, pooled = [], []
    for ref_method, ref_label, method, label, keys in _comparisons(scores):
        for score in SCORES:
            mine, theirs = _strata(scores, ref_method, score, keys), _strata(scores, method, score, keys)
            for rows, (task, demos), x, y in [*((per_task, k, [a], [b]) for k, a, b in zip(keys, mine, theirs)),
                                              (pooled, (POOLED, ""), mine, theirs)]:
                p, lo, hi = probability_of_improvement(x, y, reps=reps)
                rows.append({"reference": ref_label, "other": label, "score": score, "task": task, "demos": demos,
                             "probability": p, "ci_low": lo, "ci_high": hi, "strata": len(x),
                             "runs": int(sum(map(len, x))),
                             "other_runs": int(sum(map(len, y)))})
    per_task.sort(key=lambda r: (r["task"], r["demos"]))  # stable: methods keep their order within a task
    return pd.DataFrame(per_task + pooled, columns=columns)


def task_table(scores: pd.DataFrame) -> pd.DataFrame:
    """method × score × stratum → the mean score of its runs with the 95% Student-t interval
    (``t_interval``: nan bounds for one run), the per-task values a pooled statistic averages over."""
    rows = []
    for method, label in _methods(scores):
        mine = scores[scores["method"] == method]
        for task, demos in sorted(set(zip(mine["task"], mine["demos"]))):
            cell = mine[(mine["task"] == task) & (mine["demos"] == demos)]
            for score in SCORES:
                mean, lo, hi = t_interval(cell[score].to_numpy())
                rows.append({"method": method, "label": label, "score": score, "task": task, "demos": demos,
                             "estimate": mean, "ci_low": lo, "ci_high": hi, "runs": len(cell)})
    return pd.DataFrame(rows, columns=["method", "label", "score", "task", "demos", "estimate", "ci_low", "ci_high",
                                       "runs"])


def run_curves(results: SweepResults) -> dict[str, pd.DataFrame]:
    """Per finished trial: its normalised return on the evaluation grid (index x; seeds aligned
    and gaps inside a run interpolated as in ``table1.seed_curves``)."""
    done = results.trials[results.trials["status"] == FINISHED]
    evals = results.evals[results.evals["trial_id"].isin(done["trial_id"])]
    curves = {}
    for trial_id, run in evals.groupby("trial_id"):
        curve = run.drop_duplicates("x", keep="last").set_index("x")["return"].sort_index()
        basic = TASKS[run["task"].iloc[0]].basic_reward
        curves[trial_id] = curve.interpolate(method="index", limit_area="inside") / basic
    return curves


def curve_table(results: SweepResults, reps: int = REPS) -> pd.DataFrame:
    """method × statistic (IQM, Mean) × evaluation step → estimate and 95% CI, over the steps
    every finished run of the method has evaluated."""
    scores, curves = run_scores(results), run_curves(results)
    rows = []
    for method, label in _methods(scores):
        mine = scores[scores["method"] == method]
        keys = sorted(set(zip(mine["task"], mine["demos"])))
        steps = sorted(set.intersection(*(set(curves[t].dropna().index) for t in mine["trial_id"])))
        if not steps:
            continue
        strata = [np.array([curves[t].loc[steps].to_numpy() for t in
                            mine.loc[(mine["task"] == task) & (mine["demos"] == demos), "trial_id"]])
                  for task, demos in keys]
        for name in ("IQM", "Mean"):
            point, lo, hi = interval_curve(strata, AGGREGATES[name], reps=reps)
            rows += [{"method": method, "label": label, "statistic": name, "x": int(x), "estimate": e,
                      "ci_low": a, "ci_high": b, "runs": len(mine), "strata": len(keys)}
                     for x, e, a, b in zip(steps, point, lo, hi)]
    return pd.DataFrame(rows, columns=["method", "label", "statistic", "x", "estimate", "ci_low", "ci_high",
                                       "runs", "strata"])


def profile_table(scores: pd.DataFrame, reps: int = REPS, points: int = 51) -> pd.DataFrame:
    """Performance profiles of the final score: per method and threshold τ, the share of runs
    above τ with its 95% CI (rliable's ``create_performance_profile`` on the score distribution)."""
    top = max(1.25, float(scores["final"].max()) * 1.05) if len(scores) else 1.25
    taus = np.linspace(0.0, top, points)
    rows = []
    for method, label in _methods(scores):
        mine = scores[scores["method"] == method]
        keys = sorted(set(zip(mine["task"], mine["demos"])))
        strata = _strata(scores, method, "final", keys)
        for tau in taus:
            share, lo, hi = interval_estimate(strata, profile_of(float(tau)), reps=reps)
            rows.append({"method": method, "label": label, "tau": float(tau), "share": share,
                         "ci_low": lo, "ci_high": hi})
    return pd.DataFrame(rows, columns=["method", "label", "tau", "share", "ci_low", "ci_high"])
