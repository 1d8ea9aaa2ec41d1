"""A training run that keeps its actor at every evaluation: the teacher ``harness demos generate``
takes its expert and imperfect actors from (``harness.demos.generate``, which chooses them)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from algorithms.networks import Actor
from harness.core.files import atomic_torch_save
from harness.demos.errors import DemoError
from harness.demos.generate import Snapshot
from harness.trial.config import RunConfig
from harness.trial.trainer import Trainer


class SnapshotRun:
    """One ``Trainer`` run in ``run_dir`` that copies the actor's weights to
    ``snapshot_dir/actor_step<N>.pt`` at every evaluation (the trainer itself keeps only its latest
    checkpoint). Created ready to train, like ``Trainer.create``; a ``harness.demos.generate.Teacher``."""

    def __init__(self, run: RunConfig, overrides: dict[str, Any], run_dir: Path, snapshot_dir: Path,
                 progress: bool = True):
        self.trainer = Trainer.create(run, overrides, run_dir, progress=progress)
        # A snapshot holds the weights only: the actor is rebuilt from its layer sizes.
        hidden = getattr(self.trainer.params, "hidden", None)
        if hidden is None:
            raise DemoError(f"algorithm {run.algo!r} has no 'hidden' setting: its actor cannot be rebuilt for rollouts")
        self.hidden: tuple[int, ...] = hidden
        self.snapshot_dir = snapshot_dir
        snapshot_dir.mkdir(parents=True, exist_ok=True)
        self.snapshots: list[Snapshot] = []
        self.trainer.on_evaluation = self.keep_snapshot

    def keep_snapshot(self, row: dict[str, Any]) -> None:
        """The actor of the evaluation ``row`` reports, saved with its step and return."""
        path = self.snapshot_dir / f"actor_step{int(row['step']):08d}.pt"
        weights = {k: v.detach().cpu().clone() for k, v in self.trainer.algo.actor_state_dict().items()}
        atomic_torch_save(weights, path)
        self.snapshots.append(Snapshot(int(row["step"]), float(row["eval/return_mean"]), path))

    def train(self) -> list[Snapshot]:
        """Train the run to its end; every evaluation's snapshot, in order."""
        self.trainer.train()
        return self.snapshots

    def policy(self, snapshot: Snapshot) -> Callable[[np.ndarray], np.ndarray]:
        """The deterministic policy of ``snapshot``: one observation → its action."""
        task = self.trainer.task
        actor = Actor(task.obs_dim, task.act_dim, self.hidden, float(self.trainer.env.action_space.high[0]))
        actor.load_state_dict(torch.load(snapshot.path, weights_only=True))

        def act(obs: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()

        return act
