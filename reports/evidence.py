"""The committed evidence (``evidence/``) → ``RESULTS.md`` and its figures.

    python -m reports.evidence [evidence] [--out RESULTS.md]

Reads run directories (any folder under ``evidence/`` holding ``config.yaml`` and
``metrics.csv``, as ``harness run`` and every sweep trial write them) and the reference curves
of the paper authors' own code (``evidence/reference/``), and writes:

- **ours against the authors' code** (Hopper-v5, expert demos, our default A-SILfD in float32):
  each run's mean evaluation return over fixed step windows, the two groups' means with Welch's
  95% t-interval of their difference, a two-sided Mann-Whitney U test, and P(ours > theirs); again
  without the authors' hand-noted runs (``fully_logged``);
- **bf16 against fp32** (our A-SILfD, one block per task): the same window statistics per
  precision, and the mean normalised return over the last window with its t-interval and every
  run's value;
- **every method on Hopper-v5** (``evidence/baselines/``, beside our float32 A-SILfD of
  ``evidence/check/``, seeds 10, 20, 30): each method's window means and IQM / mean of the
  normalised return over the last window; a method is a run directory's name before its task
  (``dac_abs_terminal_Hopper-v5_expert_s10`` → ``dac_abs_terminal``), so a variant run with
  ``--set`` gets its own row;
- **the fidelity sweep** (``evidence/fidelity/``, a sweep directory as ``harness sweep fidelity``
  writes it, one committed trial at a time), per task: each method's normalised return at 50k
  and 100k (mean with its 95% t-interval and every seed's value), the steps after which its
  seed-mean curve, and each seed's own, stays above 1000 / 2000 / 3000 (Table 1's smoothing and rule), the IQM / mean
  curves every 10k, and for each of the paper's orderings (A-SILfD > REDQ-LfD > REDQ-BC > REDQ)
  P(A > B) on the runs' average normalised return with its interval and a verdict; the
  paper-text variant (``evidence/fidelity_paper_text/``) against the default on the steps both ran;
  fidelity trials rerun in another precision (``evidence/fidelity_precision/``, run directories)
  under their trials: pre-trained return, largest mean Q, final and average normalised return;
- the learning curves behind all of them (mean and 95% t-interval across runs at each grid step).

With three runs a percentile bootstrap's "95%" interval is about [lowest run, highest run] and
covers far less than 95%, so the tables give Student-t intervals and every run's value (t assumes
roughly normal scores; with so few runs nothing assumption-free can do better). Verdicts on the
paper's orderings name the smallest p their rank test can reach and how many orderings were tested.

Every number comes from the files; nothing is typed in. Grid steps: each evaluation sits at the
grid step that scheduled it (``reports.load.grid_step``); the authors' code evaluated on its own
cadence, so its points are binned the same way onto the 2000-step grid.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.stats import mannwhitneyu

from harness.core.errors import HarnessError
from harness.core.rundir import CONFIG_FILE, METRICS_FILE, read_status, recorded_run_keys
from harness.core.tasks import TASKS
from reports import stats
from reports.load import FINISHED, PRETRAINED, Q_MEAN, RETURN, SweepResults, load_sweep, ordered, provenance_counts
from reports.pdf import CURVES_FIGURE, REPORT_PDF, TRIALS_TABLE
from reports.runs import load_runs as load_run_dirs
from reports.stats import probability_of_improvement, smallest_p, t_interval, welch_interval
from reports.table1 import PAPER_TABLE1, format_steps, seed_mean_curve, surpass_step

WINDOWS = ((10_000, 20_000), (20_000, 31_100))
"""step windows (inclusive) over which each run's evaluation returns are averaged; the second
ends at 31.1k so that it holds the authors' last evaluations (30.1k and 31.0k), as the
reference README's figures do; ours end at 30k"""
GRID = 2000
REFERENCE = "reference"
"""runs of the authors' code made by the project's maintainers (provenance in its README)"""
AUTHORS_RUNS = "authors_runs"
PRECISION_RERUNS = "fidelity_precision"
DEFAULT_GAMMA = 0.99
"""the discount of every method here, for a trial whose config does not record one"""
OPTIONAL_COLUMNS = {"pretrained": PRETRAINED, "insertions": "buffer/insertions", "size_e": "buffer/size_e"}
"""metrics a run may log (nan where it does not): A-SILfD's B_e admissions so far and its size"""


# ---------------------------------------------------------------------- loading
def read_run(run_dir: Path) -> pd.DataFrame:
    """One run directory → one row per evaluation, with the run's identity in every row."""
    config = yaml.safe_load((run_dir / CONFIG_FILE).read_text())
    run, params = config["run"], config["params"]
    metrics = pd.read_csv(run_dir / METRICS_FILE)
    hidden = "×".join(map(str, params.get("hidden", [])))
    return pd.DataFrame({
        "run": run_dir.name, "source": "ours", "algo": run["algo"], "task": run["task"],
        "method": run_dir.name.split(f"_{run['task']}_")[0],
        "demos": run["demos"], "seed": int(run["seed"]), "precision": recorded_run_keys(run)["precision"],
        "hidden": hidden, "budget": int(run["steps"]), "compiled": bool(run.get("compile", False)),
        "step": metrics["step"].astype(int), "return": metrics[RETURN].astype(float),
        **{name: metrics[column].astype(float) if column in metrics else np.nan
           for name, column in OPTIONAL_COLUMNS.items()},
    })


def load_runs(root: Path) -> pd.DataFrame:
    """Every run directory under ``root`` whose ``status.json`` says finished (a committed copy
    keeps it beside ``config.yaml`` and ``metrics.csv``)."""
    frames = []
    for config in sorted(root.rglob(CONFIG_FILE)):
        run_dir = config.parent
        if (run_dir / METRICS_FILE).is_file() and read_status(run_dir)["status"] == "finished":
            frames.append(read_run(run_dir))
    columns = ["run", "source", "algo", "task", "method", "demos", "seed", "precision", "hidden", "budget",
               "compiled", "step", "return", *OPTIONAL_COLUMNS]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)


