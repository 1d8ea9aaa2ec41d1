"""Kinds over sweep folders (``sweep.json`` and ``trials/``, as ``harness sweep`` writes them).

- ``sweep``: per task, each method's normalised return at checkpoints (mean with its 95%
  t-interval and every seed's value), the steps after which its seed-mean curve, and each seed's
  own, stays above thresholds (Table 1's smoothing and rule), the mean curves with t-intervals, and for each
  of a ranking's orderings P(A > B) on the runs' average normalised return with its interval and a
  verdict. Options: ``name``, ``tasks``, ``ranking`` (best first), ``thresholds``,
  ``checkpoints``, ``curve_every``.
- ``reruns``: trials of another sweep (``of``) rerun from their own ``config.yaml`` in another
  precision (run directories), each under its trial: return after pre-training, largest mean Q,
  final and average normalised return. Prose value: ``{folder}`` (the reruns' folder).
- ``sweep_windows``: a sweep's finished trials against ``against``'s (a source in another sweep:
  its ``where`` filters trials, its ``method`` names them) on each of ``tasks``, one trial per seed
  a side: each trial's mean return over windows of ``window_size`` steps, by the grid step that
  scheduled each evaluation, each window [lo, hi) and the last [lo, hi], up to the horizon (the
  fewest steps of the sweep's finished trials on those tasks; a longer ``against`` trial is cut
  there). The summary tests each
  window (one-sided rank test) and says how many it tested. Options: ``name``, ``claim`` (the
  summary line's subject), ``surpass`` (also each side's Table 1 surpass step within the horizon,
  beside the paper's A-SILfD step); it needs ``windows_fixed``. Prose value: ``{horizon}`` ("60k").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from harness.core.errors import HarnessError
from harness.core.rundir import CONFIG_FILE
from harness.core.tasks import TASKS
from reports import stats
from reports.load import FINISHED, Q_MEAN, UNRECORDED, SweepResults, ordered, split_by_provenance
from reports.pdf import CURVES_FIGURE, REPORT_PDF, TRIALS_TABLE
from reports.runs import load_runs as load_run_dirs
from reports.stats import smallest_p
from reports.studies.data import Evidence, select
from reports.studies.study import (
    FIXED,
    Option,
    Schema,
    Study,
    StudyError,
    is_flag,
    is_folder,
    is_positive_int,
    is_text,
    positive_int_list,
    ranking_list,
    source_check,
    task_list,
)
from reports.studies.tables import (
    ORDERING_P,
    SMALL_SAMPLE_NOTE,
    Ordering,
    fmt,
    for_task,
    mean_cell,
    orderings_note,
    runs_text,
    window,
)
from reports.table1 import PAPER_TABLE1, format_steps, seed_mean_curve, surpass_step

SWEEP_SCHEMA = Schema({"name": Option(is_text), "tasks": Option(task_list), "ranking": Option(ranking_list),
                       "thresholds": Option(positive_int_list), "checkpoints": Option(positive_int_list),
                       "curve_every": Option(is_positive_int)}, reads_runs=False)
RERUNS_SCHEMA = Schema({"of": Option(is_folder)}, reads_runs=False)
WINDOWS_SCHEMA = Schema({"against": Option(source_check(method=True)), "tasks": Option(task_list),
                         "window_size": Option(is_positive_int), "name": Option(is_text), "claim": Option(is_text),
                         "surpass": Option(is_flag, False)}, reads_runs=False, needs_fixed=True)
FIXED_TEXT = dict(zip(FIXED, ("every window was fixed before these runs", "no window was fixed before these runs")))
DEFAULT_GAMMA = 0.99
"""the discount of every method here, for a trial whose config does not record one"""


def discounted_value(per_episode: float, gamma: float, horizon: int = 1000) -> float:
    """The value of earning ``per_episode`` evenly over ``horizon`` steps, discounted without end: the
    scale a critic's Q should keep to (far above it, the critics overestimate)."""
    return per_episode / horizon / (1 - gamma)


def finished(results: SweepResults) -> pd.DataFrame:
    return results.trials[results.trials["status"] == FINISHED]


