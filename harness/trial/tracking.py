"""``harness run --track``: one run logged to MLflow the way a sweep logs each of its trials.

The run is an MLflow run of its own (no parent) in the experiment named after the run
directory's parent folder (``runs`` for the default ``runs/<name>``), with the store beside the
runs: SQLite at ``<parent>/mlflow.db``, artifacts in ``<parent>/mlartifacts/``
(``$MLFLOW_TRACKING_URI`` points it at a server instead). Params, metric steps, tags and
artifacts are a sweep trial's (``harness.sweep.tracking``): the flattened ``config.yaml``, one step
per ``metrics.csv`` row, tags ``trial_id`` (the run directory's name), ``algo``, ``task``,
``demos``, ``seed``, ``git_commit``, and ``config.yaml`` + ``actor.pt``. ``--resume DIR --track``
continues the same MLflow run without logging a row twice. A tracking failure is one warning and
the run trains on (``harness.sweep.tracking``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness.core.rundir import METRICS_FILE
from harness.sweep.tracking import (
    TrialTracker,
    first_line,
    git_commit,
    open_experiment,
    open_tracker,
    tracking_uri,
    ui_command,
    warn,
)


def start_tracking(trainer: Any) -> tuple[TrialTracker | None, str]:
    """A tracker fed by ``trainer``'s evaluations; returns it and the command that shows it.
    Where MLflow fails the tracker is None, after one warning: the run trains untracked."""
    run_dir = Path(trainer.run_dir).resolve()
    uri = tracking_uri(run_dir.parent)
    run = trainer.run
    tags = {"trial_id": run_dir.name, "algo": run.algo, "task": run.task, "demos": run.demos,
            "seed": str(run.seed), "git_commit": git_commit() or ""}
    try:
        experiment_id = open_experiment(uri, run_dir.parent.name or "runs", run_dir.parent)
    except Exception as e:  # noqa: BLE001 - a damaged or unreachable store: train untracked
        warn(f"MLflow tracking is off ({first_line(e)}); the run trains on and {run_dir / METRICS_FILE} "
             "keeps every row")
        return None, ui_command(uri)
    tracker = open_tracker({"uri": uri, "experiment_id": experiment_id}, run_dir, tags)
    if tracker is not None:
        trainer.on_evaluation = tracker.log_row
    return tracker, ui_command(uri)
