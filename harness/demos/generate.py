"""``harness demos generate``: make an expert and an imperfect demo set with our own algorithm.

Stages:

1. train: one training run (default TD3, no demonstrations) in ``<work dir>/run/``; at every
   evaluation the actor's weights are copied to ``<work dir>/snapshots/actor_step<N>.pt``. The
   run is a ``Teacher`` the caller starts (``harness.trial.snapshots.SnapshotRun``, a ``Trainer``
   run), so that the demonstrations side never imports the trainer (which imports it);
2. choose: the *expert* is the snapshot with the highest evaluation return (the earliest, if
   tied). The *imperfect* one is taken among the snapshots before it: the one whose evaluation
   return is closest to 45% of the expert's, preferring those within 40–50%; if none is that
   close, the closest one anyway, with a warning that names the fraction reached;
3. roll out: each chosen actor, deterministic, for ``episodes`` fresh episodes (seeds of their
   own), saved in the canonical format (``canonical.py``) as demo sets ``expert`` and
   ``imperfect`` (or the names given) in the demos directory; ``generate.json`` in the work
   directory records the snapshots, the choice and the files.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from algorithms.base import Demonstrations
from harness.core.files import atomic_write_bytes
from harness.core.tasks import TaskSpec
from harness.demos.errors import DemoError
from harness.demos.naming import FOLDERS, file_glob, resolve_demos_dir, set_dir
from harness.demos.store import check_set_name, store_file
from harness.trial.config import RunConfig, build
from harness.trial.envs import make_env, run_episode
from harness.trial.registry import get_algo

IMPERFECT_TARGET = 0.45
IMPERFECT_BAND = (0.40, 0.50)
ROLLOUT_SEED_SALT = 7919  # keeps rollout seeds apart from training and evaluation seeds


@dataclass
class Snapshot:
    step: int
    eval_return: float
    path: Path


@dataclass
class GenerateResult:
    work_dir: Path
    snapshots: list[Snapshot]
    expert: Snapshot
    imperfect: Snapshot
    files: dict[str, Path] = field(default_factory=dict)
    returns: dict[str, list[float]] = field(default_factory=dict)
    warning: str = ""


Policy = Callable[[np.ndarray], np.ndarray]
"""a deterministic policy: one observation → its action"""


class Teacher(Protocol):
    """The training run the demo sets come from, created (its run directory written) and ready to
    train: ``harness.trial.snapshots.SnapshotRun``."""

    def train(self) -> list[Snapshot]:
        """Train to the end; a snapshot of the actor at every evaluation, in order."""

    def policy(self, snapshot: Snapshot) -> Policy:
        """The actor ``snapshot`` holds."""


StartTeacher = Callable[[RunConfig, dict[str, Any], Path, Path, bool], Teacher]
"""(run, parameter overrides, run directory, snapshot directory, progress bar) → the ``Teacher``"""


def choose_snapshots(snapshots: list[Snapshot]) -> tuple[Snapshot, Snapshot, str]:
    """(expert, imperfect, warning): see the module docstring."""
    if len(snapshots) < 2:
        raise DemoError(f"generate needs at least two evaluations to choose from, got {len(snapshots)}; "
                        "lower --eval-every or raise --steps")
    expert = max(snapshots, key=lambda s: s.eval_return)  # max keeps the first of equals
    earlier = [s for s in snapshots if s.step < expert.step] or [s for s in snapshots if s is not expert]
    target = IMPERFECT_TARGET * expert.eval_return
    low, high = (b * expert.eval_return for b in IMPERFECT_BAND)
    in_band = [s for s in earlier if low <= s.eval_return <= high]
    pool = in_band or earlier
    imperfect = min(reversed(pool), key=lambda s: abs(s.eval_return - target))  # ties: the later
    warning = ""
    if expert.eval_return <= 0:
        warning = f"the best evaluation return is {expert.eval_return:.1f}: no expert to speak of; train longer"
    elif not in_band:
        fraction = imperfect.eval_return / expert.eval_return
        warning = (f"no snapshot scored 40-50% of the expert ({expert.eval_return:.1f}); the imperfect set comes "
                   f"from step {imperfect.step}, at {fraction:.0%}")
    return expert, imperfect, warning


MAX_EPISODES = 1000
"""the most trajectories one generated set may hold (the paper's sets: 4)"""


def rollout(policy: Policy, task: TaskSpec, episodes: int, seed: int, source: str) -> Demonstrations:
    """``episodes`` episodes of the deterministic ``policy``."""
    env = make_env(task)
    parts: dict[str, list] = {k: [] for k in ("obs", "actions", "rewards", "next_obs", "terminals", "index")}
    returns, lengths = [], []
    try:
        for k in range(episodes):
            def record(obs, action, reward, next_obs, terminated, k=k) -> None:
                for key, value in (("obs", obs), ("actions", action), ("rewards", reward),
                                   ("next_obs", next_obs), ("terminals", terminated), ("index", k)):
                    parts[key].append(value)

            episode_seed = int(np.random.SeedSequence([seed, ROLLOUT_SEED_SALT, k]).generate_state(1)[0])
            total, steps = run_episode(env, policy, episode_seed, record)
            returns.append(total)
            lengths.append(steps)
    finally:
        env.close()
    return Demonstrations(
        obs=np.asarray(parts["obs"], np.float32),
        actions=np.asarray(parts["actions"], np.float32),
        rewards=np.asarray(parts["rewards"], np.float32),
        next_obs=np.asarray(parts["next_obs"], np.float32),
        terminals=np.asarray(parts["terminals"], bool),
        episode_index=np.asarray(parts["index"], np.int64),
        episode_returns=np.asarray(returns, np.float64),
        episode_lengths=np.asarray(lengths, np.int64),
        source=source,
    )


def generate_demos(
    task: TaskSpec,
    start_teacher: StartTeacher,
    algo: str = "td3",
    steps: int = 300_000,
    seed: int = 0,
    episodes: int = 4,
    eval_every: int = 5000,
    eval_episodes: int = 5,
    overrides: dict[str, Any] | None = None,
    work_dir: Path | str | None = None,
    demos_dir: Path | str | None = None,
    names: tuple[str, str] = ("expert", "imperfect"),
    replace: bool = False,
    threads: int = 1,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> GenerateResult:
    """Train ``algo`` on ``task`` (a ``Teacher`` from ``start_teacher``), choose two snapshots and
    store their rollouts as demo sets ``names`` (expert, imperfect)."""
    log = log or (lambda message: print(message, file=sys.stderr))
    demos_dir = resolve_demos_dir(demos_dir)
    if not 1 <= episodes <= MAX_EPISODES:  # fail now, not after hours of training
        raise DemoError(f"--episodes must be in [1, {MAX_EPISODES}], got {episodes}")
    for name in names:
        if name not in FOLDERS:
            check_set_name(name)
    if not replace:
        for name in names:
            existing = sorted(set_dir(demos_dir, name).glob(file_glob(task.family)))
            if existing:
                raise DemoError(f"demo set {name!r} already has a file for {task.env_id} ({existing[0]}); "
                                "pass --replace, or choose other names")
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    work_dir = Path(work_dir or Path("runs") / f"demos-generate_{task.env_id}_{algo}_s{seed}_{stamp}")
    run = build(RunConfig, {"algo": algo, "task": task.env_id, "demos": "none", "seed": seed, "steps": steps,
                            "eval_every": eval_every, "eval_episodes": eval_episodes, "threads": threads},
                where="generate options")
    get_algo(algo)  # a plain registry lookup: any registered method can be the teacher
    teacher = start_teacher(run, overrides or {}, work_dir / "run", work_dir / "snapshots", progress)
    log(f"generate: training {algo} on {task.env_id} for {steps} steps in {work_dir}")
    snapshots = teacher.train()

    expert, imperfect, warning = choose_snapshots(snapshots)
    if warning:
        log(f"generate: warning: {warning}")
    result = GenerateResult(work_dir, snapshots, expert, imperfect, warning=warning)
    for name, quality, snap in ((names[0], "expert", expert), (names[1], "imperfect", imperfect)):
        demos = rollout(teacher.policy(snap), task, episodes, seed, source=f"{algo} step {snap.step}")
        metadata = {
            "quality": quality, "origin": "generated", "algo": algo, "task": task.env_id, "seed": seed,
            "train_steps": steps, "snapshot_step": snap.step, "snapshot_eval_return": snap.eval_return,
            "expert_eval_return": expert.eval_return, "created": datetime.now().isoformat(timespec="seconds"),
        }
        result.files[quality] = store_file(demos_dir, name, task, None, demos, metadata, replace)
        result.returns[quality] = [float(r) for r in demos.episode_returns]
        log(f"generate: {quality} set {name!r} from step {snap.step} (eval {snap.eval_return:.1f}): returns "
            f"{', '.join(f'{r:.1f}' for r in demos.episode_returns)} -> {result.files[quality]}")
    summary = {
        "task": task.env_id, "algo": algo, "steps": steps, "seed": seed, "episodes": episodes,
        "snapshots": [{"step": s.step, "eval_return": s.eval_return, "path": s.path.name} for s in snapshots],
        "expert_step": expert.step, "imperfect_step": imperfect.step, "warning": warning,
        "files": {k: str(v) for k, v in result.files.items()}, "returns": result.returns,
    }
    atomic_write_bytes(work_dir / "generate.json", json.dumps(summary, indent=2).encode())
    return result
