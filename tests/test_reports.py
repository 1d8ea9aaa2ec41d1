"""Reports: the surpass step, Table 1, the bootstrap statistics, and whole reports built from a
real tiny sweep trained by the harness inside this test (not a hand-written fixture)."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import trim_mean

from harness.core.errors import HarnessError
from harness.core.tasks import TASKS
from reports import stats
from reports.load import grid_step, load_sweep, resolve_sweep
from reports.table1 import format_steps, seed_mean_curve, smooth, surpass_step, table1, table1_markdown

REPO = Path(__file__).resolve().parents[1]
TINY = {"hidden": [16, 16], "num_critics": 2, "start_steps": 100, "batch_size": 32}
STEPS, EVAL_EVERY = 600, 200
# (algo, task, demos, variant, overrides) × seeds 10, 20: Figure 4 with two tasks, Figure 5
# (constraint) and Figure 6 (ratio) on Hopper, and REDQ, which uses no demos ("none").
GRID = [
    ("asilfd", "Hopper-v5", "expert", "default", {}),
    ("asilfd", "Walker2d-v5", "expert", "default", {}),
    ("asilfd", "Hopper-v5", "expert", "constraint=False", {"constraint": False}),
    ("asilfd", "Hopper-v5", "expert", "ratio=0.5", {"ratio": 0.5}),
    ("redq", "Hopper-v5", "none", "default", {}),
]
SEEDS = (10, 20)
PAGES = ["metadata", "figure 4", "table 1", "figure 5", "figure 6", "statistics", "sample efficiency"]


# ---------------------------------------------------------------------- figures
def test_sample_efficiency_of_runs_evaluated_at_one_step_shows_each_point_and_its_interval():
    """A smoke grid evaluates once, at its budget: a one-point line alone draws nothing."""
    from reports.figures import efficiency_figure

    curves = pd.DataFrame([{"statistic": s, "method": "asilfd", "label": "A-SILfD", "x": 2000, "estimate": 0.3,
                            "ci_low": 0.2, "ci_high": 0.5} for s in ("IQM", "Mean")])
    profiles = pd.DataFrame({"method": "asilfd", "label": "A-SILfD", "tau": [0.0, 1.0], "share": [1.0, 0.0],
                             "ci_low": [1.0, 0.0], "ci_high": [1.0, 0.0]})
    fig = efficiency_figure(curves, profiles, {"asilfd": "red"}, [])
    for ax in fig.axes[:2]:
        (line,) = ax.lines[:1]
        assert line.get_marker() == "o" and list(line.get_xdata()) == [2000]
        bars = [c for c in ax.collections if c.get_segments()]  # the error bar's vertical segment
        assert bars and np.allclose(bars[0].get_segments()[0][:, 1], [0.2, 0.5])


# ---------------------------------------------------------------------- the surpass step
STEPS_GRID = np.arange(2000, 500_001, 2000)
BASIC = 3500.0


def test_smooth_is_a_trailing_mean():
    np.testing.assert_allclose(smooth(np.array([1, 2, 3, 4, 5, 6.0]), 3), [1, 1.5, 2, 3, 4, 5])
    np.testing.assert_allclose(smooth(np.array([7.0, 1.0]), 1), [7, 1])


def test_surpass_crosses_and_stays():
    values = np.where(STEPS_GRID < 100_000, 0.0, 5000.0)
    assert surpass_step(STEPS_GRID, values, BASIC, window=1) == 100_000
    # trailing window of 5: the smoothed curve passes 3500 at the 4th evaluation above it
    assert surpass_step(STEPS_GRID, values, BASIC) == 106_000
    assert surpass_step(STEPS_GRID, np.full(len(STEPS_GRID), 4000.0), BASIC) == 2000  # above from the start


def test_surpass_crosses_then_dips():
    values = np.where(STEPS_GRID < 100_000, 0.0, 5000.0)
    values[(STEPS_GRID >= 300_000) & (STEPS_GRID < 340_000)] = 0.0  # a long dip: the crossing at 100k is void
    assert surpass_step(STEPS_GRID, values, BASIC, window=1) == 340_000
    assert surpass_step(STEPS_GRID, values, BASIC) == 346_000
    values[-1] = 0.0  # a last collapse that survives smoothing (window 1): never "stays above"
    assert surpass_step(STEPS_GRID, values, BASIC, window=1) is None


def test_surpass_never_crosses_or_only_touches():
    assert surpass_step(STEPS_GRID, np.linspace(0, 3400, len(STEPS_GRID)), BASIC) is None
    assert surpass_step(STEPS_GRID, np.full(len(STEPS_GRID), BASIC), BASIC) is None  # strictly above
    assert surpass_step([], [], BASIC) is None


def test_surpass_noisy_around_the_line():
    rng = np.random.default_rng(1)
    values = np.where(STEPS_GRID < 200_000, 1000.0, 4000.0) + rng.normal(0, 350, len(STEPS_GRID))
    raw = surpass_step(STEPS_GRID, values, BASIC, window=1)
    smoothed = surpass_step(STEPS_GRID, values, BASIC)
    assert raw is not None and raw > 450_000  # single noisy evaluations dip below until late
    assert 200_000 <= smoothed <= 220_000  # the smoothed curve stays above soon after the jump


def test_format_steps():
    assert [format_steps(s) for s in (180_000, 2500, 600, None, float("nan"))] == ["180k", "2.5k", "600", "No", "No"]


def test_seeds_are_aligned_to_the_evaluation_grid():
    assert grid_step(2234, 2000, 500_000, False) == 2000
    assert grid_step(499_100, 2000, 500_000, True) == 500_000  # the last evaluation of a finished run
    evals = pd.DataFrame({"seed": [1, 1, 1, 2, 2],
                          "x": [2000, 4000, 6000, 2000, 6000],  # seed 2 skipped 4000 (a long episode)
                          "return": [10.0, 20.0, 30.0, 30.0, 50.0]})
    curve = seed_mean_curve(evals)
    assert curve["x"].tolist() == [2000, 4000, 6000]
    np.testing.assert_allclose(curve["mean"], [20, 30, 40])  # seed 2 at 4000 interpolated: 40
    assert curve["n"].tolist() == [2, 2, 2]


# ---------------------------------------------------------------------- statistics
def test_iqm_and_mean_match_their_definitions():
    rng = np.random.default_rng(0)
    strata = [rng.normal(1, 0.3, 5), rng.normal(2, 0.3, 5), rng.normal(0.5, 0.3, 3)]
    iqm, lo, hi = stats.interval_estimate(strata, stats.iqm_of, reps=500)
    assert iqm == pytest.approx(trim_mean(np.concatenate(strata), 0.25))
    mean, *_ = stats.interval_estimate(strata, stats.mean_of, reps=500)
    assert mean == pytest.approx(np.mean([s.mean() for s in strata]))
    assert lo <= iqm <= hi


def test_bootstrap_ci_contains_the_estimate_and_narrows_with_more_runs():
    rng = np.random.default_rng(0)
    widths = []
    for runs in (5, 200):
        strata = [rng.normal(1.0, 0.3, runs), rng.normal(1.5, 0.3, runs)]
        for statistic in (stats.iqm_of, stats.mean_of):
            point, lo, hi = stats.interval_estimate(strata, statistic, reps=1000)
            assert lo <= point <= hi
        widths.append(hi - lo)
    assert widths[1] < widths[0] / 3


def test_bootstrap_is_stratified():
    # constant within each stratum: resampling runs inside strata cannot move the mean of means
    point, lo, hi = stats.interval_estimate([np.ones(3), np.full(2, 10.0)], stats.mean_of, reps=500)
    assert point == lo == hi == pytest.approx(5.5)


def test_probability_of_improvement():
    rng = np.random.default_rng(0)
    x = [rng.normal(2, 0.1, 3), rng.normal(2, 0.1, 3)]
    y = [rng.normal(1, 0.1, 3), rng.normal(1, 0.1, 3)]
    assert stats.probability_of_improvement(x, y, reps=200) == (1.0, 1.0, 1.0)
    assert stats.probability_of_improvement(y, x, reps=200)[0] == 0.0
    p, lo, hi = stats.probability_of_improvement(x, x, reps=200)
    assert p == 0.5 and 0.0 <= lo <= p <= hi <= 1.0
    assert stats.probability_of_improvement([np.ones(2)], [np.ones(3)], reps=50)[0] == 0.5  # ties count half


# ---------------------------------------------------------------------- a real tiny sweep
def write_sweep(root: Path, name: str, demos_dir: Path) -> Path:
    """Train every trial of GRID with the harness's trainer into the docs/results.md layout and
    write trial.json and sweep.json as the sweep runner does."""
    from harness.trial.config import RunConfig
    from harness.trial.trainer import Trainer

    sweep_dir = root / name
    entries = []
    for algo, task, demos, variant, overrides in GRID:
        for seed in SEEDS:
            trial_id = "_".join([algo, task, demos] + ([variant] if variant != "default" else []) + [f"s{seed}"])
            run = RunConfig(algo=algo, task=task, demos=demos, demos_dir=str(demos_dir), seed=seed, steps=STEPS,
                            eval_every=EVAL_EVERY, eval_episodes=1, threads=1)
            run_dir = sweep_dir / "trials" / trial_id
            Trainer.create(run, {**TINY, **overrides}, run_dir, progress=False).train()
            meta = {"sweep": name, "trial_id": trial_id, "algo": algo, "task": task, "demos": demos, "seed": seed,
                    "variant": variant, "overrides": {**TINY, **overrides}, "budget": "smoke", "steps": STEPS}
            (run_dir / "trial.json").write_text(json.dumps(meta))
            entries.append({**meta, "status": "finished", "error": None})
    sweep = {"name": name, "budget": "smoke", "reduced": True, "steps": STEPS, "created": "2026-01-01T00:00:00",
             "git_commit": "0123abc", "packages": {"python": sys.version.split()[0]},
             "hardware": {"driver_cpus": 2}, "wall_time": 12.5, "status": "finished", "trials": entries}
    (sweep_dir / "sweep.json").write_text(json.dumps(sweep))
    return sweep_dir


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory, demos_dir) -> Path:
    return write_sweep(tmp_path_factory.mktemp("results"), "tiny", demos_dir)


def pdf_pages(path: Path) -> int:
    return len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", path.read_bytes()))


def build(sweep: str, storage: Path, out: Path) -> subprocess.CompletedProcess:
    """``harness report`` in a fresh interpreter that reports whether torch or gymnasium got imported."""
    code = ("import sys; from harness.cli import main; rc = main(sys.argv[1:]); "
            "print('TORCH', 'torch' in sys.modules, 'GYM', 'gymnasium' in sys.modules); sys.exit(rc)")
    return subprocess.run([sys.executable, "-c", code, "report", sweep, "--storage", str(storage),
                           "--out", str(out), "--reps", "200"], capture_output=True, text=True, cwd=REPO)


def recompute_table1(sweep_dir: Path, basic: dict[str, float]) -> dict[tuple[str, str], tuple[float, int | None]]:
    """Table 1 from the metrics CSVs, written out independently of reports/: per (method, task),
    the seed mean at each evaluation grid step, its final value / basic reward, and the surpass
    step of its trailing 5-evaluation mean."""
    curves: dict[tuple[str, str], dict[int, list[float]]] = {}
    for trial in sorted((sweep_dir / "trials").iterdir()):
        meta = json.loads((trial / "trial.json").read_text())
        with open(trial / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        key = (meta["algo"] + ("" if meta["variant"] == "default" else f" [{meta['variant']}]"), meta["task"])
        for i, row in enumerate(rows):
            step = int(row["step"])
            x = STEPS if i == len(rows) - 1 else EVAL_EVERY * (step // EVAL_EVERY)
            curves.setdefault(key, {}).setdefault(x, []).append(float(row["eval/return_mean"]))
    out = {}
    for (method, task), by_x in curves.items():
        xs = sorted(x for x, v in by_x.items() if len(v) == len(SEEDS))
        means = [sum(by_x[x]) / len(SEEDS) for x in xs]
        smoothed = [sum(means[max(0, i - 4):i + 1]) / len(means[max(0, i - 4):i + 1]) for i in range(len(means))]
        surpass = None
        for i in range(len(xs)):
            if all(v > basic[task] for v in smoothed[i:]):
                surpass = xs[i]
                break
        out[(method, task)] = (means[-1] / basic[task], surpass)
    return out


def recompute_per_seed(sweep_dir: Path, basic: dict[str, float]) -> dict[tuple[str, str], tuple[str, str]]:
    """Table 1's two numbers on each seed's own curve, independently of reports/: per (method, task),
    "a / b / c" of the final return ÷ basic reward and of the surpass step, seeds in order."""
    per_seed: dict[tuple[str, str], dict[int, tuple[str, str]]] = {}
    for trial in sorted((sweep_dir / "trials").iterdir()):
        meta = json.loads((trial / "trial.json").read_text())
        with open(trial / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        xs = [STEPS if i == len(rows) - 1 else EVAL_EVERY * (int(r["step"]) // EVAL_EVERY) for i, r in enumerate(rows)]
        values = [float(r["eval/return_mean"]) for r in rows]
        smoothed = [sum(values[max(0, i - 4):i + 1]) / len(values[max(0, i - 4):i + 1]) for i in range(len(values))]
        task = meta["task"]
        first = next((i for i in range(len(values)) if all(v > basic[task] for v in smoothed[i:])), None)
        key = (meta["algo"] + ("" if meta["variant"] == "default" else f" [{meta['variant']}]"), task)
        per_seed.setdefault(key, {})[int(meta["seed"])] = (f"{values[-1] / basic[task]:.2f}",
                                                            format_steps(None if first is None else xs[first]))
    return {key: tuple(" / ".join(by_seed[s][k] for s in sorted(by_seed)) for k in (0, 1))
            for key, by_seed in per_seed.items()}


def test_report_of_a_real_tiny_sweep(sweep_dir, tmp_path):
    out = tmp_path / "out" / "report.pdf"
    result = build("tiny", sweep_dir.parent, out)
    assert result.returncode == 0, result.stderr
    # reports/ and `harness report` need neither torch nor the simulator: results files alone.
    assert "TORCH False GYM False" in result.stdout
    assert f"{len(PAGES)} pages: {', '.join(PAGES)}" in result.stdout
    assert out.exists() and pdf_pages(out) == len(PAGES)
    folder = out.with_suffix("")
    for name in ("figure4_learning_curves", "figure5_constraint", "figure6_ratio", "statistics", "sample_efficiency"):
        for ext in ("png", "svg"):
            assert (folder / f"{name}.{ext}").stat().st_size > 1000, name
    for name in ("table1", "statistics_aggregate", "statistics_improvement", "statistics_scores",
                 "statistics_curves", "statistics_profiles", "trials",
                 "metadata"):
        assert (folder / f"{name}.csv").exists() and (folder / f"{name}.md").exists(), name
    assert "REDUCED BUDGET" in (folder / "metadata.md").read_text()

    # Table 1's numbers, recomputed from the metrics CSVs
    table = pd.read_csv(folder / "table1.csv")
    basic = {t: s.basic_reward for t, s in TASKS.items()}
    expected = recompute_table1(sweep_dir, basic)
    assert len(table) == len(expected)  # REDQ (demos "none") sits in the expert block
    assert set(table["demos"]) == {"expert"}
    for row in table.itertuples():
        performance, surpass = expected[(row.method, row.task)]
        assert row.performance == pytest.approx(performance, rel=1e-9), row.method
        assert pd.isna(row.surpass_step) and surpass is None
        assert row.complete and row.seeds_finished == len(SEEDS)
    paper = table[(table["method"] == "asilfd") & (table["task"] == "Hopper-v5")].iloc[0]
    assert (paper["paper_performance"], paper["paper_surpass_step"]) == (1.05, 180_000)
    md = (folder / "table1.md").read_text()
    assert "trailing mean over the last 5 evaluations" in md and "1.05/180k" in md

    # the surpass step on real curves: a threshold they cross (the median of each seed mean)
    results = load_sweep(sweep_dir)
    evals = results.by_demo_set(results.evals)
    lowered = {task: float(evals[evals["task"] == task].groupby(["method", "x"])["return"].mean().median())
               for task in set(evals["task"])}
    ours = table1(results, basic_rewards=lowered)
    expected = recompute_table1(sweep_dir, {**basic, **lowered})
    assert ours["surpass_step"].notna().any()
    for row in ours.itertuples():
        performance, surpass = expected[(row.method, row.task)]
        assert row.performance == pytest.approx(performance, rel=1e-9)
        assert (None if pd.isna(row.surpass_step) else int(row.surpass_step)) == surpass, row.method
    per_seed = recompute_per_seed(sweep_dir, {**basic, **lowered})
    assert any(step != "No" for row in ours.itertuples() for step in row.surpass_per_seed.split(" / "))
    for row in ours.itertuples():  # the spread behind the seed mean: each seed's own curve, same rules
        assert (row.performance_per_seed, row.surpass_per_seed) == per_seed[(row.method, row.task)], row.method
        assert f"| {row.label} | {row.task} | {row.seeds} | {row.performance_per_seed} |" in table1_markdown(ours)

    # the statistics: one row per method and score, A-SILfD compared with everything else
    aggregate = pd.read_csv(folder / "statistics_aggregate.csv")
    assert set(aggregate["method"]) == {m for m, _ in expected} and (aggregate["ci_low"] <= aggregate["ci_high"]).all()
    improvement = pd.read_csv(folder / "statistics_improvement.csv")
    assert set(improvement["other"]) == {"REDQ", "A-SILfD [constraint=False]", "A-SILfD [ratio=0.5]"}
    assert improvement["probability"].between(0, 1).all()
    # the curves end where the final-score statistics are (every finished run ends at the budget)
    curves = pd.read_csv(folder / "statistics_curves.csv")
    ends = curves.loc[curves.groupby(["method", "statistic"])["x"].idxmax()].set_index(["method", "statistic"])
    finals = aggregate[aggregate["score"] == "final"].set_index(["method", "statistic"])
    assert len(ends) == 2 * len({m for m, _ in expected})
    for key, row in ends.iterrows():
        assert row["estimate"] == pytest.approx(finals.loc[key, "estimate"], rel=1e-9), key
    assert (curves["ci_low"] <= curves["estimate"] + 1e-12).all()
    assert (curves["estimate"] <= curves["ci_high"] + 1e-12).all()
    profiles = pd.read_csv(folder / "statistics_profiles.csv")
    assert set(profiles["method"]) == set(aggregate["method"]) and profiles["share"].between(0, 1).all()


def test_trials_carry_what_each_run_logged_besides_its_evaluations():
    # the committed fidelity sweep: REDQ-BC and REDQ-LfD pre-train, A-SILfD and REDQ do not
    results = load_sweep(REPO / "evidence" / "fidelity")
    pretrained = {}
    for row in results.trials[results.trials["status"] == "finished"].itertuples():
        with open(REPO / "evidence" / "fidelity" / "trials" / row.trial_id / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert row.largest_q_mean == pytest.approx(max(float(r["losses/q_mean"]) for r in rows)), row.trial_id
        logged = rows[0].get("pretrain/eval_return")
        pretrained[row.algo] = pretrained.get(row.algo, set()) | {logged is not None}
        if logged is None:
            assert pd.isna(row.pretrained_return), row.trial_id
        else:
            assert all(r["pretrain/eval_return"] == logged for r in rows)  # every row repeats it
            assert row.pretrained_return == pytest.approx(float(logged)), row.trial_id
    assert pretrained == {"asilfd": {False}, "redq": {False}, "redq_bc": {True}, "redq_lfd": {True}}


def test_partial_sweep_renders_what_exists_and_marks_the_rest(sweep_dir, tmp_path):
    from reports.pdf import build_report

    partial = tmp_path / "partial"
    shutil.copytree(sweep_dir, partial)
    sweep = json.loads((partial / "sweep.json").read_text())
    # a failed trial with one evaluation, a running one, one whose directory is gone, one never started
    failed = partial / "trials" / "asilfd_Hopper-v5_expert_s20"
    lines = (failed / "metrics.csv").read_text().splitlines()
    (failed / "metrics.csv").write_text("\n".join(lines[:2]) + "\n")
    (failed / "status.json").write_text(json.dumps({"status": "running", "step": 250}))
    running = partial / "trials" / "asilfd_Walker2d-v5_expert_s10"
    (running / "status.json").write_text(json.dumps({"status": "running", "step": 400}))
    shutil.rmtree(partial / "trials" / "redq_Hopper-v5_none_s20")
    for entry in sweep["trials"]:
        if entry["trial_id"] == failed.name:
            entry.update(status="failed", error="RuntimeError: boom")
    sweep["trials"].append({**sweep["trials"][0], "trial_id": "asilfd_Ant-v5_expert_s10", "task": "Ant-v5",
                            "status": None})
    (partial / "sweep.json").write_text(json.dumps(sweep))

    results = load_sweep(partial)
    status = results.trials.set_index("trial_id")["status"]
    assert status[failed.name] == "failed" and status[running.name] == "unfinished"
    assert status["redq_Hopper-v5_none_s20"] == "missing" and status["asilfd_Ant-v5_expert_s10"] == "missing"
    report = build_report(results, tmp_path / "report.pdf", reps=100)
    assert report.pages == PAGES and pdf_pages(report.pdf) == len(PAGES)
    table = report.table1.set_index(["method", "task"])
    assert not table.loc[("asilfd", "Hopper-v5"), "complete"]
    assert table.loc[("asilfd", "Hopper-v5"), "seeds_finished"] == 1
    assert table.loc[("asilfd", "Ant-v5"), "ours"] == "missing"
    assert table.loc[("asilfd [ratio=0.5]", "Hopper-v5"), "complete"]
    assert "† incomplete cell" in (report.folder / "table1.md").read_text()
    metadata = (report.folder / "metadata.md").read_text()
    assert "1 failed" in metadata and "2 missing" in metadata
    page = report.folder / "trials.csv"
    assert "RuntimeError: boom" in page.read_text()
    # the statistics use finished trials only
    assert failed.name not in pd.read_csv(report.folder / "statistics_scores.csv")["trial_id"].tolist()


def test_empty_and_unknown_sweeps_get_one_line_errors(sweep_dir, tmp_path, capsys):
    from harness.cli import main

    storage = tmp_path / "results"
    (storage / "empty" / "trials").mkdir(parents=True)
    (storage / "empty" / "sweep.json").write_text(json.dumps({"name": "empty", "trials": []}))
    with pytest.raises(HarnessError, match="is empty"):
        load_sweep(resolve_sweep("empty", storage))
    (storage / "pending" / "trials" / "a").mkdir(parents=True)
    (storage / "pending" / "sweep.json").write_text(json.dumps({"name": "pending", "trials": [
        {"trial_id": "a", "algo": "asilfd", "task": "Hopper-v5"}, {"trial_id": "b", "task": "Hopper-v5"}]}))
    with pytest.raises(HarnessError, match="no evaluations yet") as error:
        load_sweep(resolve_sweep("pending", storage))
    assert "1 not started" in str(error.value) and "1 missing" in str(error.value)
    with pytest.raises(HarnessError, match="unknown sweep 'pendin'.*Did you mean 'pending'"):
        resolve_sweep("pendin", storage)
    with pytest.raises(HarnessError, match="no sweeps under"):
        resolve_sweep("tiny", tmp_path / "nowhere")
    assert resolve_sweep(str(sweep_dir), tmp_path / "nowhere") == sweep_dir  # a path works from anywhere

    assert main(["report", "pendin", "--storage", str(storage)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("harness: error: unknown sweep") and "\n" not in err