def load_reference(root: Path) -> pd.DataFrame:
    """The authors' code: the maintainers' runs (``REFERENCE/*.csv``) and every finished run of
    their code in ``AUTHORS_RUNS/*.csv`` (written by ``evidence/authors_runs/run.py``)."""
    files = [*sorted((root / REFERENCE).glob("*.csv")), *sorted((root / AUTHORS_RUNS).glob("*.csv"))]
    frames = [pd.read_csv(f).assign(origin=str(f.relative_to(root))) for f in files]
    names = [set(frame["run"]) for frame in frames]
    if sum(map(len, names)) != len(set().union(*names)):
        raise ValueError(f"two of {[str(f) for f in files]} name the same run")
    ref = pd.concat(frames, ignore_index=True)
    return pd.DataFrame({"run": ref["run"], "source": "authors", "algo": "asilfd", "task": "Hopper-v5",
                         "demos": "expert", "seed": ref["seed"], "precision": "fp32", "hidden": "256×256",
                         "budget": ref.groupby("run")["step"].transform("max"),
                         "step": ref["step"].astype(int), "return": ref["eval_return"].astype(float),
                         "origin": ref["origin"]})


# ---------------------------------------------------------------------- statistics
def window_means(frame: pd.DataFrame, lo: int, hi: int) -> pd.Series:
    """Each run's mean evaluation return over steps ``lo``–``hi`` (runs with no point there
    are left out)."""
    inside = frame[frame["step"].between(lo, hi)]
    return inside.groupby("run")["return"].mean()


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


# ---------------------------------------------------------------------- Markdown
def fmt(v: float, digits: int = 0) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def window(lo: int, hi: int) -> str:
    return f"{lo / 1000:g}k–{hi / 1000:g}k"


def missing(groups: Sequence[tuple[str, pd.DataFrame]]) -> list[str]:
    """A line for each group with no finished run (so a partial RESULTS.md says what it lacks)."""
    return [f"Not run yet: no finished run of *{name}*." for name, frame in groups if frame.empty]


def window_comparisons(a: pd.DataFrame, b: pd.DataFrame) -> list[tuple[int, int, pd.Series, pd.Series, dict | None]]:
    """For each window: its bounds, each group's per-run means, and ``compare`` of them (None where
    a group has fewer than two runs there)."""
    out = []
    for lo, hi in WINDOWS:
        ma, mb = window_means(a, lo, hi), window_means(b, lo, hi)
        out.append((lo, hi, ma, mb, compare(ma.to_numpy(), mb.to_numpy()) if min(len(ma), len(mb)) >= 2 else None))
    return out


def comparison_table(groups: Sequence[tuple[str, pd.DataFrame]]) -> list[str]:
    """Two groups of runs: per-run window means, then the statistics for each window."""
    if missing(groups):
        return missing(groups)
    (name_a, a), (name_b, b) = groups
    comparisons = window_comparisons(a, b)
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


def precision_block(runs: pd.DataFrame, task: str, level: str = "###") -> list[str]:
    mine = runs[(runs["task"] == task) & (runs["algo"] == "asilfd") & (runs["hidden"] == "256×256")
                & (runs["seed"].isin((10, 20, 30)))]
    fp32, bf16 = mine[mine["precision"] == "fp32"], mine[mine["precision"] == "bf16"]
    if fp32.empty and bf16.empty:
        return [f"{level} {task}", "", "Not run yet.", ""]
    if fp32.empty or bf16.empty:
        return [f"{level} {task}", "", *missing([("fp32", fp32), ("bf16", bf16)]), "",
                *curve_table([("bf16", bf16), ("fp32", fp32)]), ""]
    basic = TASKS[task].basic_reward
    lo, hi = WINDOWS[-1]
    lines = [f"{level} {task}", "", *comparison_table([("bf16", bf16), ("fp32", fp32)]), "",
             f"Normalised return (÷ basic reward {basic:g}) averaged over {window(lo, hi)}: the runs' mean "
             f"with its 95% t-interval, then each run's ({SMALL_SAMPLE_NOTE}):", "",
             "| precision | runs | mean [95% t] (per run) |", "|---|---|---|"]
    for name, frame in (("fp32", fp32), ("bf16", bf16)):
        (scores,) = normalised_scores(frame, task)
        lines.append(f"| {name} | {len(scores)} | {mean_cell(scores)} |")
    return [*lines, "", *curve_table([("bf16", bf16), ("fp32", fp32)]), ""]


def first_admissions(runs: pd.DataFrame) -> pd.Series:
    """Per seed, the first evaluation step at which B_e had admitted an episode (seeds with none left out)."""
    return runs[runs["insertions"] > 0].groupby("seed")["step"].min()


def admissions_text(runs: pd.DataFrame) -> str:
    first = first_admissions(runs)
    if first.empty:
        return "None of our runs above admitted an episode into B_e."
    return (f"In {len(first)} of our {runs['seed'].nunique()} runs above B_e first admits an episode before the end "
            f"(seeds {', '.join(map(str, first.index))}: at the evaluations of steps "
            f"{', '.join(f'{s:,}' for s in first)}), so the bug changes their data from there on.")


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


