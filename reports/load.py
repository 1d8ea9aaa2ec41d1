"""A sweep directory (``docs/results.md``) → pandas.

``load_sweep`` returns a ``SweepResults``: the sweep's ``sweep.json`` as a dict, one row per
trial (found on disk or listed in ``sweep.json`` without a directory yet) and one tidy row per
evaluation of every trial. Nothing is dropped silently: a trial that is missing, still running,
failed or unreadable keeps its row with a ``status`` saying so, and the report marks it.

Evaluation steps are aligned across seeds here, once (``grid_step``): the trainer evaluates at
the first episode end after every ``eval_every`` steps, so two seeds' k-th evaluations sit at
different steps (e.g. 2,234 and 2,871). Each evaluation is placed at the grid step that
scheduled it, ``eval_every · floor(step / eval_every)``; the last evaluation of a finished trial
(taken when its budget ran out) is placed at the budget.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from harness.core.errors import HarnessError, shown, suggest
from harness.core.provenance import read_provenance, summary
from harness.core.rundir import (
    CONFIG_FILE,
    METRICS_FILE,
    PROVENANCE_FILE,
    STATUS_FILE,
    SWEEP_FILE,
    TRIAL_FILE,
    TRIALS_DIR,
    read_status,
    recorded_run_keys,
)
from harness.core.tasks import PAPER_EVAL_EVERY, TASKS
from harness.trial.registry import ALGORITHMS, method_order

TASK_ORDER = ("Ant-v5", "HalfCheetah-v5", "Hopper-v5", "Walker2d-v5")  # Table 1's column order
DEMOS_ORDER = ("expert", "mixed", "imperfect")  # Figure 4's row order
# Table 1's row order, then Figure 4's other methods; A-SILfD last. Colours follow this order.
ALGO_ORDER = method_order()
DEFAULT_VARIANT = "default"
NO_DEMOS = "none"
"""the demo set of a method that uses none (REDQ, TD3): it runs once per task and seed"""

# Trial status in the report. A trial is finished when its status.json says so at its budget;
# failed when sweep.json records an error for it; unfinished when it started and has not
# finished (running now, or interrupted); not started when its directory holds no status;
# missing when sweep.json lists it and it has no directory; bad when its metrics cannot be used.
FINISHED, FAILED, UNFINISHED, NOT_STARTED, MISSING = "finished", "failed", "unfinished", "not started", "missing"
BAD = "bad"
"""a trial whose metrics hold a malformed row or a non-finite return: listed, left out"""

RETURN = "eval/return_mean"
PRETRAINED = "pretrain/eval_return"
"""the return of the policy an offline phase produced, before online training (every row repeats it)"""
Q_MEAN = "losses/q_mean"
"""the critics' mean Q on their training batches, averaged over the updates since the last evaluation"""
PROVENANCE_FIELDS = ("commit", "cpu", "cpu_flags", "torch")
"""what a trial's provenance.json says it trained on (its resolved precision is the ``precision`` column)"""
MAX_RETURN = 1e9
"""the largest magnitude of a logged return: 1000 steps of the largest reward a demonstration may
hold; beyond it a value is an error, and would overflow the figures' arithmetic (1e308)"""


