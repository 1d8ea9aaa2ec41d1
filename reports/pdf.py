"""The report: pages in one PDF, and every figure (PNG, SVG) and table (CSV, Markdown) beside it.

Pages, in order: the metadata page (budget first, loudly when reduced), for run directories
their configuration, Figure 4, Table 1,
Figure 5 and Figure 6 when the sweep holds those ablations, the aggregate statistics, the
sample-efficiency curves and performance profiles.
"""

from __future__ import annotations

import json
import math
import platform
import textwrap
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from harness.core.errors import HarnessError
from harness.core.files import atomic_output, atomic_write_bytes
from harness.core.tasks import PAPER_EVAL_EPISODES, PAPER_EVAL_EVERY, PAPER_SEEDS, PAPER_STEPS
from reports import figures, stats
from reports.load import (
    DEMOS_ORDER,
    FINISHED,
    SweepResults,
    ordered,
    provenance_counts,
)
from reports.runs import config_page, config_table
from reports.table1 import (
    PAPER_NOTE,
    PER_SEED_NOTE,
    SMOOTHING_RULE,
    partial_note,
    table1,
    table1_markdown,
    table1_wide,
)

LIST_LIMIT = 14  # failed / missing trials listed by name on the metadata page


@dataclass
class Report:
    pdf: Path
    folder: Path
    pages: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    table1: pd.DataFrame | None = None
    aggregate: pd.DataFrame | None = None
    improvement: pd.DataFrame | None = None


# ---------------------------------------------------------------------- plain-text helpers
def markdown_table(frame: pd.DataFrame, floatfmt: str = ".3f") -> str:
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "" if math.isnan(v) else format(v, floatfmt)
        return str(v).replace("|", "\\|").replace("\n", " ")
    head = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "---|" * len(frame.columns)
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([head, rule, *body]) + "\n"


def _seconds(value: Any) -> str:
    if value is None:
        return "not recorded"
    try:
        s = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(s):
        return "not recorded"
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min" if s >= 60 else f"{s:.1f} s"


