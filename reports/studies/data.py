"""The runs under an evidence root, loaded once for every study that reads them.

Run directories are any folder holding ``config.yaml`` and ``metrics.csv``, as ``harness run``
and every sweep trial write them; only those whose ``status.json`` says finished count. A sweep
folder (``sweep.json`` and ``trials/``) is read with ``reports.load.load_sweep``. Runs of the paper
authors' own code are CSVs with the columns run, seed, step, eval_return.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from harness.core.errors import HarnessError
from harness.core.provenance import read_provenance
from harness.core.rundir import CONFIG_FILE, METRICS_FILE, read_status, recorded_run_keys
from reports.load import PRETRAINED, PROVENANCE_FIELDS, RETURN, SweepResults, load_sweep, provenance_fields
from reports.studies.study import Source, Study

OPTIONAL_COLUMNS = {"pretrained": PRETRAINED, "insertions": "buffer/insertions", "size_e": "buffer/size_e"}
"""metrics a run may log (nan where it does not): A-SILfD's B_e admissions so far and its size"""
RUN_COLUMNS = ["run", "source", "algo", "task", "method", "demos", "seed", "precision", "hidden", "budget",
               "compiled", *PROVENANCE_FIELDS, "step", "return", *OPTIONAL_COLUMNS]
AUTHORS_COLUMNS = ("run", "seed", "step", "eval_return")
"""the columns of a CSV of runs of the authors' code"""
AUTHORS_CODE = {"algo": "asilfd", "task": "Hopper-v5", "demos": "expert", "precision": "fp32", "hidden": "256×256"}
"""what every run of the authors' code in the evidence is: their shipped Hopper configuration, on
the paper's expert file, in float32 (the reference README's provenance)"""


def read_run(run_dir: Path) -> pd.DataFrame:
    """One run directory → one row per evaluation, with the run's identity in every row; its
    method is the directory's name before its task (``dac_abs_terminal_Hopper-v5_expert_s10`` →
    ``dac_abs_terminal``), so a variant run with ``--set`` gets its own row."""
    config = yaml.safe_load((run_dir / CONFIG_FILE).read_text())
    run, params = config["run"], config["params"]
    metrics = pd.read_csv(run_dir / METRICS_FILE)
    hidden = "×".join(map(str, params.get("hidden", [])))
    return pd.DataFrame({
        "run": run_dir.name, "source": "ours", "algo": run["algo"], "task": run["task"],
        "method": run_dir.name.split(f"_{run['task']}_")[0],
        "demos": run["demos"], "seed": int(run["seed"]), "precision": recorded_run_keys(run)["precision"],
        "hidden": hidden, "budget": int(run["steps"]), "compiled": bool(run.get("compile", False)),
        **provenance_fields(read_provenance(run_dir)),
        "step": metrics["step"].astype(int), "return": metrics[RETURN].astype(float),
        **{name: metrics[column].astype(float) if column in metrics else np.nan
           for name, column in OPTIONAL_COLUMNS.items()},
    })


def load_runs(folder: Path) -> pd.DataFrame:
    """Every run directory under ``folder`` whose ``status.json`` says finished (a committed copy
    keeps it beside ``config.yaml`` and ``metrics.csv``)."""
    frames = []
    for config in sorted(folder.rglob(CONFIG_FILE)):
        run_dir = config.parent
        if (run_dir / METRICS_FILE).is_file() and read_status(run_dir)["status"] == "finished":
            frames.append(read_run(run_dir))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=RUN_COLUMNS)


def select(frame: pd.DataFrame, where: dict, study: Study, key: str) -> pd.DataFrame:
    """The rows whose columns hold the values ``where`` names (a list: any of them); ``key`` says
    where the study declared it, for the message about a column that does not exist."""
    keep = pd.Series(True, index=frame.index)
    for column, allowed in where.items():
        if column not in frame.columns:
            raise study.error(f"{key}: where", f"no column {column!r} (columns: {', '.join(map(str, frame.columns))})")
        keep &= frame[column].isin(allowed if isinstance(allowed, list) else [allowed])
    return frame[keep]


@dataclass
class Evidence:
    """An evidence root; each folder is read once, whichever studies read it."""

    root: Path
    _runs: dict[str, pd.DataFrame] = field(default_factory=dict)
    _sweeps: dict[str, SweepResults | None] = field(default_factory=dict)
    _references: dict[tuple[str, ...], pd.DataFrame] = field(default_factory=dict)

    def runs(self, folder: str) -> pd.DataFrame:
        if folder not in self._runs:
            self._runs[folder] = load_runs(self.root / folder)
        return self._runs[folder]

    def select(self, source: Source, study: Study, key: str) -> pd.DataFrame:
        chosen = select(self.runs(source.folder), source.where, study, key)
        return chosen.assign(method=source.method) if source.method else chosen

    def gather(self, sources: Sequence[Source], study: Study, key: str = "runs") -> pd.DataFrame:
        frames = [self.select(s, study, f"{key}[{i}]") for i, s in enumerate(sources)]
        frames = [f for f in frames if not f.empty] or frames[:1]
        return pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]

    def sweep(self, folder: str) -> SweepResults | None:
        """The sweep in ``folder``; None when there is none, or none of its trials has evaluated yet."""
        if folder not in self._sweeps:
            path = self.root / folder
            try:
                self._sweeps[folder] = load_sweep(path) if path.is_dir() else None
            except HarnessError:
                self._sweeps[folder] = None  # committed but no evaluation yet
        return self._sweeps[folder]

    def reference(self, folders: Sequence[str], study: Study) -> pd.DataFrame:
        """Runs of the authors' code: every CSV in ``folders``, each row's file in ``origin``."""
        if tuple(folders) not in self._references:
            self._references[tuple(folders)] = self.read_reference(folders, study)
        return self._references[tuple(folders)]

    def read_reference(self, folders: Sequence[str], study: Study) -> pd.DataFrame:
        files = [f for folder in folders for f in sorted((self.root / folder).glob("*.csv"))]
        if not files:
            raise study.error("theirs", f"no CSV of runs in {', '.join(folders)}")
        frames = [pd.read_csv(f).assign(origin=f.relative_to(self.root).as_posix()) for f in files]
        missing = [str(f) for f, frame in zip(files, frames) if not set(AUTHORS_COLUMNS) <= set(frame)]
        if missing:
            raise study.error("theirs", f"{missing[0]}: expected the columns {', '.join(AUTHORS_COLUMNS)}")
        names = [set(frame["run"]) for frame in frames]
        if sum(map(len, names)) != len(set().union(*names)):
            raise study.error("theirs", f"two of {[str(f) for f in files]} name the same run")
        ref = pd.concat(frames, ignore_index=True)
        return pd.DataFrame({"run": ref["run"], "source": "authors", **AUTHORS_CODE, "seed": ref["seed"],
                             "budget": ref.groupby("run")["step"].transform("max"),
                             "step": ref["step"].astype(int), "return": ref["eval_return"].astype(float),
                             "origin": ref["origin"]})[["run", "source", "algo", "task", "demos", "seed",
                                                        "precision", "hidden", "budget", "step", "return",
                                                        "origin"]]