# ---------------------------------------------------------------------- kind ``sweep``
def ranking_pairs(study: Study) -> list[tuple[str, str]]:
    """Each step of the ranking, and its two ends: the best method against the last."""
    best_first = study.option("ranking")
    ends = [(best_first[0], best_first[-1])] if len(best_first) > 2 else []
    return [*zip(best_first[:-1], best_first[1:]), *ends]


ORDERING_SCORE = "each run's average normalised return over its evaluations"
"""what the orderings of a sweep study compare (``stats.run_scores``' ``average``)"""


def orderings_tested(study: Study) -> int:
    """How many orderings the study's section tests: each of the ranking's, on every task."""
    return len(ranking_pairs(study)) * len(study.option("tasks"))


def orderings(study: Study, scores: pd.DataFrame) -> list[Ordering]:
    return [Ordering(a, b, *(scores.loc[scores["method"] == m, "average"].to_numpy() for m in (a, b)))
            for a, b in ranking_pairs(study)]


def precision_note(results: SweepResults) -> list[str]:
    """The precision the finished trials' updates ran in, naming the trials that differ from most."""
    done = finished(results)
    by_precision = done.groupby("precision")["trial_id"].apply(sorted)
    if by_precision.empty:
        return []
    if len(by_precision) == 1:
        return [f"Every finished trial's updates ran in {by_precision.index[0]}.", ""]
    common = max(by_precision.index, key=lambda p: len(by_precision[p]))
    others = "; ".join(f"{p} in {', '.join(f'`{t}`' for t in ids)}" for p, ids in by_precision.items() if p != common)
    return [f"Updates in {common} in {len(by_precision[common])} of the {len(done)} finished trials, {others} "
            "(why: `evidence/README.md`).", ""]


def provenance_note(results: SweepResults, whose: str = "") -> list[str]:
    """What each finished trial (of the ``whose`` side) trained on, from its provenance.json: the code
    version (``+dirty`` where tracked files had changed), the CPU with the flags that choose torch's
    kernels, torch's version and the resolved precision; a count of those made before runs recorded it."""
    done = finished(results)
    if done.empty:
        return []
    recorded, missing = split_by_provenance(done)
    head = (f"What the {len(done)} finished {whose + ' ' if whose else ''}trial{'s' * (len(done) != 1)} trained on "
            "(`provenance.json`; a trial resumed on other code or another CPU lists each, joined by +)")
    unrecorded = f"{UNRECORDED} (the folder's git history tells when each was committed)"
    if not missing:
        lines = [f"{head}:"]
    elif len(recorded):
        lines = [f"{head}: {missing} {unrecorded}; the others:"]
    else:
        lines = [f"{head}: all {missing} {unrecorded}."]
    if len(recorded):
        lines += ["", "| trial | commit | CPU | CPU flags | torch | precision |", "|---|---|---|---|---|---|"]
        lines += [f"| `{r.trial_id}` | `{r.commit}` | {r.cpu or '?'} | {r.cpu_flags or '?'} | {r.torch or '?'} | "
                  f"{r.precision or '?'} |" for r in recorded.sort_values(["task", "seed"]).itertuples()]
    return [*lines, ""]


def committed_report_block(results: SweepResults, name: str) -> list[str]:
    """The sweep's report as committed beside its trials (``harness report``'s default place), and
    whether it was drawn from exactly the trials finished there, so a stale figure says so."""
    folder = (results.path / REPORT_PDF).with_suffix("")  # where ``harness report SWEEP_DIR`` puts them
    redraw = f"`harness report {results.path.as_posix()}`"
    drawn_from = folder / f"{TRIALS_TABLE}.csv"
    if not drawn_from.exists():
        return [f"{redraw} draws its figures (none committed yet).", ""]
    listed = pd.read_csv(drawn_from)
    drawn = set(listed.loc[listed["status"] == FINISHED, "trial_id"])
    done = set(finished(results)["trial_id"])
    where = f"`{folder.as_posix()}.pdf` and its figures and tables in `{folder.as_posix()}/`"
    if drawn == done:
        state = f"drawn by {redraw} from all {len(done)} finished trials"
    else:
        state = (f"**out of date**: drawn from {len(drawn & done)} of the {len(done)} finished trials"
                 + (f" and {len(drawn - done)} that are not" if drawn - done else "")
                 + f"; {redraw} redraws it")
    return [f"The sweep's report: {where}, {state}.", "",
            f"![Learning curves of the {name}]({folder.as_posix()}/{CURVES_FIGURE}.png)", ""]


