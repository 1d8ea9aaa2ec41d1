"""Kind ``methods``: every method's runs on one task beside A-SILfD's (Figure 4 at a short budget).

Options: ``beside`` (a source: the runs every method is set beside, shown first under its
``method``) and ``task``. Per method: the return after an offline phase, the window means, and the
normalised return over the last window with its t-interval and every run's value; then the curves.
"""

from __future__ import annotations

import pandas as pd

from harness.core.tasks import TASKS
from reports.load import DEFAULT_VARIANT, method_label
from reports.studies.data import Evidence
from reports.studies.study import Option, Schema, Study, is_task, source_check
from reports.studies.tables import (
    ORDERING_P,
    SMALL_SAMPLE_NOTE,
    Ordering,
    curve_table,
    fmt,
    mean_cell,
    normalised_scores,
    window,
    window_means,
)

SCHEMA = Schema({"beside": Option(source_check(method=True)), "task": Option(is_task)}, needs_windows=True)


def methods_frame(study: Study, evidence: Evidence) -> pd.DataFrame:
    """The methods' runs beside the ``beside`` runs; empty while no method has a run."""
    methods = evidence.gather(study.runs, study)
    if methods.empty:
        return methods
    return pd.concat([evidence.select(study.source("beside"), study, "beside"), methods], ignore_index=True)


def render(study: Study, evidence: Evidence) -> list[str]:
    frame, task = methods_frame(study, evidence), study.option("task")
    if frame.empty:
        return [study.prose(), "", f"Not run yet: no finished run in `evidence/{study.folder}/`.", ""]
    first = study.source("beside").method
    (lo, hi), early = study.windows[-1], study.windows[0]
    lines = [study.prose(), "",
             f"Normalised return = mean evaluation return over {window(lo, hi)} ÷ the basic reward "
             f"{TASKS[task].basic_reward:g}: the runs' mean with its 95% t-interval, then each run's "
             f"({SMALL_SAMPLE_NOTE}).", "",
             "After pre-training: the return of the policy an offline phase produced, before its first online step "
             "(logged by runs since `pretrain/eval_return` exists; – where a run predates it or has no offline phase).",
             "", f"| method | seeds | after pre-training per run | {window(*early)} per run | "
             f"{window(lo, hi)} per run | normalised: mean [95% t] (per run) |", "|---|---|---|---|---|---|"]
    order = [first, *sorted(set(frame["method"]) - {first})]
    for name in order:
        runs = frame[frame["method"] == name]
        seeds = ", ".join(map(str, sorted(runs["seed"].unique())))
        (scores,) = normalised_scores(runs, task, (lo, hi))
        pretrained = runs.groupby("run")["pretrained"].first()
        lines.append(f"| {name} | {seeds} | {' / '.join(fmt(v) for v in pretrained)} | "
                     f"{' / '.join(fmt(v) for v in window_means(runs, *early))} | "
                     f"{' / '.join(fmt(v) for v in window_means(runs, lo, hi))} | {mean_cell(scores)} |")
    return [*lines, "", *curve_table([(name, frame[frame["method"] == name]) for name in order]), ""]


def summary(study: Study, evidence: Evidence) -> list[str]:
    """Whether the first method is above every other, as the paper's Figure 4 has it."""
    frame, task = methods_frame(study, evidence), study.option("task")
    first = study.source("beside").method
    last = study.windows[-1]
    scores = {m: normalised_scores(f, task, last)[0] for m, f in frame.groupby("method")} if len(frame) else {}
    if not len(scores.get(first, ())):
        return []
    orderings = [Ordering(first, m, scores[first], scores[m]) for m in sorted(set(scores) - {first})]
    groups = {v: [f"{o.b} (mean {o.scores_b.mean():.3f}, {o.p_text})" if o.ran else o.b
                  for o in orderings if o.verdict == v]
              for v in ("holds", "reversed", "not resolved", "not run yet")}
    tested = (f"{sum(o.ran for o in orderings)} orderings tested, each holding where a one-sided Mann-Whitney test "
              f"gives p ≤ {ORDERING_P} and P(A > B)'s interval is above 0.5, without a correction for testing several")
    above = [o.b for o in orderings if o.ran and o.scores_b.mean() > o.scores_a.mean()]
    name = method_label(first, DEFAULT_VARIANT)
    demos = ", ".join(sorted(frame["demos"].unique()))
    return [f"- **Figure 4 at {int(frame['budget'].max()) // 1000}k** ({task}, {demos} demos, normalised "
            f"return over {window(*last)}; {name} {scores[first].mean():.3f}; {tested}): the paper has {name} "
            "above every method. "
            + "; ".join(f"{name} > X {v} for {', '.join(names)}" for v, names in groups.items() if names)
            + "." + (f" Above {name} on average, the opposite of Figure 4 (the verdicts say whether beyond "
                     f"noise): {', '.join(above)}." if above else "")]