def _inline(value: Any) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{k} {_inline(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(map(_inline, value))
    return str(value)


def _first(meta: dict[str, Any], *keys: str) -> Any:
    for key in keys:
        if meta.get(key) not in (None, "", {}):
            return meta[key]
    return None


# ---------------------------------------------------------------------- the metadata page
def budget_warning(results: SweepResults) -> str | None:
    budget = results.budget
    if budget and budget < PAPER_STEPS or results.meta.get("reduced") is True:
        name = results.meta.get("budget")
        return (f"REDUCED BUDGET{f' ({name})' if name else ''}: {budget:,} online steps per trial, the paper uses "
                f"{PAPER_STEPS:,}. These numbers are NOT comparable with the paper's.")
    return None


PAGE_KEYS = {"name", "budget", "reduced", "steps", "created", "started", "git_commit", "commit", "git", "wall_time",
             "wall_time_s", "hardware", "packages", "package_versions", "versions", "trials", "description",
             "budget_note", "budget_summary", "status", "launches"}
"""sweep.json keys the metadata page shows (the others go to metadata.csv / .md only)"""


def _known(value: object) -> str:
    return value if isinstance(value, str) else "?"


def trial_provenance(trials: pd.DataFrame) -> str:
    """How many trials trained on each code version, CPU and torch (their provenance.json); each
    trial's own are in the trials table."""
    groups, missing = provenance_counts(trials)
    parts = [f"{commit} on {_known(cpu)} (flags {_known(flags)}; torch {_known(torch)}): {n}"
             for (commit, cpu, flags, torch), n in groups.items()]
    if missing:
        parts.append(f"not recorded (trained before provenance.json): {missing}")
    return "; ".join(parts)


def metadata(results: SweepResults, everything: bool = False) -> list[tuple[str, str]]:
    """(field, value) rows of the metadata page, from sweep.json and the trial files; with
    ``everything``, every other key of sweep.json too."""
    meta, trials = results.meta, results.trials
    per_cell = trials.groupby(["method", "task", "demos"])["seed"].nunique()
    seeds = sorted(int(s) for s in trials["seed"].dropna().unique())
    lo, hi = int(per_cell.min()), int(per_cell.max())
    cadence = trials[["eval_every", "eval_episodes"]].dropna().drop_duplicates()
    cadence_text = "; ".join(f"every {int(e):,} steps, {int(n)} episode{'s' * (int(n) != 1)}"
                             for e, n in cadence.to_numpy()) or "?"
    if any(int(e) != PAPER_EVAL_EVERY or int(n) != PAPER_EVAL_EPISODES for e, n in cadence.to_numpy()):
        cadence_text += f"  (the authors' code: every {PAPER_EVAL_EVERY:,} steps, {PAPER_EVAL_EPISODES} episodes)"
    counts = trials["status"].value_counts()
    launches = meta.get("launches") if isinstance(meta.get("launches"), list) else []
    rows = [
        ("sweep" if results.source == "sweep" else "runs", f"{results.name}   ({results.path})"
                  + (f"; status {meta['status']}" if meta.get("status") else "")
                  + (f"; {len(launches)} launch{'es' * (len(launches) != 1)}" if launches else "")),
        ("description", str(meta.get("description") or "")),
        ("budget", f"{_first(meta, 'budget') or 'not recorded'}: {results.budget:,} online steps per trial "
                   f"(paper: {PAPER_STEPS:,})"
                   + (f". {meta['budget_summary']}" if meta.get("budget_summary") else "")),
        ("budget note", str(meta.get("budget_note") or "")),
        ("seeds per cell", (f"{lo}" if lo == hi else f"{lo} to {hi}") + f" over {len(per_cell)} cells; seeds "
                           f"{', '.join(map(str, seeds))} (paper: {', '.join(map(str, PAPER_SEEDS))})"),
        ("evaluation", cadence_text),
        ("trials", f"{len(trials)}: " + ", ".join(f"{n} {s}" for s, n in counts.items())),
        ("created", str(_first(meta, "created", "started") or "not recorded")),
        ("git commit", str(_first(meta, "git_commit", "commit", "git") or "not recorded")),
        ("trials' code, CPU and torch", trial_provenance(trials)),
        ("wall time", f"sweep {_seconds(_first(meta, 'wall_time', 'wall_time_s'))}; trials' training time summed "
                      f"{_seconds(trials['wall_time'].sum(min_count=1))}"),
        ("hardware", _inline(_first(meta, "hardware") or "not recorded")),
        ("package versions", _inline(_first(meta, "packages", "package_versions", "versions") or "not recorded")),
    ]
    rows = [(k, v) for k, v in rows if v]
    if everything:
        rows += [(k, _inline(v)) for k, v in meta.items() if k not in PAGE_KEYS]
    rows.append(("report built", f"{datetime.now().isoformat(timespec='seconds')} on {platform.node()}"))
    return rows


def problem_trials(results: SweepResults) -> pd.DataFrame:
    bad = results.trials[results.trials["status"] != FINISHED]
    return bad[["trial_id", "label", "task", "demos", "seed", "status", "step", "error"]]


def metadata_page(results: SweepResults) -> Figure:
    fig = Figure(figsize=figures.PAGE)
    what = f"sweep {results.name}" if results.source == "sweep" else results.name
    fig.text(0.04, 0.94, f"A-SILfD benchmark report: {what}", fontsize=18, weight="bold")
    y = 0.89
    warning = budget_warning(results)
    if warning:
        fig.text(0.04, y, "\n".join(textwrap.wrap(warning, 95)), fontsize=14, weight="bold", color="white",
                 va="top", bbox={"facecolor": "#c0392b", "edgecolor": "none", "pad": 8})
        y -= 0.06 + 0.035 * (len(textwrap.wrap(warning, 95)) - 1)
    y -= 0.02
    for name, value in metadata(results):
        lines = textwrap.wrap(value, 125) or [""]
        fig.text(0.04, y, name, fontsize=9, weight="bold", va="top")
        fig.text(0.19, y, "\n".join(lines), fontsize=8.5, va="top", family="monospace")
        y -= 0.0225 * len(lines) + 0.009
    bad = problem_trials(results)
    y -= 0.01
    title = "trials not finished (marked † in Table 1; absent from the statistics)" if len(bad) else \
        "every trial finished"
    fig.text(0.04, y, title, fontsize=10.5, weight="bold", va="top", color="#c0392b" if len(bad) else "0.2")
    y -= 0.035
    for row in list(bad.itertuples())[:LIST_LIMIT]:
        step = "" if pd.isna(row.step) else f" at step {int(row.step):,}"
        error = f": {row.error}" if isinstance(row.error, str) and row.error else ""
        text = textwrap.shorten(f"{row.status:<9} {row.trial_id} ({row.label}, {row.task}, {row.demos}, seed "
                                f"{row.seed}){step}{error}", 150)
        fig.text(0.05, y, text, fontsize=8.5, family="monospace", va="top")
        y -= 0.025
    if len(bad) > LIST_LIMIT:
        fig.text(0.05, y, f"... and {len(bad) - LIST_LIMIT} more: see trials.csv", fontsize=8.5, va="top")
    return fig


# ---------------------------------------------------------------------- the Table 1 page
def table_page(table: pd.DataFrame) -> Figure:
    """Table 1, one block per demo set, sized to fit the page, with the rules printed below."""
    fig = Figure(figsize=figures.PAGE)
    fig.text(0.5, 0.965, "Table 1: evaluated performance / surpass the basic reward (ours beside the paper's)",
             ha="center", fontsize=13, weight="bold")
    demos_sets = ordered(table["demos"], DEMOS_ORDER)
    notes = [SMOOTHING_RULE, PAPER_NOTE, PER_SEED_NOTE] + ([partial_note(table)] if partial_note(table) else [])
    note_lines = [line for n in notes for line in textwrap.wrap(n, 175)]
    bottom = 0.03 + 0.02 * len(note_lines)
    header, gap = 1.8, 0.045  # header row height in row units; space for each block's title
    blocks = [table1_wide(table, demos) for demos in demos_sets]
    units = sum(header + 1 + len(wide) for wide in blocks)
    unit = min(0.036, (0.92 - bottom - gap * len(blocks)) / units)
    fontsize = min(9.0, unit * figures.PAGE[1] * 72 * 0.55)
    basic = table.drop_duplicates("task").set_index("task")["basic_reward"]
    top = 0.92
    for demos, wide in zip(demos_sets, blocks):
        tasks = list(dict.fromkeys(t for t, _ in wide.columns))
        height = unit * (header + 1 + len(wide))
        ax = fig.add_axes((0.03, top - gap - height, 0.94, height))
        ax.set_axis_off()
        ax.set_title(f"demos: {demos}", fontsize=10.5, loc="left", pad=4)
        cells = [["basic reward"] + [f"{basic[t]:.0f}" for t in tasks for _ in (0, 1)]]
        cells += [[label, *map(str, row)] for label, row in zip(wide.index, wide.to_numpy())]
        columns = ["method"] + [f"{t}\n{kind}" for t in tasks for kind in ("ours", "paper")]
        first = 0.18
        widths = [first] + [(1 - first) / (len(columns) - 1)] * (len(columns) - 1)
        tab = ax.table(cellText=cells, colLabels=columns, colWidths=widths, bbox=(0, 0, 1, 1), cellLoc="center")
        tab.auto_set_font_size(False)
        tab.set_fontsize(fontsize)
        for (r, c), cell in tab.get_celld().items():
            cell.set_edgecolor("0.75")
            cell.set_height(header if r == 0 else 1.0)  # relative: the bbox scales rows to fit
            if r == 0:
                cell.set_text_props(weight="bold", fontsize=fontsize * 0.95)
                cell.set_facecolor("#eeeeee")
            elif c > 0 and c % 2 == 0:
                cell.set_text_props(color="0.4")  # the paper's values
            if c == 0:
                cell.set_text_props(ha="left")
                cell.PAD = 0.03
        top -= gap + height
    fig.text(0.03, 0.015, "\n".join(note_lines), fontsize=8, color="0.2", va="bottom")
    return fig


# ---------------------------------------------------------------------- the whole report
def _write_table(report: Report, frame: pd.DataFrame, name: str, markdown: str | None = None) -> None:
    csv, md = report.folder / f"{name}.csv", report.folder / f"{name}.md"
    plain = frame.copy()
    for column in plain.columns:
        if plain[column].map(lambda v: isinstance(v, (dict, list))).any():
            plain[column] = plain[column].map(json.dumps)
    atomic_write_bytes(csv, plain.to_csv(index=False).encode())
    atomic_write_bytes(md, (markdown if markdown is not None else markdown_table(plain)).encode())
    report.files += [csv, md]


def _write_figure(report: Report, pdf: PdfPages, fig: Figure, name: str | None, page: str) -> None:
    pdf.savefig(fig)
    report.pages.append(page)
    if name:
        for ext in ("png", "svg"):
            path = report.folder / f"{name}.{ext}"
            with atomic_output(path) as f:
                fig.savefig(f, dpi=150, format=ext)
            report.files.append(path)


def curve_notes(results: SweepResults, table: pd.DataFrame) -> list[str]:
    seeds = table.loc[table["seeds_with_data"] > 0, "seeds_with_data"]
    notes = [f"Budget {results.budget:,} steps per trial" + (f" (REDUCED: the paper uses {PAPER_STEPS:,})"
                                                              if results.budget < PAPER_STEPS else "")
             + f"; {seeds.min()}" + ("" if seeds.min() == seeds.max() else f" to {seeds.max()}")
             + f" seed{'' if seeds.max() == 1 else 's'} per line; a line is the mean over runs, its band the 95% "
               "Student-t interval of that mean (the tables' interval; none for one run), thin lines each run; "
               "evaluations aligned to the grid step that scheduled them. y-range: the runs' returns within "
               f"{figures.FENCE:g} × max(P90 − P10, basic reward) of their 10th–90th percentile, and the basic "
               "reward; a panel names a run beyond it (clipped) (docs/reports.md)."]
    if not table["complete"].all():
        notes.append("† a line whose trials have not all finished (see the metadata page): its later part may "
                     "average fewer seeds.")
    return notes


REPORT_PDF = "report.pdf"
"""the report's file name in a sweep or run directory, when ``--out`` names none"""
CURVES_FIGURE = "figure4_learning_curves"
TRIALS_TABLE = "trials"
"""the table of every trial the report was drawn from (its .csv and .md in the report's folder)"""


def build_report(results: SweepResults, out: str | Path, reps: int = stats.REPS) -> Report:
    """Write the PDF at ``out`` and its figures and tables into the folder ``out`` without suffix."""
    out = Path(out)
    if out.is_dir():
        out = out / REPORT_PDF
    if out.suffix.lower() != ".pdf":
        out = out.with_suffix(".pdf") if not out.suffix else out.with_name(out.name + ".pdf")
    report = Report(pdf=out, folder=out.with_suffix(""))
    try:
        report.folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise HarnessError(f"cannot create {report.folder}: {e.strerror}; choose another --out") from e
    table = table1(results)
    scores = stats.run_scores(results)
    aggregate = stats.aggregate_table(scores, reps)
    # a method without demos (REDQ) is compared with A-SILfD under every demo set
    improvement = stats.improvement_table(results.by_demo_set(scores), reps)
    by_task = stats.task_table(results.by_demo_set(scores))
    improvement_by_task = stats.improvement_by_task(results.by_demo_set(scores), reps)
    curves, profiles = stats.curve_table(results, reps), stats.profile_table(scores, reps)
    report.table1, report.aggregate, report.improvement = table, aggregate, improvement
    methods = results.trials.drop_duplicates("method")
    colors = figures.method_colors(list(zip(methods["method"], methods["algo"], methods["variant"])))
    notes = curve_notes(results, table)
    stats_notes = [
        f"Scores: {', '.join(f'{k} = {v}' for k, v in stats.SCORES.items())}.",
        f"Finished trials only ({len(scores)} runs). Strata (cells) = task × demo set; {reps} "
        "bootstrap resamples of runs within each stratum; percentile intervals (docs/reports.md). "
        "IQM / mean of a method are over its own cells: compare methods over the same cells.",
    ]
    page_notes = [
        "Per task first: each method's mean score over its runs (in brackets) with the 95% Student-t interval "
        "(none for one run), and P(A-SILfD > Y) from that task's runs alone (bootstrap percentile interval; with "
        "3 runs a side it covers less than 95%). Pooled after: rliable's IQM, mean and P(X > Y) over cells.",
        *stats_notes]
    if results.budget < PAPER_STEPS:
        stats_notes.append(f"REDUCED BUDGET: {results.budget:,} steps per trial (paper: {PAPER_STEPS:,}).")
    # written beside and renamed into place: a failure never leaves a partial PDF
    with atomic_output(out) as file, PdfPages(file, metadata={"Title": f"A-SILfD report: {results.name}",
                                                               "Creator": "harness report"}) as pdf:
        _write_figure(report, pdf, metadata_page(results), None, "metadata")
        if results.configs:
            _write_figure(report, pdf, config_page(results), None, "configuration")
        _write_figure(report, pdf, figures.figure4(results, colors, notes), CURVES_FIGURE, "figure 4")
        _write_figure(report, pdf, table_page(table), None, "table 1")
        for name, page, make in (("figure5_constraint", "figure 5", figures.figure5),
                                 ("figure6_ratio", "figure 6", figures.figure6)):
            fig = make(results, notes)
            if fig is not None:
                _write_figure(report, pdf, fig, name, page)
        _write_figure(report, pdf, figures.stats_figure(aggregate, improvement_by_task, colors, page_notes, by_task),
                      "statistics", "statistics")
        _write_figure(report, pdf, figures.efficiency_figure(curves, profiles, colors, stats_notes[1:]),
                      "sample_efficiency", "sample efficiency")
    report.files.insert(0, out)
    _write_table(report, table, "table1", table1_markdown(table))
    _write_table(report, aggregate, "statistics_aggregate")
    _write_table(report, improvement, "statistics_improvement")
    _write_table(report, by_task, "statistics_by_task")
    _write_table(report, improvement_by_task, "statistics_improvement_by_task")
    _write_table(report, scores, "statistics_scores")
    _write_table(report, curves, "statistics_curves")
    _write_table(report, profiles, "statistics_profiles")
    trials = results.trials.drop(columns=["params"])
    _write_table(report, trials, TRIALS_TABLE)
    if results.configs:
        _write_table(report, config_table(results), "config")
    meta = pd.DataFrame(metadata(results, everything=True), columns=["field", "value"])
    warning = budget_warning(results)
    _write_table(report, meta, "metadata", (f"**{warning}**\n\n" if warning else "") + markdown_table(meta))
    return report
