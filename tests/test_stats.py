"""Sample-efficiency statistics (reports/stats.py) against rliable's definitions on fixed data.

rliable does not import here (its ``arch`` dependency fails with pandas 3), so the expected
numbers are worked out by hand from its definitions (``rliable.metrics``, scores as a runs ×
tasks matrix): ``aggregate_iqm = trim_mean(scores, 0.25, axis=None)``, ``aggregate_mean =
mean(mean(scores, axis=0))``, ``aggregate_median = median(mean(scores, axis=0))``,
``aggregate_optimality_gap = γ − mean(minimum(scores, γ))``, and the score distribution of
``create_performance_profile`` = ``mean(scores > τ)``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from reports import stats

# 5 runs (rows) × 3 tasks (columns)
SCORES = np.array([[0.1, 1.2, 0.5],
                   [0.4, 0.8, 0.0],
                   [0.9, 1.5, 0.3],
                   [0.2, 0.6, 0.7],
                   [1.1, 0.9, 0.2]])
STRATA = [SCORES[:, k] for k in range(3)]
# By hand. IQM: of the 15 sorted scores drop the 3 lowest (0.0, 0.1, 0.2) and the 3 highest
# (1.1, 1.2, 1.5); the middle 9 sum to 5.3. Task means 0.54, 1.0, 0.34. Capped at 1 the scores
# sum to 2.6 + 4.3 + 1.7 = 8.6. Above 0.5: 2 + 5 + 1 = 8 of 15; above 0.9: 1 + 2 + 0 = 3.
EXPECTED = {"IQM": 5.3 / 9, "Mean": 1.88 / 3, "Median": 0.54, "Optimality gap": 1 - 8.6 / 15}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_point_estimates_equal_rliables_on_fixed_data(name):
    point, lo, hi = stats.interval_estimate(STRATA, stats.AGGREGATES[name], reps=500)
    assert point == pytest.approx(EXPECTED[name], abs=1e-12)
    assert lo <= point <= hi


def test_performance_profile_is_rliables_score_distribution():
    assert stats.interval_estimate(STRATA, stats.profile_of(0.5), reps=50)[0] == pytest.approx(8 / 15)
    assert stats.interval_estimate(STRATA, stats.profile_of(0.9), reps=50)[0] == pytest.approx(3 / 15)  # strictly
    assert stats.interval_estimate(STRATA, stats.profile_of(-1.0), reps=50)[:1] == (1.0,)


def test_curves_give_the_point_estimate_at_every_step():
    # three evaluation steps: the scores, twice the scores, the scores + 1
    curves = [np.stack([s, 2 * s, s + 1], axis=1) for s in STRATA]  # each (runs, steps)
    point, lo, hi = stats.interval_curve(curves, stats.iqm_of, reps=300)
    np.testing.assert_allclose(point, [EXPECTED["IQM"], 2 * EXPECTED["IQM"], EXPECTED["IQM"] + 1])
    point, *_ = stats.interval_curve(curves, stats.mean_of, reps=300)
    np.testing.assert_allclose(point, [EXPECTED["Mean"], 2 * EXPECTED["Mean"], EXPECTED["Mean"] + 1])
    assert np.all(lo <= point) and np.all(point <= hi)


def test_curve_bootstrap_resamples_whole_runs():
    # Each run's curve is flat: resampling whole runs gives the same interval at every step;
    # resampling each step on its own would not.
    curves = [np.repeat(s[:, None], 6, axis=1) for s in STRATA]
    _, lo, hi = stats.interval_curve(curves, stats.iqm_of, reps=400)
    assert np.ptp(lo) == 0 and np.ptp(hi) == 0 and hi[0] > lo[0]
    # and it is the interval of the single-step estimate with the same seed
    assert (lo[0], hi[0]) == pytest.approx(stats.interval_estimate(STRATA, stats.iqm_of, reps=400)[1:])


def test_profile_table_covers_every_method_and_falls_from_one_to_zero():
    scores = pd.DataFrame({"trial_id": [f"t{i}" for i in range(6)], "method": ["a"] * 3 + ["b"] * 3,
                           "label": ["A"] * 3 + ["B"] * 3, "algo": ["a"] * 3 + ["b"] * 3,
                           "variant": ["default"] * 6, "task": ["Hopper-v5"] * 6, "demos": ["expert"] * 6,
                           "seed": [1, 2, 3] * 2, "final": [0.2, 0.5, 1.1, 0.1, 0.3, 0.4],
                           "average": [0.0] * 6})
    table = stats.profile_table(scores, reps=50, points=11)
    assert set(table["method"]) == {"a", "b"} and len(table) == 22
    a = table[table["method"] == "a"].set_index("tau")["share"]
    assert a.iloc[0] == 1.0 and a.iloc[-1] == 0.0 and a.is_monotonic_decreasing
    assert a[a.index[a.index > 0.5][0]] == pytest.approx(1 / 3)


def test_the_t_interval_of_a_few_runs_is_wider_than_their_range():
    values = [0.2, 0.4, 0.8]
    mean, lo, hi = stats.t_interval(values)
    half = scipy.stats.t.ppf(0.975, 2) * np.std(values, ddof=1) / np.sqrt(3)
    assert mean == pytest.approx(np.mean(values)) and (lo, hi) == pytest.approx((mean - half, mean + half))
    assert lo < min(values) and hi > max(values)  # the bootstrap's interval would be about [0.2, 0.8]
    assert stats.t_interval([0.5])[0] == 0.5 and np.isnan(stats.t_interval([0.5])[1])


def test_welchs_interval_matches_scipys_welch_test():
    a, b = np.array([1.0, 2.0, 3.0, 4.5]), np.array([2.0, 3.0, 5.0])
    diff, lo, hi = stats.welch_interval(a, b)
    ci = scipy.stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert diff == pytest.approx(a.mean() - b.mean()) and (lo, hi) == pytest.approx((ci.low, ci.high))


def test_the_smallest_p_of_an_exact_rank_test():
    assert stats.smallest_p(3, 3) == pytest.approx(0.05) and stats.smallest_p(3, 2) == pytest.approx(0.1)
    a, b = [3.0, 4.0, 5.0], [0.0, 1.0, 2.0]  # complete separation reaches it
    assert scipy.stats.mannwhitneyu(a, b, alternative="greater", method="exact").pvalue == pytest.approx(
        stats.smallest_p(3, 3))