def paired_block(default: pd.DataFrame, switched: pd.DataFrame, name: str, extra: Sequence[Extra] = (),
                 baseline: str = "default") -> list[str]:
    """One switch against our default, seed by seed, on the last window. A seed's two runs are
    identical until the switch first acts, so the pair differs only in what comes after it."""
    if switched.empty:
        return ["No finished run of it yet.", ""]
    lo, hi = WINDOWS[-1]
    lines = ["| seed | " + "".join(f"{header} | " for header, _ in extra) + "first evaluation that differs | "
             f"{window(lo, hi)} {baseline} | {name} | {name} − {baseline} |", "|---|" + "---|" * (len(extra) + 4)]
    diffs = []
    for seed, other in switched.groupby("seed"):
        mine = default[default["seed"] == seed]
        if max(mine["run"].nunique(), other["run"].nunique()) > 1:
            raise ValueError(f"seed {seed}: more than one run of a kind ({sorted({*mine['run'], *other['run']})})")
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


def trajectory_bug_block(default: pd.DataFrame, bug: pd.DataFrame) -> list[str]:
    """The authors' trajectory-buffer bug, which acts from B_e's first admission on."""
    admitted = first_admissions(default)

    def first(mine: pd.DataFrame, _: pd.DataFrame) -> str:
        seed = mine["seed"].iloc[0]
        return f"{admitted[seed]:,}" if seed in admitted else "none"

    def sizes(mine: pd.DataFrame, other: pd.DataFrame) -> str:
        return f"{fmt(mine['size_e'].iloc[-1])} / {fmt(other['size_e'].iloc[-1])}"

    return paired_block(default, bug, "bug", [("first admission into B_e (evaluation step)", first),
                                               ("B_e at the end, default / bug", sizes)])


def normalised_scores(frame: pd.DataFrame, task: str) -> list[np.ndarray]:
    """Each run's mean return over the last window ÷ the task's basic reward (one stratum)."""
    lo, hi = WINDOWS[-1]
    return [window_means(frame, lo, hi).to_numpy() / TASKS[task].basic_reward]


def figure4_runs(methods: pd.DataFrame, asilfd: pd.DataFrame, task: str = "Hopper-v5") -> pd.DataFrame:
    """Every method's runs on ``task`` (expert demos, 30k, float32) beside A-SILfD's; empty without them."""
    methods = methods[(methods["task"] == task) & (methods["demos"] == "expert") & (methods["precision"] == "fp32")
                      & ~methods["compiled"].astype(bool) & (methods["budget"] == 30_000)]
    return pd.concat([asilfd.assign(method="asilfd"), methods], ignore_index=True) if len(methods) else methods


def methods_block(frame: pd.DataFrame, task: str = "Hopper-v5") -> list[str]:
    """``figure4_runs``, A-SILfD first."""
    if frame.empty:
        return ["Not run yet: no finished run in `evidence/baselines/`.", ""]
    lo, hi = WINDOWS[-1]
    lines = [f"Normalised return = mean evaluation return over {window(lo, hi)} ÷ the basic reward "
             f"{TASKS[task].basic_reward:g}: the runs' mean with its 95% t-interval, then each run's "
             f"({SMALL_SAMPLE_NOTE}).", "",
             "After pre-training: the return of the policy an offline phase produced, before its first online step "
             "(logged by runs since `pretrain/eval_return` exists; – where a run predates it or has no offline phase).",
             "", f"| method | seeds | after pre-training per run | {window(*WINDOWS[0])} per run | "
             f"{window(lo, hi)} per run | normalised: mean [95% t] (per run) |", "|---|---|---|---|---|---|"]
    order = ["asilfd", *sorted(set(frame["method"]) - {"asilfd"})]
    for name in order:
        runs = frame[frame["method"] == name]
        seeds = ", ".join(map(str, sorted(runs["seed"].unique())))
        early, late = window_means(runs, *WINDOWS[0]), window_means(runs, lo, hi)
        (scores,) = normalised_scores(runs, task)
        pretrained = runs.groupby("run")["pretrained"].first()
        lines.append(f"| {name} | {seeds} | {' / '.join(fmt(v) for v in pretrained)} | "
                     f"{' / '.join(fmt(v) for v in early)} | {' / '.join(fmt(v) for v in late)} | "
                     f"{mean_cell(scores)} |")
    return [*lines, "", *curve_table([(name, frame[frame["method"] == name]) for name in order]), ""]


FIDELITY_TASKS = ("Hopper-v5", "Walker2d-v5")
PAPER_ORDERING = ("asilfd", "redq_lfd", "redq_bc", "redq")
"""the paper's claimed ranking (Figure 4, Table 1), best first"""
THRESHOLDS = (1000, 2000, 3000)
CHECKPOINTS = (50_000, 100_000)
CURVE_EVERY = 10_000


def for_task(results: SweepResults, task: str) -> SweepResults:
    return replace(results, trials=results.trials[results.trials["task"] == task],
                   evals=results.evals[results.evals["task"] == task])


def mean_cell(values: np.ndarray) -> str:
    """The runs' mean with its 95% t-interval, then each run's value; one run has no interval."""
    if len(values) == 0:
        return "–"
    per_run = " / ".join(f"{float(v):.3f}" for v in values)
    if len(values) == 1:
        return f"{per_run} (1 run)"
    mean, lo, hi = t_interval(values)
    return f"{mean:.3f} [{lo:.3f}, {hi:.3f}] ({per_run})"


SMALL_SAMPLE_NOTE = ("with three runs a percentile bootstrap's interval is about [lowest run, highest run] and covers "
                     "far less than 95%, and the IQM of three runs is their mean")
"""why the tables give a t-interval and every run's value rather than bootstrap intervals and an IQM"""

ORDERING_P = 0.05
"""one-sided rank-test level an ordering must also pass: with 3 runs a side only complete
separation does (exact p = 1/20), so a bootstrap interval of a few runs, which collapses to
[1, 1] once the runs separate, cannot call an ordering on its own"""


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
    def verdict(self) -> str:
        if not self.ran:
            return "not run yet"
        _, lo, hi = self.probability
        return verdict(lo, hi, self.p_greater, self.rank_test("less"))


