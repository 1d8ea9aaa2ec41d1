"""The paper's demonstration files (illidanlab/opolo-code, illidanlab/SAIL; docs/demos.md, "The
paper's layout"), read without pickle.

The files are ``.npz`` archives with ``obs``, ``actions``, ``rewards``, ``episode_returns``,
sometimes ``next_obs``, and an ``episode_starts`` object array that only pickle can read.
Demonstration files are untrusted: ``episode_starts`` is never touched, because episode
boundaries can be read from the observations' last column, a time feature 1 − t/1000 that is
1.0 at every episode's first step.

What the reader derives:

- observations: the time feature dropped, and only the task's columns kept (Ant: the first 27
  of 111; the other 84 are v2 contact forces, all zero in these files);
- ``next_obs``: the next row of the same episode. For an episode's last step the recorded
  ``next_obs`` is usually the *reset* observation of the following episode (its time feature
  is 1.0), which is wrong. A terminal last step keeps any successor (it is never bootstrapped);
  a truncated one (1000 steps) whose true successor was not recorded is dropped, one transition
  in a thousand. Its reward still counts in the episode's return;
- terminal flags: an episode shorter than the time limit ended by termination;
- returns: the sum of each episode's rewards, checked against ``episode_returns``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from algorithms.base import Demonstrations
from harness.core.tasks import TaskSpec
from harness.demos.errors import DemoError

REQUIRED_KEYS = ("obs", "actions", "rewards", "episode_returns")
READ_KEYS = (*REQUIRED_KEYS, "next_obs")
"""every array the harness reads from a file in this layout (an import stores only these)"""
TIME_STEP = 1.0 / 1000  # the time feature's decrement per step


def load_paper_file(path: Path, arrays: dict[str, np.ndarray], task: TaskSpec) -> Demonstrations:
    """A file in the paper's layout, its plain ``arrays`` already read, as ``task``'s transitions."""
    def fail(problem: str) -> DemoError:
        return DemoError(f"demo file {path}: {problem}")

    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise fail(f"missing arrays {missing} (has {sorted(arrays)})")
    for key, value in arrays.items():
        if value.dtype.kind not in "iuf":  # complex too: a cast to float32 would drop the imaginary part
            raise fail(f"array {key!r} has dtype {value.dtype}, expected real numbers")
        if np.issubdtype(value.dtype, np.floating) and not np.isfinite(value).all():
            raise fail(f"array {key!r} contains NaN or inf")

    obs, actions = arrays["obs"], arrays["actions"]
    rewards = arrays["rewards"].reshape(-1) if arrays["rewards"].ndim == 2 else arrays["rewards"]
    expected_cols = task.demo_obs_dim + 1
    if obs.ndim != 2 or obs.shape[1] != expected_cols:
        raise fail(
            f"obs has shape {obs.shape}, but {task.env_id} needs (n, {expected_cols}): "
            f"{task.demo_obs_dim} observation columns and the time feature"
        )
    n = len(obs)
    if actions.shape != (n, task.act_dim):
        raise fail(f"actions has shape {actions.shape}, but {task.env_id} needs ({n}, {task.act_dim})")
    if rewards.shape != (n,):
        raise fail(f"rewards has shape {arrays['rewards'].shape}, expected ({n},) or ({n}, 1)")
    if n == 0:
        raise fail("holds no transitions")
    extra = obs[:, task.obs_dim : task.demo_obs_dim]
    if extra.size and np.abs(extra).max() > 0:
        raise fail(
            f"observation columns {task.obs_dim}..{task.demo_obs_dim - 1} are not zero; "
            f"{task.env_id} has only {task.obs_dim} observation columns"
        )

    # Episode boundaries from the time feature.
    time = obs[:, -1].astype(np.float64)
    starts = np.flatnonzero(np.isclose(time, 1.0, atol=1e-6))
    if len(starts) == 0 or starts[0] != 0:
        raise fail("the last observation column is not a time feature starting at 1.0")
    lengths = np.diff(np.r_[starts, n])
    expected_time = 1.0 - TIME_STEP * (np.arange(n) - np.repeat(starts, lengths))
    if not np.allclose(time, expected_time, atol=1e-4):
        raise fail("the time feature does not fall by 1/1000 per step within an episode")
    if lengths.max() > task.max_episode_steps:
        raise fail(f"an episode runs {lengths.max()} steps, more than {task.max_episode_steps}")
    recorded_returns = arrays["episode_returns"].astype(np.float64).reshape(-1)
    if len(recorded_returns) != len(starts):
        raise fail(
            f"episode_returns has {len(recorded_returns)} entries but the time feature shows "
            f"{len(starts)} episodes"
        )
    episode_index = np.repeat(np.arange(len(starts)), lengths)
    returns = np.bincount(episode_index, weights=rewards.astype(np.float64))
    if not np.allclose(returns, recorded_returns, rtol=1e-4, atol=1e-2):
        raise fail(f"rewards sum to {returns.round(1)} per episode, episode_returns says "
                   f"{recorded_returns.round(1)}")

    # Successor states, terminal flags and which transitions can be kept.
    ends = starts + lengths - 1
    terminal_episode = lengths < task.max_episode_steps
    next_obs = np.empty_like(obs)
    next_obs[:-1] = obs[1:]
    keep = np.ones(n, bool)
    recorded_next = arrays.get("next_obs")
    if recorded_next is not None and recorded_next.shape != obs.shape:
        raise fail(f"next_obs has shape {recorded_next.shape}, expected {obs.shape}")
    for k, end in enumerate(ends):
        true_successor = (
            recorded_next is not None
            and abs(recorded_next[end, -1] - (time[end] - TIME_STEP)) < 1e-4
        )
        if true_successor:
            next_obs[end] = recorded_next[end]
        elif terminal_episode[k]:
            next_obs[end] = obs[end]  # never bootstrapped: any finite value will do
        else:
            keep[end] = False
    terminals = np.zeros(n, bool)
    terminals[ends[terminal_episode]] = True

    cols = slice(0, task.obs_dim)
    return Demonstrations(
        obs=np.ascontiguousarray(obs[keep, cols], np.float32),
        actions=np.ascontiguousarray(actions[keep], np.float32),
        rewards=rewards[keep].astype(np.float32),
        next_obs=np.ascontiguousarray(next_obs[keep, cols], np.float32),
        terminals=terminals[keep],
        episode_index=episode_index[keep],
        episode_returns=recorded_returns,
        episode_lengths=lengths.astype(np.int64),
        source=str(path),
    )
