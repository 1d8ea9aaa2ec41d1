"""``harness run --track``: one run logged to MLflow the way a sweep logs each of its trials.

The run is an MLflow run of its own (no parent) in the experiment named after the run
directory's parent folder (``runs`` for the default ``runs/<name>``), with the store beside the
runs: SQLite at ``<parent>/mlflow.db``, artifacts in ``<parent>/mlartifacts/``
(``$MLFLOW_TRACKING_URI`` points it at a server instead). Params, metric steps, tags and
artifacts are a sweep trial's (``harness.sweep.tracking``): the flattened ``config.yaml``, one step
per ``metrics.csv`` row, tags ``trial_id`` (the run directory's name), ``algo``, ``task``,
``demos``, ``seed``, ``git_commit``, and ``config.yaml`` + ``actor.pt``. ``--resume DIR --track``
continues the same MLflow run without logging a row twice.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness.sweep.tracking import TrialTracker, git_commit, open_experiment, tracking_uri, ui_command


def start_tracking(trainer: Any) -> tuple[TrialTracker, str]:
    """A tracker fed by ``trainer``'s evaluations; returns it and the command that shows it."""
    run_dir = Path(trainer.run_dir).resolve()
    uri = tracking_uri(run_dir.parent)
    experiment_id = open_experiment(uri, run_dir.parent.name or "runs", run_dir.parent)
    run = trainer.run
    tags = {"trial_id": run_dir.name, "algo": run.algo, "task": run.task, "demos": run.demos,
            "seed": str(run.seed), "git_commit": git_commit() or ""}
    tracker = TrialTracker({"uri": uri, "experiment_id": experiment_id}, run_dir, tags)
    trainer.on_evaluation = tracker.log_row
    return tracker, ui_command(uri)