def surpass_of(evals: pd.DataFrame, threshold: float) -> int | None:
    """Table 1's surpass step of the seed-mean curve of ``evals`` (None: never)."""
    curve = seed_mean_curve(evals)
    return surpass_step(curve["x"].to_numpy(), curve["mean"].to_numpy(), threshold)


def surpass_steps(evals: pd.DataFrame, threshold: float) -> str:
    return format_steps(surpass_of(evals, threshold))


def surpass_cell(evals: pd.DataFrame, trial_ids: pd.Series, threshold: float) -> str:
    """Table 1's surpass step of the seed mean, then of each seed's own curve."""
    mean = surpass_steps(evals[evals["trial_id"].isin(trial_ids)], threshold)
    if len(trial_ids) == 1:
        return mean
    per_seed = " / ".join(surpass_steps(evals[evals["trial_id"] == t], threshold) for t in trial_ids)
    return f"{mean} ({per_seed})"


def task_block(study: Study, results: SweepResults, task: str) -> list[str]:
    """One task of the sweep: checkpoints, thresholds, orderings, curves."""
    level = "#" * (study.level + 1)
    mine = for_task(results, task)
    done = finished(mine)
    if done.empty:
        return [f"{level} {task}", "", "No finished trial yet.", ""]
    checkpoints, thresholds = study.option("checkpoints"), study.option("thresholds")
    curves = stats.run_curves(mine)
    methods = ordered(done["method"].unique(), tuple(study.option("ranking")))
    basic = TASKS[task].basic_reward
    gamma = float(done["params"].iloc[0].get("gamma", DEFAULT_GAMMA))
    head = " | ".join(f"{c // 1000}k: mean [95% t] (per seed)" for c in checkpoints)
    lines = [f"{level} {task}", "",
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
             + " | ".join(f"steps to {t}" for t in thresholds) + " |",
             "|---|---|---|---|" + "---|" * (len(checkpoints) + len(thresholds))]
    for method in methods:
        runs = done[done["method"] == method].sort_values("seed")
        ids, seeds = runs["trial_id"], ", ".join(map(str, runs["seed"]))
        cells = []
        for c in checkpoints:
            values = np.array([curves[t].get(c, np.nan) for t in ids], float)
            cells.append(mean_cell(values[np.isfinite(values)]))
        cells += [surpass_cell(mine.evals, ids, t) for t in thresholds]
        pretrained, peak_q = (" / ".join(fmt(v) for v in runs[c]) for c in ("pretrained_return", "largest_q_mean"))
        lines.append(f"| {method} | {len(ids)} ({seeds}) | {pretrained} | {peak_q} | " + " | ".join(cells) + " |")
    lines += ["", f"The paper's orderings, on {ORDERING_SCORE} (the area under its curve ÷ the budget): "
              "P(A > B) with a 95% percentile-bootstrap interval (with 3 runs a side it spans about what the "
              "runs span and covers less than 95%: the verdict rests on the rank test); "
              f"\"holds\" when the interval is above 0.5 and a one-sided Mann-Whitney test gives p ≤ {ORDERING_P} "
              "(with 3 runs a side: only when every run of A beats every run of B), \"reversed\" the same the "
              "other way, else \"not resolved\".", "",
              orderings_note(orderings_tested(study)), "",
              "| ordering | runs A / B | mean A | mean B | P(A > B) [95% CI] | p (A > B) | smallest p | verdict |",
              "|---|---|---|---|---|---|---|---|"]
    for o in orderings(study, stats.run_scores(mine)):
        if not o.ran:
            lines.append(f"| {o.a} > {o.b} | {len(o.scores_a)} / {len(o.scores_b)} | | | | | | not run yet |")
            continue
        p, lo, hi = o.probability
        lines.append(f"| {o.a} > {o.b} | {len(o.scores_a)} / {len(o.scores_b)} | {o.scores_a.mean():.3f} | "
                     f"{o.scores_b.mean():.3f} | {p:.2f} [{lo:.2f}, {hi:.2f}] | {o.p_greater:.2f} | "
                     f"{smallest_p(len(o.scores_a), len(o.scores_b)):.2f} | {o.verdict} |")
    every = study.option("curve_every")
    per_method = {method: [curves[t].dropna() for t in done.loc[done["method"] == method, "trial_id"]]
                  for method in methods}
    reached = {method: set.intersection(*(set(run.index) for run in runs)) for method, runs in per_method.items()}
    steps = sorted(int(x) for x in set().union(*reached.values()) if x % every == 0)
    if steps:
        lines += ["", f"Normalised return across finished runs, mean [95% t-interval over runs] ({SMALL_SAMPLE_NOTE}), "
                  f"every {every // 1000}k (steps every run of the method reached):", "",
                  "| step | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
        for x in steps:
            cells = []
            for method in methods:
                if x not in reached[method]:
                    cells.append("")
                    continue
                mean, lo, hi = stats.t_interval([run[x] for run in per_method[method]])
                cells.append(f"{mean:.2f}" if np.isnan(lo) else f"{mean:.2f} [{lo:.2f}, {hi:.2f}]")
            lines.append(f"| {x // 1000}k | " + " | ".join(cells) + " |")
    return [*lines, ""]


def render_sweep(study: Study, evidence: Evidence) -> list[str] | None:
    results = evidence.sweep(study.folder)
    if results is None:  # the section still says what the sweep is
        return [study.prose(), "", study.when_empty, ""] if study.when_empty else None
    lines = [study.prose(), "", *precision_note(results), *provenance_note(results),
             *committed_report_block(results, study.option("name"))]
    for task in study.option("tasks"):
        lines += task_block(study, results, task)
    return lines


def summary_sweep(study: Study, evidence: Evidence) -> list[str]:
    """Per task: each method's surpass step against Table 1's, and the verdicts on the ranking."""
    results = evidence.sweep(study.folder)
    if results is None:
        return []
    lines = []
    for task in study.option("tasks"):
        mine = for_task(results, task)
        done = finished(mine)
        if done.empty:
            continue
        budget = int(done["steps"].max())
        claims = []
        for method in ordered(done["method"].unique(), tuple(study.option("ranking"))):
            ids = done.loc[done["method"] == method, "trial_id"]
            ours_step = surpass_of(mine.evals[mine.evals["trial_id"].isin(ids)], TASKS[task].basic_reward)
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
        verdicts = "; ".join(f"{o.a} > {o.b}: {o.verdict}" + (f" ({o.p_text})" if o.ran else "")
                             for o in orderings(study, stats.run_scores(mine)))
        lines.append(f"- **Table 1 on {task}, {budget // 1000}k steps** ({study.option('name')}; surpassing the "
                     f"basic reward {TASKS[task].basic_reward:g}; ours: the seed mean, then each seed's own curve, "
                     "No = never): " + "; ".join(claims) + f". The paper's orderings, on {ORDERING_SCORE}, not on "
                     f"Table 1's steps ({orderings_tested(study)} orderings tested in the section, each at p ≤ "
                     f"{ORDERING_P} without a correction for testing several): {verdicts}.")
    return lines


# ---------------------------------------------------------------------- kind ``reruns``
def render_reruns(study: Study, evidence: Evidence) -> list[str] | None:
    """Trials rerun from their own ``config.yaml`` in another precision (same seed), each beside
    its trial: what the precision did to the critics and to the return."""
    sweep = evidence.sweep(study.option("of"))
    folder = evidence.root / study.folder
    run_dirs = sorted(c.parent for c in folder.rglob(CONFIG_FILE)) if folder.is_dir() else []
    if sweep is None or not run_dirs:
        return None
    try:
        reruns = load_run_dirs(run_dirs)
    except HarnessError:
        return None  # committed but no evaluation yet
    if not (reruns.trials["status"] == FINISHED).any():
        return None
    clash = sorted(set(reruns.trials["trial_id"]) & set(sweep.trials["trial_id"]))
    if clash:
        raise StudyError(f"{folder}: rerun {clash[0]!r} has its trial's name; name it by its precision")
    scores = pd.concat([stats.run_scores(sweep), stats.run_scores(reruns)]).set_index("trial_id")
    trials = pd.concat([sweep.trials, reruns.trials]).set_index("trial_id")
    lines = [study.prose(folder=folder.as_posix()), "",
             "| run | precision | after pre-training | largest mean Q | normalised return at the end | average |",
             "|---|---|---|---|---|---|"]
    for rerun in finished(reruns).itertuples():
        same = sweep.trials[(sweep.trials["algo"] == rerun.algo) & (sweep.trials["task"] == rerun.task)
                            & (sweep.trials["seed"] == rerun.seed) & (sweep.trials["variant"] == rerun.variant)]
        for trial_id in [*same["trial_id"], rerun.trial_id]:
            row, score = trials.loc[trial_id], scores.loc[trial_id]
            lines.append(f"| `{trial_id}` | {row['precision']} | {fmt(row['pretrained_return'])} | "
                         f"{fmt(row['largest_q_mean'])} | {score['final']:.3f} | {score['average']:.3f} |")
    return [*lines, ""]


# ---------------------------------------------------------------------- kind ``sweep_windows``
@dataclass(frozen=True)
class Side:
    """One side of a ``sweep_windows`` comparison on one task: its finished trials' evaluations up
    to the horizon, and each trial's mean return over each window, trials in seed order."""

    name: str
    evals: pd.DataFrame
    means: list[pd.Series]
    complete: bool
    """every trial reached the horizon (a shorter one gets no surpass step "by" it)"""


def window_horizon(study: Study, evidence: Evidence) -> int | None:
    """The sweep's budget on the study's tasks: the fewest steps of its finished trials there; None
    while it has none."""
    results = evidence.sweep(study.folder)
    done = finished(results) if results is not None else None
    if done is None or not done["task"].isin(study.option("tasks")).any():
        return None
    return int(done.loc[done["task"].isin(study.option("tasks")), "steps"].min())


def grid_window_means(evals: pd.DataFrame, lo: int, hi: int, last: bool) -> pd.Series:
    """Each trial's mean return over the evaluations scheduled in [lo, hi) (``x``, the grid step; the
    last window [lo, hi], so that the evaluation at the budget counts), trials in their order. An
    evaluation on a window's edge counts in one window; it is logged at or after its grid step and
    before the next, so these are also the evaluations logged in [lo, hi)."""
    x = evals["x"]
    inside = evals[(x >= lo) & ((x < hi) | (last & (x == hi)))]
    order = evals["trial_id"].unique()
    return inside.groupby("trial_id")["return"].mean().reindex(order).dropna()


def side(study: Study, name: str, evals: pd.DataFrame, trial_ids: pd.Series, horizon: int, key: str) -> Side:
    mine = evals[evals["trial_id"].isin(trial_ids)].sort_values(["seed", "trial_id", "x"], kind="stable")
    twice = mine.drop_duplicates("trial_id")["seed"].duplicated()
    if twice.any():
        raise study.error(key, f"{name}: more than one finished trial of seed "
                               f"{mine.drop_duplicates('trial_id')['seed'][twice].iloc[0]}: one configuration a side")
    reached = mine.groupby("trial_id")["x"].max()
    cut = mine[mine["x"] <= horizon]
    return Side(name, cut, [grid_window_means(cut, lo, hi, hi == horizon) for lo, hi in windows_of(study, horizon)],
                bool(len(reached)) and int(reached.min()) >= horizon)


def task_sides(study: Study, evidence: Evidence, task: str, horizon: int) -> list[Side]:
    """``against``'s side (where its sweep exists) and the sweep's own on ``task``; [] while the sweep
    has no finished trial on the task."""
    own = for_task(evidence.sweep(study.folder), task)
    own_done = finished(own)
    if own_done.empty:
        return []
    sides = [side(study, study.option("name"), own.evals, own_done["trial_id"], horizon, "name")]
    against = study.source("against")
    other = evidence.sweep(against.folder)
    if other is not None:
        theirs = for_task(other, task)
        done = select(finished(theirs), against.where, study, "against")
        sides.insert(0, side(study, against.method, theirs.evals, done["trial_id"], horizon, "against"))
    return sides


def windows_of(study: Study, horizon: int) -> list[tuple[int, int]]:
    size = study.option("window_size")
    return [(lo, min(lo + size, horizon)) for lo in range(0, horizon, size)]


def surpass_by(one: Side, task: str) -> str:
    """Table 1's surpass step of the side's seed mean (per run) within the horizon; "–" when a run
    ended before it or there is none."""
    if one.evals.empty or not one.complete:
        return "–"
    return surpass_cell(one.evals, pd.Series(one.evals["trial_id"].unique()), TASKS[task].basic_reward)


def paper_asilfd_step(task: str) -> str:
    return format_steps(PAPER_TABLE1["asilfd"][task][1])


def render_windows(study: Study, evidence: Evidence) -> list[str] | None:
    horizon = window_horizon(study, evidence)
    if horizon is None:
        return None
    tasks = study.option("tasks")
    lines = [study.prose(horizon=format_steps(horizon)), ""]
    for task in tasks:
        sides = task_sides(study, evidence, task, horizon)
        if len(tasks) > 1:
            lines += [f"{'#' * (study.level + 1)} {task}", ""]
        if not sides:
            lines += [f"No finished {study.option('name')} trial on {task} yet.", ""]
            continue
        lines += ["| window | " + " | ".join(f"{one.name} per run (mean)" for one in sides) + " |",
                  "|---|" + "---|" * len(sides)]
        for k, (lo, hi) in enumerate(windows_of(study, horizon)):
            cells = [" / ".join(fmt(v) for v in one.means[k]) + f" ({fmt(one.means[k].mean())})" if len(one.means[k])
                     else "–" for one in sides]
            lines.append(f"| {window(lo, hi)} | " + " | ".join(cells) + " |")
        if study.option("surpass"):
            lines.append(f"| surpass {TASKS[task].basic_reward:g} by {format_steps(horizon)}, seed mean (per run); "
                         f"the paper's A-SILfD: {paper_asilfd_step(task)} | "
                         + " | ".join(surpass_by(one, task) for one in sides) + " |")
        lines.append("")
    return [*lines, *provenance_note(evidence.sweep(study.folder), study.option("name"))]


def summary_windows(study: Study, evidence: Evidence) -> list[str]:
    """Per task, the sweep against ``against`` per window, with the verdict of each, how many
    windows were tested and when they were chosen; with ``surpass``, each side's surpass step."""
    horizon = window_horizon(study, evidence)
    if horizon is None:
        return []
    windows = windows_of(study, horizon)
    compared: dict[str, tuple[list[str], list[str]]] = {}
    for task in study.option("tasks"):
        sides = task_sides(study, evidence, task, horizon)
        if len(sides) < 2:
            continue
        b, a = sides
        tests = []
        for (lo, hi), a_means, b_means in zip(windows, a.means, b.means):
            if len(a_means) and len(b_means):
                o = Ordering(a.name, b.name, a_means.to_numpy(), b_means.to_numpy())
                tests.append(f"{window(lo, hi)} {fmt(a_means.mean())} ({runs_text(len(a_means))}) against "
                             f"{fmt(b_means.mean())} ({runs_text(len(b_means))}), {o.p_text}: {o.verdict}")
        surpass = ([f"surpass the basic reward {TASKS[task].basic_reward:g} by {format_steps(horizon)}: {a.name} "
                    f"{surpass_by(a, task)}, {b.name} {surpass_by(b, task)} (the paper's A-SILfD: "
                    f"{paper_asilfd_step(task)})"] if study.option("surpass") else [])
        if tests:
            compared[task] = tests, surpass
    tested = sum(len(tests) for tests, _ in compared.values())
    fixed = FIXED_TEXT[study.windows_fixed]
    note = f", and {study.windows_note}" if study.windows_note else ""
    b_name, a_name = study.source("against").method, study.option("name")
    return [f"- **{study.option('claim')}** ({task}, {a_name} > {b_name}, mean evaluation return per window, "
            f"{tested} windows tested in the section, each at p ≤ {ORDERING_P} without a correction for testing "
            f"several; {fixed}{note}): " + "; ".join([*tests, *surpass]) + "."
            for task, (tests, surpass) in compared.items()]