@dataclass
class SweepResults:
    name: str
    path: Path
    meta: dict[str, Any]
    """``sweep.json`` (empty when the file is missing)"""
    trials: pd.DataFrame
    """one row per trial: trial_id, algo, task, demos, seed, variant, method, label, status,
    step, steps, precision (of the updates, from config.yaml), commit, cpu, cpu_flags and torch (the code
    version, the CPU, the flags that choose torch's kernels and torch's version of its training, from
    provenance.json: ``harness.core.provenance.summary``; None for a run made before it was recorded),
    eval_every, eval_episodes, evaluations, wall_time, pretrained_return (nan without an offline phase),
    largest_q_mean (the largest logged ``Q_MEAN``; nan when not logged), error, overrides, params"""
    evals: pd.DataFrame
    """one row per evaluation: trial_id, method, label, algo, variant, task, demos, seed,
    step (as logged), x (aligned grid step), return, return_std"""
    source: str = "sweep"
    """'sweep' (a sweep directory) or 'runs' (run directories: ``reports.runs``)"""
    configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    """trial id → its config.yaml (``run`` and ``params``); filled for run directories"""

    @property
    def demo_sets(self) -> list[str]:
        """The sweep's demo sets, 'none' left out unless it is the only one."""
        sets = ordered(set(self.trials["demos"]) - {NO_DEMOS}, DEMOS_ORDER)
        return sets or [NO_DEMOS]

    def by_demo_set(self, frame: pd.DataFrame) -> pd.DataFrame:
        """``frame`` (trials or evals) with the rows of methods that use no demos repeated under
        every demo set, so REDQ sits beside A-SILfD in each row of Figure 4 and block of Table 1."""
        frame = frame[frame["task"].isin(TASKS)]  # a listed trial of unknown task is only in the trial list
        if self.demo_sets == [NO_DEMOS]:
            return frame
        none = frame[frame["demos"] == NO_DEMOS]
        return pd.concat([frame[frame["demos"] != NO_DEMOS], *(none.assign(demos=d) for d in self.demo_sets)],
                         ignore_index=True)

    @property
    def budget(self) -> int:
        steps = self.meta.get("steps")
        if isinstance(steps, (int, float)) and steps > 0:
            return int(steps)
        return int(self.trials["steps"].max()) if self.trials["steps"].notna().any() else 0


def method_key(algo: str, variant: str) -> str:
    return algo if variant == DEFAULT_VARIANT else f"{algo} [{variant}]"


def method_label(algo: str, variant: str) -> str:
    name = ALGORITHMS[algo].label if algo in ALGORITHMS else algo
    return name if variant == DEFAULT_VARIANT else f"{name} [{variant}]"


def method_sort_key(algo: str, variant: str) -> tuple:
    rank = ALGO_ORDER.index(algo) if algo in ALGO_ORDER else len(ALGO_ORDER)
    return (rank, algo, variant != DEFAULT_VARIANT, variant)


def ordered(values, order: tuple[str, ...]) -> list[str]:
    """``values`` (unique) in ``order`` first, then the rest alphabetically."""
    values = set(values)
    return [v for v in order if v in values] + sorted(values - set(order))


