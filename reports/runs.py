"""Run directories (``harness run --out``) → the same ``SweepResults`` a sweep gives, so that one
run or a handful of them get the sweep's report: curves of whatever they hold, Table 1 and the
statistics where they apply, a metadata page, and a page with each run's configuration.

Each run directory is read as a sweep reads a trial (``load.read_trial``). Its trial id is its
name, or its path below the runs' common folder when two share a name. Runs of one algorithm
whose ``params`` differ are different methods: the differing parameters become the variant
(``A-SILfD [ratio=0.5]``), so only runs of one configuration are averaged as seeds.
"""

from __future__ import annotations

import json
import os
import textwrap
from datetime import datetime
from pathlib import Path
from typing import Any

import pandas as pd
import yaml
from matplotlib.figure import Figure

from harness.core.errors import HarnessError
from harness.core.rundir import named_for
from reports import figures
from reports.load import DEFAULT_VARIANT, SweepResults, evals_frame, read_trial, trials_frame

CONFIG_FILE = "config.yaml"


def is_run_dir(path: Path) -> bool:
    return (Path(path) / CONFIG_FILE).is_file()


def trial_ids(paths: list[Path]) -> list[str]:
    names = [p.name for p in paths]
    if len(set(names)) == len(names):
        return names
    root = Path(os.path.commonpath([p.resolve() for p in paths]))
    return [str(p.resolve().relative_to(root)) for p in paths]


def variants(configs: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Per run: the params in which it differs from other runs of its algorithm, as ``k=v, ...``."""
    out: dict[str, str] = {}
    algos = {tid: (c.get("run") or {}).get("algo") for tid, c in configs.items()}
    for algo in set(algos.values()):
        group = {tid: configs[tid].get("params") or {} for tid, a in algos.items() if a == algo}
        keys = sorted({k for p in group.values() for k in p})
        differing = [k for k in keys if len({json.dumps(p.get(k)) for p in group.values()}) > 1]
        for tid, params in group.items():
            out[tid] = ", ".join(f"{k}={json.dumps(params.get(k))}" for k in differing) or DEFAULT_VARIANT
    return out


def load_runs(paths: list[str | Path]) -> SweepResults:
    """Read run directories; raise ``HarnessError`` for a path that is not one, or when none holds
    an evaluation yet."""
    paths = [Path(p) for p in paths]
    for path in paths:
        if not is_run_dir(path):
            raise HarnessError(f"{path} is neither a sweep nor a run directory (no {CONFIG_FILE} in it)")
    ids = trial_ids(paths)
    if len(set(ids)) != len(ids):
        raise HarnessError("a run directory is given twice")
    configs: dict[str, dict[str, Any]] = {}
    for tid, path in zip(ids, paths):
        try:
            configs[tid] = yaml.safe_load((path / CONFIG_FILE).read_text()) or {}
        except (OSError, yaml.YAMLError) as e:
            raise HarnessError(f"{path / CONFIG_FILE} cannot be read: {e}") from e
    variant = variants(configs)
    rows, evals = [], []
    for tid, path in zip(ids, paths):
        # a name run_id made records the algorithm and task the run started with
        recorded = {**named_for(path.resolve().name), "recorded_in": "its directory name"}
        row, metrics = read_trial(path, {"variant": variant[tid], **recorded})
        row["trial_id"] = tid
        rows.append(row)
        if not metrics.empty:
            evals.append(metrics.assign(trial_id=tid))
    trials = trials_frame(rows)
    name = ids[0] if len(ids) == 1 else f"{len(ids)} runs"
    if not evals:
        why = [f"{path}: {row.get('error') or 'metrics.csv has no rows yet'}" for path, row in zip(paths, rows)]
        raise HarnessError(f"no evaluations to report: {'; '.join(why)}")
    created = min(datetime.fromtimestamp((p / CONFIG_FILE).stat().st_mtime) for p in paths)
    meta = {"name": name, "description": "run directories: " + ", ".join(map(str, paths)),
            "created": created.isoformat(timespec="seconds")}
    folder = paths[0] if len(paths) == 1 else Path(os.path.commonpath([p.resolve() for p in paths]))
    return SweepResults(name, folder, meta, trials, evals_frame(trials, evals), source="runs", configs=configs)


def config_table(results: SweepResults) -> pd.DataFrame:
    """One row per run and key (``run.seed``, ``params.ratio``, ...): every run's full config."""
    rows = [{"trial_id": tid, "key": f"{section}.{k}", "value": json.dumps(v) if isinstance(v, list) else str(v)}
            for tid, config in results.configs.items()
            for section in ("run", "params") for k, v in (config.get(section) or {}).items()]
    return pd.DataFrame(rows, columns=["trial_id", "key", "value"])


def config_page(results: SweepResults) -> Figure:
    """Each run's config: the keys every run shares once, then each run's own values."""
    table = config_table(results)
    per_key = table.groupby("key")["value"].agg(lambda v: v.nunique() == 1 and len(v) == len(results.configs))
    shared = table[table["key"].map(per_key)].drop_duplicates("key")
    own = table[~table["key"].map(per_key)]
    fig = Figure(figsize=figures.PAGE)
    fig.text(0.04, 0.95, "Configuration (config.yaml of each run)", fontsize=15, weight="bold")
    blocks = [("shared by every run" if len(results.configs) > 1 else results.name, shared)]
    blocks += [(tid, own[own["trial_id"] == tid]) for tid in results.configs if len(results.configs) > 1]
    lines: list[tuple[str, bool]] = []
    for title, frame in blocks:
        lines.append((title, True))
        text = "   ".join(f"{k}={v}" for k, v in zip(frame["key"], frame["value"])) or "(nothing of its own)"
        lines += [(line, False) for line in textwrap.wrap(text, 150)]
    size = max(5.0, min(8.5, 0.9 * 0.92 / max(len(lines), 1) * figures.PAGE[1] * 72 / 1.35))
    step = size * 1.35 / (figures.PAGE[1] * 72)
    y = 0.91
    for text, is_title in lines:
        y -= step * (1.6 if is_title else 1.0)
        fig.text(0.04 if is_title else 0.06, y, text, fontsize=size, weight="bold" if is_title else "normal",
                 family=None if is_title else "monospace", va="top")
    return fig