PAPER_PAIRS = [*zip(PAPER_ORDERING[:-1], PAPER_ORDERING[1:]), (PAPER_ORDERING[0], PAPER_ORDERING[-1])]
"""each step of the paper's chain, and its two ends: the method against learning without demonstrations"""


def paper_orderings(scores: pd.DataFrame) -> list[Ordering]:
    return [Ordering(a, b, *(scores.loc[scores["method"] == m, "average"].to_numpy() for m in (a, b)))
            for a, b in PAPER_PAIRS]


def discounted_value(per_episode: float, gamma: float, horizon: int = 1000) -> float:
    """The value of earning ``per_episode`` evenly over ``horizon`` steps, discounted without end: the
    scale a critic's Q should keep to (far above it, the critics overestimate)."""
    return per_episode / horizon / (1 - gamma)


def precision_note(results: SweepResults) -> list[str]:
    """The precision the finished trials' updates ran in, naming the trials that differ from most."""
    done = results.trials[results.trials["status"] == FINISHED]
    by_precision = done.groupby("precision")["trial_id"].apply(sorted)
    if by_precision.empty:
        return []
    if len(by_precision) == 1:
        return [f"Every finished trial's updates ran in {by_precision.index[0]}.", ""]
    common = max(by_precision.index, key=lambda p: len(by_precision[p]))
    others = "; ".join(f"{p} in {', '.join(f'`{t}`' for t in ids)}" for p, ids in by_precision.items() if p != common)
    return [f"Updates in {common} in {len(by_precision[common])} of the {len(done)} finished trials, {others} "
            "(why: `evidence/README.md`).", ""]


def provenance_note(results: SweepResults) -> list[str]:
    """The code version and CPU each finished trial trained on (its provenance.json), where recorded."""
    done = results.trials[results.trials["status"] == FINISHED]
    groups, missing = provenance_counts(done)
    parts = [f"{n} at `{commit}` on {cpu}" for (commit, cpu), n in groups.items()]
    if missing:
        parts.append(f"{'all ' if not parts else ''}{missing} trained before runs recorded their code version and "
                     "CPU (`provenance.json`; the folder's git history tells when each was committed)")
    if done.empty:
        return []
    return [f"Code version and CPU of the {len(done)} finished trials: " + "; ".join(parts) + ".", ""]


def precision_rerun_block(fidelity: SweepResults, folder: Path) -> list[str]:
    """Fidelity trials rerun from their own ``config.yaml`` in another precision (same seed), each
    beside its trial: what the precision did to the critics and to the return."""
    run_dirs = sorted(c.parent for c in folder.rglob(CONFIG_FILE)) if folder.is_dir() else []
    try:
        reruns = load_run_dirs(run_dirs) if run_dirs else None
    except HarnessError:
        return []  # committed but no evaluation yet
    if reruns is None or not (reruns.trials["status"] == FINISHED).any():
        return []
    clash = sorted(set(reruns.trials["trial_id"]) & set(fidelity.trials["trial_id"]))
    if clash:
        raise ValueError(f"{folder}: rerun {clash[0]!r} has its trial's name; name it by its precision")
    scores = pd.concat([stats.run_scores(fidelity), stats.run_scores(reruns)]).set_index("trial_id")
    trials = pd.concat([fidelity.trials, reruns.trials]).set_index("trial_id")
    lines = ["### Fidelity trials rerun in another precision", "",
             f"The trial's own `config.yaml` with another `--precision`, same seed (`{folder.as_posix()}/`), "
             "under its trial; normalised return as above, \"average\" over all its evaluations (the AUC).", "",
             "| run | precision | after pre-training | largest mean Q | normalised return at the end | average |",
             "|---|---|---|---|---|---|"]
    for rerun in reruns.trials[reruns.trials["status"] == FINISHED].itertuples():
        same = fidelity.trials[(fidelity.trials["algo"] == rerun.algo) & (fidelity.trials["task"] == rerun.task)
                               & (fidelity.trials["seed"] == rerun.seed)
                               & (fidelity.trials["variant"] == rerun.variant)]
        for trial_id in [*same["trial_id"], rerun.trial_id]:
            row, score = trials.loc[trial_id], scores.loc[trial_id]
            lines.append(f"| `{trial_id}` | {row['precision']} | {fmt(row['pretrained_return'])} | "
                         f"{fmt(row['largest_q_mean'])} | {score['final']:.3f} | {score['average']:.3f} |")
    return [*lines, ""]


def committed_report_block(results: SweepResults) -> list[str]:
    """The sweep's report as committed beside its trials (``harness report``'s default place), and
    whether it was drawn from exactly the trials finished there, so a stale figure says so."""
    folder = (results.path / REPORT_PDF).with_suffix("")  # where ``harness report SWEEP_DIR`` puts them
    redraw = f"`harness report {results.path.as_posix()}`"
    drawn_from = folder / f"{TRIALS_TABLE}.csv"
    if not drawn_from.exists():
        return [f"{redraw} draws its figures (none committed yet).", ""]
    listed = pd.read_csv(drawn_from)
    drawn = set(listed.loc[listed["status"] == FINISHED, "trial_id"])
    finished = set(results.trials.loc[results.trials["status"] == FINISHED, "trial_id"])
    where = f"`{folder.as_posix()}.pdf` and its figures and tables in `{folder.as_posix()}/`"
    if drawn == finished:
        state = f"drawn by {redraw} from all {len(finished)} finished trials"
    else:
        state = (f"**out of date**: drawn from {len(drawn & finished)} of the {len(finished)} finished trials"
                 + (f" and {len(drawn - finished)} that are not" if drawn - finished else "")
                 + f"; {redraw} redraws it")
    return [f"The sweep's report: {where}, {state}.", "",
            f"![Learning curves of the fidelity sweep]({folder.as_posix()}/{CURVES_FIGURE}.png)", ""]