def grid_step(step: int, eval_every: int, budget: int, last_of_finished: bool) -> int:
    """The evaluation grid step a logged evaluation belongs to (see the module docstring)."""
    if last_of_finished or step >= budget:
        return int(budget)
    return int(eval_every * (step // eval_every))


# ---------------------------------------------------------------------- locating a sweep
def resolve_sweep(sweep: str | Path, storage: str | Path = "results") -> Path:
    """A sweep name under ``storage``, or a path to a sweep directory."""
    def is_sweep(path: Path) -> bool:
        return path.is_dir() and ((path / SWEEP_FILE).exists() or (path / TRIALS_DIR).is_dir())

    given, candidate = Path(sweep), Path(storage) / str(sweep)
    for path in (given, candidate):
        if is_sweep(path):
            return path
    for path in (given, candidate):
        if path.is_dir():
            empty = "it is empty: " if not any(path.iterdir()) else ""
            raise HarnessError(f"{path} is neither a sweep directory nor a run directory ({empty}no sweep.json, "
                               f"trials/ or {CONFIG_FILE} in it)")
    storage = Path(storage)
    known = sorted(p.name for p in storage.iterdir()
                   if p.is_dir() and (p / SWEEP_FILE).exists()) if storage.is_dir() else []
    if not known:
        raise HarnessError(f"unknown sweep {str(sweep)!r}: no such directory, and no sweeps under "
                           f"{storage}/ (run `harness sweep NAME` first, or pass --storage or a path)")
    raise HarnessError(f"unknown sweep {str(sweep)!r} under {storage}/.{suggest(str(sweep), known)}")


# ---------------------------------------------------------------------- reading files
def _read_json(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text())
    if not isinstance(data, dict):
        raise ValueError(f"{path.name} holds a {type(data).__name__}, not an object")
    return data


def _listed_trials(meta: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """sweep.json's trial list (entries may be ids or objects) by trial id."""
    out: dict[str, dict[str, Any]] = {}
    for entry in meta.get("trials") or []:
        if isinstance(entry, str):
            out[entry] = {"trial_id": entry}
        elif isinstance(entry, dict) and entry.get("trial_id") is not None:
            out[str(entry["trial_id"])] = entry
    return out


def read_trial(trial_dir: Path, listed: dict[str, Any]) -> tuple[dict[str, Any], pd.DataFrame]:
    """One trial directory → its row and its metrics (empty when it has none yet)."""
    row: dict[str, Any] = {"trial_id": trial_dir.name, **{k: listed.get(k) for k in (
        "algo", "task", "demos", "seed", "variant", "overrides", "steps")}}
    errors = []
    try:
        if (trial_dir / TRIAL_FILE).exists():
            row.update({k: v for k, v in _read_json(trial_dir / TRIAL_FILE).items() if v is not None})
    except (OSError, ValueError) as e:
        errors.append(f"{TRIAL_FILE} unreadable ({e})")
    run: dict[str, Any] = {}
    try:
        config = yaml.safe_load((trial_dir / CONFIG_FILE).read_text()) if (trial_dir / CONFIG_FILE).exists() else {}
        run, row["params"] = dict(config.get("run") or {}), dict(config.get("params") or {})
    except (OSError, yaml.YAMLError, AttributeError) as e:
        errors.append(f"{CONFIG_FILE} unreadable ({e})")
    for key in ("algo", "task", "demos", "seed", "steps"):
        if row.get(key) is None:
            row[key] = run.get(key)
    row["precision"] = recorded_run_keys(run)["precision"] if run else None
    try:
        segments = read_provenance(trial_dir)
    except (OSError, HarnessError) as e:
        segments = []
        errors.append(f"{PROVENANCE_FILE} unreadable ({e})")
    row.update(provenance_fields(segments))
    row["eval_every"] = run.get("eval_every")
    row["eval_episodes"] = run.get("eval_episodes")
    status: dict[str, Any] = {}
    try:
        if (trial_dir / STATUS_FILE).exists():
            status = read_status(trial_dir)  # type- and range-checked
    except (OSError, HarnessError) as e:
        errors.append(f"{STATUS_FILE} unreadable ({e})")
    row["step"] = status.get("step")
    steps = row.get("steps")
    if status.get("status") == FINISHED and (not isinstance(steps, int) or int(status.get("step", 0)) >= steps):
        row["status"] = FINISHED
    elif listed.get("status") == FAILED:
        row["status"] = FAILED
    else:
        row["status"] = UNFINISHED if status else NOT_STARTED
    error = listed.get("error") if row["status"] != FINISHED else None
    if error:
        errors.append(str(error))
    # config.yaml can be edited; what the harness recorded elsewhere when the trial started wins
    recorded_in = TRIAL_FILE if (trial_dir / TRIAL_FILE).exists() else listed.get("recorded_in", SWEEP_FILE)
    edited = [f"{CONFIG_FILE} says {key} {shown(run[key])}, but the run started as {shown(row[key])} "
              f"({recorded_in} says so): was {CONFIG_FILE} edited?"
              for key in ("algo", "task") if run.get(key) is not None and row.get(key) != run[key]]
    metrics = pd.DataFrame()
    try:
        metrics = read_metrics(trial_dir / METRICS_FILE)
    except OSError as e:
        errors.append(f"{METRICS_FILE} unreadable ({e.strerror or e})")
    except ValueError as e:  # the trial is reported as bad and left out, never half-read
        errors.append(f"{METRICS_FILE}: {e}")
        row["status"] = BAD
    if edited:
        errors += edited
        row["status"] = BAD
        metrics = pd.DataFrame()
    if errors:
        row["error"] = "; ".join(errors)
        if row["status"] in (UNFINISHED, NOT_STARTED) and any("unreadable" in e for e in errors):
            row["status"] = "unreadable"
    row["evaluations"] = len(metrics)
    row["wall_time"] = float(metrics["charts/wall_time"].iloc[-1]) if "charts/wall_time" in metrics else math.nan
    row["pretrained_return"] = float(metrics[PRETRAINED].iloc[0]) if PRETRAINED in metrics else math.nan
    row["largest_q_mean"] = float(metrics[Q_MEAN].max()) if Q_MEAN in metrics else math.nan
    if row["step"] is None and not metrics.empty:
        row["step"] = int(metrics["step"].iloc[-1])
    return row, metrics


def read_metrics(path: Path) -> pd.DataFrame:
    """``metrics.csv`` as numbers (empty when missing or without rows). A file that cannot be
    used raises ``ValueError`` naming its first bad line: bytes that are not UTF-8 text, a step
    that is not a whole number ≥ 0, or a return that is not finite or beyond ``MAX_RETURN``."""
    if not path.exists():
        return pd.DataFrame()
    data = path.read_bytes()
    newline = "\n"
    try:
        text = data.decode()
    except UnicodeDecodeError as e:
        raise ValueError(f"line {data.count(newline.encode(), 0, e.start) + 1} is not UTF-8 text") from None
    if "\0" in text:
        line = text.count(newline, 0, text.index("\0")) + 1
        raise ValueError(f"line {line} holds binary data (a NUL byte)")
    try:  # blank lines kept, so that row i is line i + 2
        raw = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False, skip_blank_lines=False)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()
    except pd.errors.ParserError as e:
        raise ValueError(f"cannot be parsed ({e})") from None
    if raw.empty or not {"step", RETURN} <= set(raw.columns):
        return pd.DataFrame()
    metrics = raw.apply(lambda column: pd.to_numeric(column, errors="coerce"))
    step = metrics["step"]
    bad = ~(step.notna() & (step >= 0) & (step == step.round()))
    if bad.any():
        i = int(bad.to_numpy().argmax())
        raise ValueError(f"line {i + 2} has no valid step ({_cell(raw['step'].iloc[i])})")
    for column in (RETURN, "eval/return_std"):
        if column not in metrics:
            continue
        values = metrics[column]
        bad = ~(values.abs() <= MAX_RETURN)  # NaN too
        if column != RETURN:
            bad &= values.notna()  # a return's std may be missing
        if bad.any():
            i = int(bad.to_numpy().argmax())
            beyond = f", beyond ±{MAX_RETURN:g}" if math.isfinite(values.iloc[i]) else ""
            raise ValueError(f"line {i + 2}: {column} is {_cell(raw[column].iloc[i])} at step "
                             f"{int(step.iloc[i])}{beyond}")
    return metrics


def _cell(text: str) -> str:
    """A CSV cell as an error message quotes it."""
    return "empty" if not text else text if len(text) <= 40 else text[:37] + "..."


def load_sweep(path: str | Path) -> SweepResults:
    """Read a sweep directory; raise ``HarnessError`` when it holds no evaluation at all."""
    path = Path(path)
    meta: dict[str, Any] = {}
    if (path / SWEEP_FILE).exists():
        try:
            meta = _read_json(path / SWEEP_FILE)
        except (OSError, ValueError) as e:
            raise HarnessError(f"{path / SWEEP_FILE} cannot be read: {e}") from e
    name = str(meta.get("name") or path.name)
    listed = _listed_trials(meta)
    trial_dirs = sorted(p for p in (path / TRIALS_DIR).iterdir() if p.is_dir()) if (path / TRIALS_DIR).is_dir() else []
    rows, evals = [], []
    for trial_dir in trial_dirs:
        row, metrics = read_trial(trial_dir, listed.get(trial_dir.name, {}))
        rows.append(row)
        if not metrics.empty:
            evals.append(metrics.assign(trial_id=row["trial_id"]))
    found = {r["trial_id"] for r in rows}
    for trial_id, entry in listed.items():
        if trial_id not in found:
            rows.append({**{k: entry.get(k) for k in ("algo", "task", "demos", "seed", "variant", "overrides",
                                                      "steps", "error")},
                         "trial_id": trial_id, "status": MISSING, "evaluations": 0})
    if not rows:
        raise HarnessError(f"sweep {name!r} at {path} is empty: it has no trials yet")
    trials = trials_frame(rows)
    if not evals:
        counts = trials["status"].value_counts().to_dict()
        bad = trials[trials["status"] == BAD]
        first = f"; {bad['trial_id'].iloc[0]}: {bad['error'].iloc[0]}" if len(bad) else ""
        raise HarnessError(f"sweep {name!r} at {path} has no evaluations yet "
                           f"({len(trials)} trials: {', '.join(f'{n} {s}' for s, n in counts.items())}{first})")
    return SweepResults(name, path, meta, trials, evals_frame(trials, evals))


def provenance_fields(segments: list[dict[str, Any]]) -> dict[str, str | None]:
    """A run's ``PROVENANCE_FIELDS`` from its provenance.json segments (None where unrecorded)."""
    return {name: summary(segments, name) or None for name in PROVENANCE_FIELDS}


UNRECORDED = "trained before runs recorded it"
"""what a run without provenance.json is said to have done"""


def split_by_provenance(frame: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """The rows whose provenance.json names their code, and how many were made before runs wrote one."""
    recorded = frame.dropna(subset=["commit"])
    return recorded, len(frame) - len(recorded)


def provenance_counts(trials: pd.DataFrame) -> tuple[pd.Series, int]:
    """How many of ``trials`` trained on each (commit, cpu, cpu_flags, torch), and how many recorded none."""
    recorded, missing = split_by_provenance(trials)
    return recorded.groupby(list(PROVENANCE_FIELDS), dropna=False).size(), missing


def trials_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    columns = ["trial_id", "algo", "task", "demos", "seed", "variant", "status", "step", "steps", "precision",
               *PROVENANCE_FIELDS, "eval_every", "eval_episodes", "evaluations", "wall_time", "pretrained_return",
               "largest_q_mean", "error", "overrides", "params"]
    trials = pd.DataFrame([{k: r.get(k) for k in columns} for r in rows], columns=columns)
    trials["variant"] = trials["variant"].fillna(DEFAULT_VARIANT).astype(str)
    trials["algo"] = trials["algo"].fillna("?").astype(str)
    trials["task"] = trials["task"].fillna("?").astype(str)
    trials["demos"] = trials["demos"].fillna("?").astype(str)
    trials["overrides"] = [o if isinstance(o, dict) else {} for o in trials["overrides"]]
    trials["params"] = [p if isinstance(p, dict) else {} for p in trials["params"]]
    for column in ("seed", "step", "steps", "eval_every", "eval_episodes", "evaluations"):
        trials[column] = pd.to_numeric(trials[column], errors="coerce").astype("Int64")
    for column in ("wall_time", "pretrained_return", "largest_q_mean"):
        trials[column] = pd.to_numeric(trials[column], errors="coerce")
    trials["method"] = [method_key(a, v) for a, v in zip(trials["algo"], trials["variant"])]
    trials["label"] = [method_label(a, v) for a, v in zip(trials["algo"], trials["variant"])]
    unknown = sorted(set(trials["task"]) - set(TASKS) - {"?"})
    if unknown:
        raise HarnessError(f"trials of unknown task {unknown[0]!r}.{suggest(unknown[0], list(TASKS))}")
    return trials.sort_values(["task", "demos", "method", "seed", "trial_id"], ignore_index=True)


def evals_frame(trials: pd.DataFrame, evals: list[pd.DataFrame]) -> pd.DataFrame:
    frame = pd.concat(evals, ignore_index=True)
    keys = ["trial_id", "method", "label", "algo", "variant", "task", "demos", "seed", "status", "steps", "eval_every"]
    frame = frame.merge(trials[keys], on="trial_id", how="left")
    frame = frame.rename(columns={RETURN: "return", "eval/return_std": "return_std"})
    if "return_std" not in frame:
        frame["return_std"] = math.nan
    frame["step"] = frame["step"].astype(int)
    is_last = frame["step"] == frame.groupby("trial_id")["step"].transform("max")
    budget = frame["steps"].fillna(frame.groupby("trial_id")["step"].transform("max")).astype(int)
    eval_every = frame["eval_every"].fillna(PAPER_EVAL_EVERY).astype(int)
    frame["x"] = [grid_step(s, e, b, last and status == FINISHED) for s, e, b, last, status in
                  zip(frame["step"], eval_every, budget, is_last, frame["status"])]
    columns = ["trial_id", "method", "label", "algo", "variant", "task", "demos", "seed", "step", "x",
               "return", "return_std"]
    return frame[columns].sort_values(["trial_id", "step"], ignore_index=True)
