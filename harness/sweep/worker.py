"""One sweep trial, as Ray Tune runs it in a worker process.

The trial's run directory ``<sweep dir>/trials/<trial id>/`` is the source of truth: the
trainer creates it on the first attempt and *resumes* it on every later one (a retry after a
crash, a ``--resume`` of the sweep, a trial moved to another node of a shared filesystem), so
a trial continues from its last checkpoint instead of starting over. Each evaluation row goes
to Tune (progress) and to MLflow (``tracking.TrialTracker``, which skips rows it already has);
each checkpoint is reported to Tune as a small checkpoint naming the run directory and step,
which lets ``FailureConfig`` retry the trial (the run directory holds the real state). A stop of
the sweep (``stop.py``) makes the trial save a checkpoint at its next step and return. MLflow is a
view of the run directory: a tracking failure is one warning, and the trial trains on.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
import traceback
from pathlib import Path
from typing import Any

from ray import tune

from algorithms.base import Demonstrations
from algorithms.buffers import transition_bytes
from harness.core.files import atomic_write_bytes
from harness.core.rundir import CONFIG_FILE, TRIAL_FILE, trial_dir
from harness.core.tasks import get_task
from harness.sweep import stop
from harness.sweep.grid import Trial
from harness.sweep.tracking import open_tracker
from harness.trial.registry import get_algo
from harness.trial.trainer import Interrupted, Trainer

TUNE_CHECKPOINT_FILE = "run_checkpoint.json"
PROGRESS_KEYS = ("step", "episodes", "eval/return_mean", "eval/return_std", "charts/sps")


def tune_trial_id(trial: Any) -> str:
    """Our trial id of a Ray Tune trial (its name, folder and progress line)."""
    return trial.config["trial"]["trial_id"]


BASE_MEMORY = 600 * 2**20
"""a training process without its buffers: torch, MuJoCo, networks, B_e's demos and admissions
(BENCHMARKS.md: 0.55–0.86 GiB peak with a full 1M-transition buffer, Hopper to Ant)"""


def trial_memory(trial: Trial) -> int:
    """Bytes to reserve for a trial on Ray: its sample buffer at full capacity, twice (a
    checkpoint copies the filled rows), plus ``BASE_MEMORY``. Errs high: a run of fewer steps than
    the capacity never fills it, but resuming with more steps may."""
    task = get_task(trial.task)
    params = get_algo(trial.algo).make_config(task, trial.overrides)
    capacity = getattr(params, "buffer_capacity", 0)
    return BASE_MEMORY + 2 * capacity * transition_bytes(task.obs_dim, task.act_dim)


def demos_key(trial: Trial) -> str:
    """Which of the driver's demo sets a trial trains on."""
    return f"{trial.task}/{trial.demos}"


def run_trial(config: dict[str, Any], demo_sets: dict[str, Demonstrations] | None = None) -> None:
    """Ray Tune's function trainable: ``config = {"trial": Trial.to_dict(), "settings": {...}}``.

    ``demo_sets`` (``demos_key`` → arrays) come from the driver through Ray's object store, so a
    node needs neither the driver's demos folder nor its environment variables."""
    for noisy in ("ray.train", "ray.tune"):  # "Checkpoint successfully created" at every checkpoint
        logging.getLogger(noisy).setLevel(logging.WARNING)
    trial = Trial.from_dict(config["trial"])
    settings = config["settings"]
    run_dir = trial_dir(settings["sweep_dir"], trial.trial_id)
    last: dict[str, Any] = {"step": 0}
    tracker = None

    def on_evaluation(row: dict[str, Any]) -> None:
        last.update({k: row[k] for k in PROGRESS_KEYS if k in row})
        if tracker is not None:
            tracker.log_row(row)
        tune.report({**row, "trial_id": trial.trial_id})

    def on_checkpoint(path: Path, step: int) -> None:
        with tempfile.TemporaryDirectory() as d:
            Path(d, TUNE_CHECKPOINT_FILE).write_text(json.dumps({"run_dir": str(run_dir), "step": step}))
            tune.report({**last, "step": step, "trial_id": trial.trial_id},
                        checkpoint=tune.Checkpoint.from_directory(d))

    def on_progress(step: int) -> None:
        tune.report({**last, "step": step, "trial_id": trial.trial_id})

    callbacks = {"progress": False, "on_evaluation": on_evaluation, "on_checkpoint": on_checkpoint,
                 "on_progress": on_progress,
                 "demos": (demo_sets or {}).get(demos_key(trial))}
    if stop.requested(settings["sweep_dir"]) is not None:
        return  # the sweep is stopping (stop.py): this trial starts in the next launch
    if (run_dir / CONFIG_FILE).exists():
        trainer = Trainer.resume(run_dir, steps=trial.run.steps, **callbacks)
    else:
        if run_dir.exists():  # died before its config was written: nothing in it to keep
            shutil.rmtree(run_dir)
        trainer = Trainer.create(trial.run, trial.overrides, run_dir, **callbacks)
    meta = trial.meta(settings["sweep"], settings["budget"])
    atomic_write_bytes(run_dir / TRIAL_FILE, json.dumps(meta, indent=1).encode())
    if settings.get("tracking"):
        tags = {k: str(v) for k, v in meta.items() if k not in ("overrides", "steps")}
        tags.update(git_commit=settings.get("git_commit") or "", reduced=str(settings.get("reduced")))
        tracker = open_tracker(settings["tracking"], run_dir, tags)  # None (warned) if MLflow fails
    end_watch = stop.watch(settings["sweep_dir"], trainer.request_stop)
    try:
        trainer.train()
    except Interrupted as e:  # the sweep is stopping: saved at its step; not a failure to retry
        if tracker is not None:
            tracker.interrupted(e.saved())
        return
    except BaseException as e:
        if tracker is not None:
            tracker.fail("".join(traceback.format_exception_only(type(e), e)).strip())
        raise
    finally:
        end_watch()
    if tracker is not None:
        tracker.finish()