def surpass_steps(evals: pd.DataFrame, threshold: float) -> str:
    curve = seed_mean_curve(evals)
    return format_steps(surpass_step(curve["x"].to_numpy(), curve["mean"].to_numpy(), threshold))


def surpass_cell(evals: pd.DataFrame, trial_ids: pd.Series, threshold: float) -> str:
    """Table 1's surpass step of the seed mean, then of each seed's own curve."""
    mean = surpass_steps(evals[evals["trial_id"].isin(trial_ids)], threshold)
    if len(trial_ids) == 1:
        return mean
    per_seed = " / ".join(surpass_steps(evals[evals["trial_id"] == t], threshold) for t in trial_ids)
    return f"{mean} ({per_seed})"


def orderings_note(tested: int) -> str:
    """How many orderings a section tests, and what their verdicts can and cannot say."""
    return (f"{tested} orderings are tested here, each at p ≤ {ORDERING_P} without a correction for testing "
            f"several: were none of them true, about {tested * ORDERING_P:.1f} would still \"hold\" by chance. The "
            "smallest p column is the smallest one-sided p the exact test can give with these numbers of runs "
            "(3 against 3: 0.05), so \"holds\" at 3 runs a side means complete separation, the most 3 runs can show.")


def fidelity_task_block(results: SweepResults, task: str) -> list[str]:
    """One task of the fidelity sweep: checkpoints, thresholds, orderings, curves."""
    mine = for_task(results, task)
    done = mine.trials[mine.trials["status"] == FINISHED]
    if done.empty:
        return [f"### {task}", "", "No finished trial yet.", ""]
    curves = stats.run_curves(mine)
    methods = ordered(done["method"].unique(), PAPER_ORDERING)
    basic = TASKS[task].basic_reward
    gamma = float(done["params"].iloc[0].get("gamma", DEFAULT_GAMMA))
    head = " | ".join(f"{c // 1000}k: mean [95% t] (per seed)" for c in CHECKPOINTS)
    lines = [f"### {task}", "",
             f"Normalised return = evaluation return ÷ the basic reward {basic:g}; steps: the step after which the "
             "seed-mean curve (trailing mean of 5 evaluations) stays above the threshold to the end of the "
             "run (`reports.table1`, Table 1's rule), then the same rule on each seed's own curve; \"No\" = "
             "never within the budget.", "",
             "After pre-training: the return of the policy the offline phase produced (BC for redq_bc, offline "
             "TD on the demos for redq_lfd), before its first online step; – for a method without one.", "",
             "Largest mean Q: the critics' mean Q on their training batches, averaged between two evaluations "
             f"(`{Q_MEAN}`), at its largest over the online phase. For scale, earning the basic reward evenly over "
             f"1000 steps is worth about {discounted_value(basic, gamma):.0f} discounted (γ = {gamma:g}); critics far "
             "above that overestimate.", "",
             f"| method | finished runs (seeds) | after pre-training per run | largest mean Q per run | {head} | "
             + " | ".join(f"steps to {t}" for t in THRESHOLDS) + " |",
             "|---|---|---|---|" + "---|" * (len(CHECKPOINTS) + len(THRESHOLDS))]
    for method in methods:
        runs = done[done["method"] == method].sort_values("seed")
        ids, seeds = runs["trial_id"], ", ".join(map(str, runs["seed"]))
        cells = []
        for c in CHECKPOINTS:
            values = np.array([curves[t].get(c, np.nan) for t in ids], float)
            values = values[np.isfinite(values)]
            cells.append(mean_cell(values))
        cells += [surpass_cell(mine.evals, ids, t) for t in THRESHOLDS]
        pretrained, peak_q = (" / ".join(fmt(v) for v in runs[c]) for c in ("pretrained_return", "largest_q_mean"))
        lines.append(f"| {method} | {len(ids)} ({seeds}) | {pretrained} | {peak_q} | " + " | ".join(cells) + " |")
    scores = stats.run_scores(mine)
    lines += ["", "The paper's orderings, on each run's average normalised return over its evaluations "
              "(the area under its curve ÷ the budget): P(A > B) with a 95% bootstrap interval; "
              f"\"holds\" when the interval is above 0.5 and a one-sided Mann-Whitney test gives p ≤ {ORDERING_P} "
              "(with 3 runs a side: only when every run of A beats every run of B), \"reversed\" the same the "
              "other way, else \"not resolved\".", "",
              orderings_note(len(PAPER_PAIRS) * len(FIDELITY_TASKS)), "",
              "| ordering | runs A / B | mean A | mean B | P(A > B) [95% CI] | p (A > B) | smallest p | verdict |",
              "|---|---|---|---|---|---|---|---|"]
    for o in paper_orderings(scores):
        if not o.ran:
            lines.append(f"| {o.a} > {o.b} | {len(o.scores_a)} / {len(o.scores_b)} | | | | | | not run yet |")
            continue
        p, lo, hi = o.probability
        lines.append(f"| {o.a} > {o.b} | {len(o.scores_a)} / {len(o.scores_b)} | {o.scores_a.mean():.3f} | "
                     f"{o.scores_b.mean():.3f} | {p:.2f} [{lo:.2f}, {hi:.2f}] | {o.p_greater:.2f} | "
                     f"{smallest_p(len(o.scores_a), len(o.scores_b)):.2f} | {o.verdict} |")
    table = stats.curve_table(mine)
    table = table[table["x"] % CURVE_EVERY == 0]
    if not table.empty:
        lines += ["", "Normalised return across finished runs, IQM / mean [95% CI of the mean], every "
                  f"{CURVE_EVERY // 1000}k (steps every run of the method reached):", "",
                  "| step | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
        for x in sorted(set(table["x"])):
            cells = []
            for method in methods:
                rows = table[(table["method"] == method) & (table["x"] == x)].set_index("statistic")
                cells.append("" if rows.empty else
                             f"{rows.loc['IQM', 'estimate']:.2f} / {rows.loc['Mean', 'estimate']:.2f} "
                             f"[{rows.loc['Mean', 'ci_low']:.2f}, {rows.loc['Mean', 'ci_high']:.2f}]")
            lines.append(f"| {x // 1000}k | " + " | ".join(cells) + " |")
    return [*lines, ""]


def trial_window_means(evals: pd.DataFrame, lo: int, hi: int) -> pd.Series:
    """Each sweep trial's mean evaluation return over steps ``lo``–``hi``."""
    return evals[evals["step"].between(lo, hi)].groupby("trial_id")["return"].mean()


def runs_text(n: int) -> str:
    return f"{n} run" + "s" * (n != 1)


def paper_text_groups(default: SweepResults | None,
                      paper_text: SweepResults) -> tuple[int, list[tuple[str, pd.DataFrame]]]:
    """The paper-text trials' budget, and the evaluations of the finished Hopper-v5 runs: the
    default A-SILfD's (where the fidelity sweep has any) and the paper text's."""
    text = for_task(paper_text, "Hopper-v5")
    text_done = text.trials[text.trials["status"] == FINISHED]
    groups = [("paper text", text.evals[text.evals["trial_id"].isin(text_done["trial_id"])])]
    if default is not None:
        hop = for_task(default, "Hopper-v5")
        done = hop.trials[(hop.trials["status"] == FINISHED) & (hop.trials["method"] == "asilfd")]
        groups.insert(0, ("default", hop.evals[hop.evals["trial_id"].isin(done["trial_id"])]))
    return int(text_done["steps"].min()) if len(text_done) else 0, groups


def paper_text_block(default: SweepResults | None, paper_text: SweepResults | None) -> list[str]:
    """The paper-text configuration against the default A-SILfD on Hopper-v5, over the steps both ran."""
    if paper_text is None or paper_text.trials[paper_text.trials["status"] == FINISHED].empty:
        return ["No finished trial of `evidence/fidelity_paper_text/` yet.", ""]
    horizon, groups = paper_text_groups(default, paper_text)
    windows = [(lo, min(lo + 20_000, horizon)) for lo in range(0, horizon, 20_000)]
    lines = [f"Mean evaluation return per run over windows of the first {horizon // 1000}k steps (the paper-text "
             "trials' budget):", "", "| window | " + " | ".join(f"{name} per run (mean)" for name, _ in groups) + " |",
             "|---|" + "---|" * len(groups)]
    for lo, hi in windows:
        cells = []
        for _, frame in groups:
            means = trial_window_means(frame, lo, hi)
            cells.append(" / ".join(fmt(v) for v in means) + f" ({fmt(means.mean())})" if len(means) else "–")
        lines.append(f"| {window(lo, hi)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def optional_sweep(path: Path) -> SweepResults | None:
    try:
        return load_sweep(path) if path.is_dir() else None
    except HarnessError:
        return None  # committed but no evaluation yet


def fully_logged(reference: pd.DataFrame) -> pd.DataFrame:
    """The runs with every evaluation logged: the first within one grid step of the start and no
    gap above two (a run of a few hand-noted points, such as the reference's ``s10a``, is not)."""
    def logged(run: pd.DataFrame) -> bool:
        steps = np.sort(run["step"].to_numpy())
        return steps[0] <= GRID and (len(steps) == 1 or np.diff(steps).max() <= 2 * GRID)

    keep = [name for name, run in reference.groupby("run") if logged(run)]
    return reference[reference["run"].isin(keep)]


def theirs_text(reference: pd.DataFrame) -> str:
    made_here = sorted(set(reference.loc[~reference["origin"].str.startswith(f"{REFERENCE}/"), "run"]))
    text = "the runs of `evidence/reference/` (provenance there)"
    if made_here:
        text += (f" and {len(made_here)} made with `evidence/authors_runs/run.py` ({', '.join(made_here)}: "
                 "`evidence/authors_runs/`, provenance there)")
    return text


def hand_noted_block(ours: pd.DataFrame, reference: pd.DataFrame) -> list[str]:
    """The same comparison with the authors' fully logged runs only, where some were hand-noted."""
    logged = fully_logged(reference)
    noted = sorted(set(reference["run"]) - set(logged["run"]))
    if not noted:
        return []
    return [f"Without the hand-noted run{'s' * (len(noted) > 1)} {', '.join(noted)} (a few evaluations written down, "
            "not every one logged): the authors' fully logged runs only.", "",
            *comparison_table([("ours", ours), ("authors, fully logged", logged)]), ""]


def comparable(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs comparable with the authors' code: A-SILfD on Hopper-v5, float32, eager, 2×256."""
    return runs[(runs["task"] == "Hopper-v5") & (runs["algo"] == "asilfd") & (runs["precision"] == "fp32")
                & ~runs["compiled"].astype(bool) & (runs["hidden"] == "256×256")]


def summary_block(ours: pd.DataFrame, reference: pd.DataFrame, figure4: pd.DataFrame,
                  fidelity: SweepResults | None, paper_text: SweepResults | None) -> list[str]:
    """What reproduces and what does not: one line per claim, computed from the sections below."""
    lines = ["## What reproduces and what does not, so far", "",
             "Each line is computed from the section it names; \"not resolved\" means the runs so far cannot tell.", ""]
    for theirs, which in ((reference, ""), (fully_logged(reference), " fully logged")):
        if ours.empty or theirs.empty or (which and len(theirs) == len(reference)):
            continue
        parts, beyond = [], []
        for lo, hi, _, _, c in window_comparisons(ours, theirs):
            if c is None:
                continue
            if (c["diff_hi"] < 0 or c["diff_lo"] > 0) and c["p_mannwhitney"] <= ORDERING_P:
                beyond.append(f"{'lower' if c['diff'] < 0 else 'higher'} over {window(lo, hi)}")
            parts.append(f"{fmt(c['mean_a'])} against {fmt(c['mean_b'])} over {window(lo, hi)} (difference "
                         f"{fmt(c['diff'])} [{fmt(c['diff_lo'])}, {fmt(c['diff_hi'])}], p {c['p_mannwhitney']:.2f})")
        if parts:
            lines.append(f"- **Our A-SILfD against the authors' code** (Hopper-v5, 30k, {ours['run'].nunique()} runs "
                         f"against their {theirs['run'].nunique()}{which}): ours averages " + "; ".join(parts) + ". "
                         + (f"Beyond noise (an interval excluding 0 and a rank test at p ≤ {ORDERING_P}): ours "
                            + ", ".join(beyond) + "."
                            if beyond else "Not separated from the noise of the runs: no window has both an "
                            f"interval excluding 0 and a rank test at p ≤ {ORDERING_P}."))
    scores = {m: normalised_scores(f, "Hopper-v5")[0] for m, f in figure4.groupby("method")} if len(figure4) else {}
    if len(scores.get("asilfd", ())):
        orderings = [Ordering("asilfd", m, scores["asilfd"], scores[m]) for m in sorted(set(scores) - {"asilfd"})]
        groups = {v: [f"{o.b} ({o.scores_b.mean():.3f})" if o.ran else o.b for o in orderings if o.verdict == v]
                  for v in ("holds", "reversed", "not resolved", "not run yet")}
        above = [o.b for o in orderings if o.ran and o.scores_b.mean() > o.scores_a.mean()]
        lines.append(f"- **Figure 4 at 30k** (Hopper-v5, expert demos, normalised return over {window(*WINDOWS[-1])}; "
                     f"A-SILfD {scores['asilfd'].mean():.3f}): the paper has A-SILfD above every method. "
                     + "; ".join(f"A-SILfD > X {v} for {', '.join(names)}" for v, names in groups.items() if names)
                     + "." + (f" Above A-SILfD on average, the opposite of Figure 4 (see the verdicts above for "
                              f"whether beyond noise): {', '.join(above)}." if above else ""))
    for task in FIDELITY_TASKS:
        if fidelity is None:
            break
        mine = for_task(fidelity, task)
        done = mine.trials[mine.trials["status"] == FINISHED]
        if done.empty:
            continue
        budget = int(done["steps"].max())
        claims = []
        for method in ordered(done["method"].unique(), PAPER_ORDERING):
            ids = done.loc[done["method"] == method, "trial_id"]
            curve = seed_mean_curve(mine.evals[mine.evals["trial_id"].isin(ids)])
            ours_step = surpass_step(curve["x"].to_numpy(), curve["mean"].to_numpy(), TASKS[task].basic_reward)
            in_paper = task in PAPER_TABLE1.get(method, {})
            paper_step = PAPER_TABLE1[method][task][1] if in_paper else None
            paper = ("not in Table 1" if not in_paper else "never" if paper_step is None
                     else f"at {format_steps(paper_step)}")
            checkable = paper_step is None or paper_step <= budget
            per_seed = " / ".join(surpass_steps(mine.evals[mine.evals["trial_id"] == t], TASKS[task].basic_reward)
                                  for t in ids)
            ours_text = f"{'never' if ours_step is None else f'from {format_steps(ours_step)}'} (per seed {per_seed})"
            claims.append(f"{method} ({runs_text(len(ids))}): paper {paper}, ours {ours_text}"
                          + ("" if checkable or ours_step is not None else " (the paper's step is beyond the budget)"))
        verdicts = "; ".join(f"{o.a} > {o.b}: {o.verdict}" for o in paper_orderings(stats.run_scores(mine)))
        lines.append(f"- **Table 1 on {task}, {budget // 1000}k steps** (fidelity sweep; surpassing the basic reward "
                     f"{TASKS[task].basic_reward:g}; ours: the seed mean, then each seed's own curve, No = never): "
                     + "; ".join(claims) + f". The paper's orderings: {verdicts}.")
    if paper_text is not None and fidelity is not None:
        horizon, groups = paper_text_groups(fidelity, paper_text)
        parts = []
        for lo in range(0, horizon, 20_000):
            hi = min(lo + 20_000, horizon)
            b, a = (trial_window_means(evals, lo, hi).to_numpy() for _, evals in groups)
            if len(a) and len(b):
                o = Ordering("paper text", "default", a, b)
                parts.append(f"{window(lo, hi)} {fmt(a.mean())} ({runs_text(len(a))}) against {fmt(b.mean())} "
                             f"({runs_text(len(b))}), p {o.p_greater:.2f}: {o.verdict}")
        if parts:
            lines.append("- **The paper-text configuration against the default** (Hopper-v5, paper text > default, "
                         "mean evaluation return per window; no window was fixed before these runs, and the "
                         "last was the one first reported): " + "; ".join(parts) + ".")
    return [*lines, ""]


def render(root: Path) -> str:
    runs = load_runs(root / "check")
    reference = load_reference(root)
    ours = comparable(runs)
    figure4 = figure4_runs(load_runs(root / "baselines"), ours[ours["seed"].isin((10, 20, 30))])
    fidelity, paper_text = optional_sweep(root / "fidelity"), optional_sweep(root / "fidelity_paper_text")
    seeds = ", ".join(map(str, sorted(ours["seed"].unique()))) or "none finished yet"
    lines = ["# Results", "",
             "Generated by `python -m reports.evidence` from the files in `evidence/`; do not edit by hand.",
             "", f"Finished runs in `evidence/check/`: {runs['run'].nunique()} "
             f"({', '.join(sorted(runs['run'].unique())) or 'none'}).", "",
             *summary_block(ours, reference, figure4, fidelity, paper_text),
             "## Our A-SILfD against the authors' code (Hopper-v5, expert demos)", "",
             "Ours: `harness run --algo asilfd --task Hopper-v5 --demos expert --steps 30000 --threads 1 "
             f"--precision fp32` (defaults otherwise), seeds {seeds}. "
             f"Theirs: {theirs_text(reference)}. Each run's mean evaluation return "
             "over a window of steps (the windows of the reference's README, fixed before these comparisons):", "",
             *comparison_table([("ours", ours), ("authors", reference)]), "",
             *hand_noted_block(ours, reference),
             *curve_table([("ours", ours), ("authors", reference)]), "",
             "What the gap is not: the update rule or the data it is served. On the same weights, batches and "
             "random draws our update and the authors' agree to float32 rounding (`evidence/authors_update/`, "
             "checked by `tests/test_authors_update.py`), and the buffers serve exactly what the environment "
             "and the demo file gave (docs/algorithms.md, \"The same batch through both updates\"). What still"
             " differs is listed there: time-limit truncation (theirs terminal), sampling with replacement, "
             "the four 1000-step demo ends, the random streams, and their trajectory-buffer bug (below). On "
             f"their side there are only {reference['run'].nunique()} runs, of "
             f"{reference['seed'].nunique()} seeds.", "",
             "### The authors' trajectory-buffer bug, seed by seed", "",
             "Their code clears the episode buffer only when an episode is admitted into B_e, so the first "
             "admission also moves every earlier online transition (random start-step actions included) into "
             "B_e; ours admits the episode alone (`authors_trajectory_bug: true` reproduces theirs). "
             f"{admissions_text(ours)} Same command with `--set authors_trajectory_bug=true` "
             "(`evidence/trajectory_bug/`):", "",
             *trajectory_bug_block(ours, comparable(load_runs(root / "trajectory_bug"))),
             "### Time-limit truncation as terminal, seed by seed", "",
             "The authors' code (gym 0.18) marks the step at which the 1000-step time limit cuts an episode as "
             "terminal, so its critics do not bootstrap there; ours bootstraps through truncation "
             "(`truncation_terminal: true` reproduces theirs). It acts only from the first training episode "
             "that reaches the limit. Same command with `--set truncation_terminal=true` "
             "(`evidence/truncation_terminal/`):", "",
             *paired_block(ours, comparable(load_runs(root / "truncation_terminal")), "terminal"),
             "## bf16 against fp32 (our A-SILfD, expert demos, seeds 10, 20, 30, 30k steps)", ""]
    for task in ("Hopper-v5", "Walker2d-v5"):
        lines += precision_block(runs, task)
    fixed = load_runs(root / "bf16_cache_fix")
    if not fixed.empty:
        before = runs[(runs["precision"] == "bf16") & (runs["algo"] == "asilfd")]
        lines += ["### bf16 after the weight-cache fix", "",
                  "The bf16 runs above ran with autocast's weight cache on (BENCHMARKS.md, 2026-12-15), which served "
                  "stale weights to a network used with gradients twice in one update context (pre-training, "
                  "`utd` > 1). The same command after the fix (`evidence/bf16_cache_fix/`), paired with the run "
                  "before it:", ""]
        for task in sorted(fixed["task"].unique()):
            lines += [f"#### {task}", "", *paired_block(before[before["task"] == task],
                                                        fixed[fixed["task"] == task], "fixed", baseline="before")]
    superseded = load_runs(root / "superseded" / "bf16_output_layers")
    if not superseded.empty:
        lines += ["### Superseded: bf16 with the output layers in bf16 too", "",
                  "The first bf16 check (`evidence/superseded/bf16_output_layers/`) ran before the networks' output "
                  "layers were kept in float32 (`algorithms.networks.OutputLinear`), against the same float32 runs:",
                  ""]
        for task in ("Hopper-v5", "Walker2d-v5"):
            lines += precision_block(pd.concat([superseded, runs[runs["precision"] == "fp32"]]), task, "####")
    lines += ["## Every method of Figure 4 on Hopper-v5 (expert demos, 30k steps, float32)", "",
              "Each method at its defaults: `harness run --algo METHOD --task Hopper-v5 --demos expert --steps 30000 "
              "--threads 1 --precision fp32` (a variant adds its `--set`), the seeds listed per row (10, 20, 30 "
              "asked; the rest had not finished); A-SILfD: the float32 runs above, seeds 10, 20, 30. A method's "
              "offline phase (AWAC's and IQL's pre-training, the *_lfd demo-replay and the BC pre-training) "
              "is not counted in the steps.",
              "",
              *methods_block(figure4)]
    lines += ["## Fidelity sweep: A-SILfD and the REDQ family at 100k steps (`sweeps/fidelity.yaml`)", "",
              "Hopper-v5 and Walker2d-v5, expert demos, seeds 10, 20, 30, 10 evaluation episodes every 2000 steps "
              "(the authors' code's cadence; the paper states none); "
              "run in chunks of whole trials and committed trial by trial (`evidence/README.md`).", ""]
    if fidelity is None:
        lines += ["No trial of the fidelity sweep has been committed yet.", ""]
    else:
        lines += [*precision_note(fidelity), *provenance_note(fidelity), *committed_report_block(fidelity)]
        for task in FIDELITY_TASKS:
            lines += fidelity_task_block(fidelity, task)
        lines += precision_rerun_block(fidelity, root / PRECISION_RERUNS)
    lines += ["## The paper-text configuration of A-SILfD (`sweeps/fidelity_paper_text.yaml`)", "",
              *paper_text_block(fidelity, paper_text)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", nargs="?", type=Path, default=Path("evidence"))
    parser.add_argument("--out", type=Path, default=Path("RESULTS.md"))
    args = parser.parse_args(argv)
    args.out.write_text(render(args.root))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
