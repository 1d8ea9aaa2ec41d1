"""MLflow tracking of sweeps: one parent run per sweep, one nested run per trial.

Layout in the tracking store (default: SQLite at ``<sweep dir>/mlflow.db``, artifacts in
``<sweep dir>/mlartifacts/``; ``$MLFLOW_TRACKING_URI`` points it at a tracking server instead):

- experiment: the sweep's name;
- parent run ``<sweep name>``: tags ``sweep``, ``budget``, ``reduced``, ``git_commit``;
- a nested run per trial, named by its trial id: params = the flattened ``config.yaml``
  (``run.steps``, ``params.ratio``, ...); one metric step per evaluation row of ``metrics.csv``
  (the same keys: ``eval/return_mean``, ``losses/critic``, ...; the step is the environment step);
  tags ``sweep``, ``trial_id``, ``algo``, ``task``, ``demos``, ``seed``, ``variant``, ``budget``,
  ``git_commit``; artifacts ``config.yaml`` and the final ``actor.pt``.

A trial keeps its run id in ``<trial dir>/mlflow_run.json``. A retried or resumed trial reopens
that run (or, if it died before writing the file, finds it by its tags), and since the trainer
replays from its checkpoint, rows already in MLflow come again: ``log_row`` skips every step at
or below the last one MLflow holds, so no run and no metric step is ever logged twice.

Tracking is a view of the run directories, never a reason for training to stop: an unreadable
``mlflow_run.json``, a run or a whole store that is gone (a deleted ``mlflow.db``), or a store
that fails while a trial trains is one warning; the trial gets a new run (which is given the rows
``metrics.csv`` holds) or goes on untracked. The sweep's own parent run likewise.

MLflow is imported only inside these functions: ``harness run`` and the sweep's schema never
pay for it.
"""

from __future__ import annotations

import json
import logging
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from harness.core import validate
from harness.core.files import atomic_write_bytes
from harness.core.rundir import ACTOR_FILE, CONFIG_FILE, METRICS_FILE, MetricsLog
from harness.trial.config import read_yaml

RUN_FILE = "mlflow_run.json"
DB_FILE = "mlflow.db"
ARTIFACTS_DIR = "mlartifacts"
PROGRESS_KEY = "eval/return_mean"  # logged in every row: its history says which steps MLflow has
T = TypeVar("T")


def git_commit() -> str | None:
    """The checkout's commit (``-dirty`` with uncommitted changes), for run tags; None outside git."""
    root = Path(__file__).resolve().parents[2]  # the checkout
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if dirty else commit


def tracking_uri(sweep_dir: Path) -> str:
    """``$MLFLOW_TRACKING_URI``, else SQLite in the sweep directory."""
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{(Path(sweep_dir) / DB_FILE).resolve()}"


def ui_command(uri: str) -> str:
    return f"mlflow ui --backend-store-uri {uri}" if uri.startswith("sqlite:") else f"open {uri}"


def _retry(call: Callable[[], T], attempts: int = 8) -> T:
    """SQLite allows one writer at a time: trials that log at the same moment wait and retry."""
    for attempt in range(attempts):
        try:
            return call()
        except Exception as e:  # noqa: BLE001 - MlflowException wraps the sqlite error
            if "locked" not in str(e).lower() or attempt == attempts - 1:
                raise
            time.sleep(0.2 * 2**attempt)
    raise AssertionError("unreachable")


def _number(text: Any) -> float | int | None:
    """A ``metrics.csv`` cell as a number (``step`` as an int); None for a blank or a word."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return int(value) if value.is_integer() and "." not in str(text) and "e" not in str(text).lower() else value


def _client(uri: str):
    from mlflow.tracking import MlflowClient

    logging.getLogger("mlflow").setLevel(logging.WARNING)  # not "Creating initial MLflow database tables"
    return MlflowClient(tracking_uri=uri)


# ---------------------------------------------------------------------- the sweep (driver side)
def start_sweep_run(sweep_dir: Path, name: str, tags: dict[str, str],
                    previous: dict[str, str] | None) -> dict[str, str]:
    """The sweep's experiment and parent run (reopened when ``previous`` names one that exists).
    Returns what trials need: ``uri``, ``experiment_id``, ``parent_run_id``."""
    uri = tracking_uri(sweep_dir)
    client = _client(uri)
    if previous and previous.get("uri") == uri:
        try:
            client.update_run(previous["parent_run_id"], status="RUNNING")
            return dict(previous)
        except Exception:  # noqa: BLE001 - the store was replaced: start a new parent
            pass
    experiment_id = open_experiment(uri, name, sweep_dir)
    parent = client.create_run(experiment_id, run_name=name, tags={**tags, "mlflow.runName": name})
    return {"uri": uri, "experiment_id": experiment_id, "parent_run_id": parent.info.run_id}


def open_experiment(uri: str, name: str, store_dir: Path) -> str:
    """The id of experiment ``name``, created (artifacts in ``store_dir/mlartifacts`` for a
    SQLite store) where it does not exist."""
    client = _client(uri)
    experiment = client.get_experiment_by_name(name)
    if experiment is not None:
        return experiment.experiment_id
    if uri.startswith("sqlite:"):
        artifacts = (Path(store_dir) / ARTIFACTS_DIR).resolve().as_uri()
        return _retry(lambda: client.create_experiment(name, artifact_location=artifacts))
    return _retry(lambda: client.create_experiment(name))


def end_sweep_run(info: dict[str, str], status: str) -> None:
    """``status``: FINISHED (every trial finished), FAILED (some failed) or KILLED (interrupted)."""
    _retry(lambda: _client(info["uri"]).set_terminated(info["parent_run_id"], status))


# ---------------------------------------------------------------------- one trial (worker side)
def flatten(config: dict[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = json.dumps(value) if isinstance(value, (list, tuple)) else str(value)
    return out


def warn(message: str) -> None:
    """One line on stderr (a trial's reaches the driver's console through Ray)."""
    print(f"warning: {' '.join(message.split())}", file=sys.stderr, flush=True)


def first_line(error: BaseException) -> str:
    """An error's message in one short line (SQLAlchemy's first line can be a note about itself)."""
    lines = [line for line in str(error).strip().splitlines() if line and not line.startswith("(raised as")]
    return (lines or [type(error).__name__])[0][:300]


def open_tracker(info: dict[str, str], run_dir: Path, tags: dict[str, str]) -> TrialTracker | None:
    """The trial's ``TrialTracker``, or None, with one warning, where MLflow cannot be reached or
    written: tracking is a view of the run directory, and training goes on without it."""
    try:
        return TrialTracker(info, run_dir, tags)
    except Exception as e:  # noqa: BLE001 - whatever the store's failure, the run's files hold the data
        warn(f"MLflow tracking of {tags.get('trial_id', run_dir)} is off ({first_line(e)}); the run trains on "
             f"and {Path(run_dir) / METRICS_FILE} keeps every row")
        return None


class TrialTracker:
    """The MLflow run of one trial, created once and continued by every retry and resume.
    ``info`` without a ``parent_run_id`` tracks a run of its own (``harness run --track``).

    A run that cannot be continued (``mlflow_run.json`` unreadable, its run gone from the store,
    e.g. a deleted ``mlflow.db``) is replaced by a new one, with one warning, which gets the rows
    ``metrics.csv`` already holds. After a failure while training, the tracker warns once and
    logs nothing more: the training never stops for its view."""

    def __init__(self, info: dict[str, str], run_dir: Path, tags: dict[str, str]):
        from mlflow.entities import Param

        self.client = _client(info["uri"])
        self.run_dir = Path(run_dir)
        self.trial_id = tags["trial_id"]
        self.broken = False
        self.run_id, recorded = self._existing_run(info, tags["trial_id"])
        if self.run_id is None:
            all_tags = {**tags, "mlflow.runName": tags["trial_id"]}
            if info.get("parent_run_id"):
                all_tags["mlflow.parentRunId"] = info["parent_run_id"]
            if tags.get("git_commit"):
                all_tags["mlflow.source.git.commit"] = tags["git_commit"]
            run = _retry(lambda: self.client.create_run(info["experiment_id"], run_name=tags["trial_id"],
                                                        tags=all_tags))
            self.run_id = run.info.run_id
            params = [Param(k, v[:6000]) for k, v in flatten(read_yaml(self.run_dir / CONFIG_FILE)).items()]
            for i in range(0, len(params), 100):  # MLflow takes at most 100 params a batch
                _retry(lambda chunk=params[i:i + 100]: self.client.log_batch(self.run_id, params=chunk))
        else:
            _retry(lambda: self.client.update_run(self.run_id, status="RUNNING"))
        if not recorded:  # new, or found by its tags: the next resume finds it by the file
            atomic_write_bytes(self.run_dir / RUN_FILE, json.dumps(
                {"run_id": self.run_id, "uri": info["uri"], "experiment_id": info["experiment_id"]}).encode())
        history = _retry(lambda: self.client.get_metric_history(self.run_id, PROGRESS_KEY))
        self.last_step = max((m.step for m in history), default=-1)
        """the last environment step MLflow holds a row for: replayed rows up to it are skipped"""
        # Rows metrics.csv holds that MLflow lacks: all of them for a new run of a run directory
        # that has some (its earlier run was lost), the ones logged while tracking was down else.
        for row in MetricsLog(self.run_dir / METRICS_FILE).read():
            self._log({k: _number(v) for k, v in row.items() if _number(v) is not None})

    def _existing_run(self, info: dict[str, str], trial_id: str) -> tuple[str | None, bool]:
        """The trial's MLflow run id (None: it has none yet), and whether ``mlflow_run.json``
        names it."""
        path = self.run_dir / RUN_FILE
        if path.exists():
            try:
                stored = validate.mapping(json.loads(path.read_text()), str(path))
                run_id = stored["run_id"]
                if not isinstance(run_id, str):
                    raise TypeError(f"run_id {run_id!r} is not a run id")
            except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, validate.CorruptFile) as e:
                warn(f"{path} cannot be read ({first_line(e)}); the trial's MLflow run is looked up by its tags")
            else:
                if stored.get("uri") == info["uri"]:
                    try:
                        _retry(lambda: self.client.get_run(run_id))
                        return run_id, True
                    except Exception as e:  # noqa: BLE001 - MlflowException: RESOURCE_DOES_NOT_EXIST
                        warn(f"MLflow run {run_id} of {path} is not in {info['uri']} ({first_line(e)}); "
                             "the trial is logged to a new run")
        # Died between creating the run and writing the file: find the run by its tags.
        query = f"tags.trial_id = '{trial_id}'"
        if info.get("parent_run_id"):
            query += f" and tags.`mlflow.parentRunId` = '{info['parent_run_id']}'"
        runs = _retry(lambda: self.client.search_runs([info["experiment_id"]], filter_string=query))
        return (runs[0].info.run_id if runs else None), False

    def _guarded(self, what: str, call: Callable[[], T]) -> T | None:
        """``call``, or (after a failure, with one warning) nothing from then on."""
        if self.broken:
            return None
        try:
            return call()
        except Exception as e:  # noqa: BLE001 - the store's failure must not end the training
            self.broken = True
            warn(f"MLflow tracking of {self.trial_id} stopped ({what}: {first_line(e)}); the run trains on and "
                 f"{self.run_dir / METRICS_FILE} keeps every row")
            return None

    def log_row(self, row: dict[str, Any]) -> bool:
        """One evaluation row as one metric step; False when MLflow already has it (a replay)
        or tracking has stopped."""
        return bool(self._guarded("logging a row", lambda: self._log(row)))

    def _log(self, row: dict[str, Any]) -> bool:
        from mlflow.entities import Metric

        step = int(row["step"])
        if step <= self.last_step:
            return False
        stamp = int(time.time() * 1000)
        metrics = [Metric(k, float(v), stamp, step) for k, v in row.items()
                   if k != "step" and isinstance(v, (int, float)) and not isinstance(v, bool)]
        metrics = [m for m in metrics if not math.isinf(m.value)]
        for i in range(0, len(metrics), 1000):
            _retry(lambda chunk=metrics[i:i + 1000]: self.client.log_batch(self.run_id, metrics=chunk))
        self.last_step = step
        return True

    def finish(self) -> None:
        def finish() -> None:
            for name in (CONFIG_FILE, ACTOR_FILE):
                if (self.run_dir / name).exists():
                    _retry(lambda n=name: self.client.log_artifact(self.run_id, str(self.run_dir / n)))
            _retry(lambda: self.client.set_terminated(self.run_id, "FINISHED"))

        self._guarded("finishing", finish)

    def interrupted(self, note: str) -> None:
        """The run was stopped by a signal after saving (``trainer.Interrupted``): KILLED, not
        FAILED; a resume reopens it."""
        try:
            _retry(lambda: self.client.set_tag(self.run_id, "interrupted", note[:5000]))
            _retry(lambda: self.client.set_terminated(self.run_id, "KILLED"))
        except Exception:  # noqa: BLE001 - the run's own files say what was saved
            pass

    def fail(self, error: str) -> None:
        try:
            _retry(lambda: self.client.set_tag(self.run_id, "error", error[:5000]))
            _retry(lambda: self.client.set_terminated(self.run_id, "FAILED"))
        except Exception:  # noqa: BLE001 - never hide the trial's own error behind a tracking one
            pass
