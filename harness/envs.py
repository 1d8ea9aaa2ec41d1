"""Environments of the benchmark's tasks (``harness.tasks``) and the one episode loop."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from harness.tasks import TaskSpec

if TYPE_CHECKING:
    import gymnasium as gym


# Gymnasium's HalfCheetah model (half_cheetah.xml) sets <compiler settotalmass="14">. MuJoCo 4.1
# still applies it, and the masses are the ones every HalfCheetah result was made with, but warns
# that the attribute is deprecated, once for every model it compiles: once per env made, so a sweep
# printed it dozens of times. That message is dropped here and nowhere else. MuJoCo's own handler
# also appends every warning to MUJOCO_LOG.TXT in the working directory (a checkout, a run's
# folder); the other warnings (an unstable simulation, ...) go to stderr instead, unchanged.
_SETTOTALMASS_DEPRECATION = "'settotalmass' is deprecated"


def _mujoco_warning(message: str) -> None:
    if _SETTOTALMASS_DEPRECATION not in message:
        print(f"WARNING: {message}", file=sys.stderr)  # MuJoCo's own wording


def make_env(task: TaskSpec, render_mode: str | None = None) -> gym.Env:
    import gymnasium as gym  # here: MuJoCo's start-up is paid only when an env is made
    import mujoco

    if mujoco.get_mju_user_warning() is None:  # a handler the caller installed stays
        mujoco.set_mju_user_warning(_mujoco_warning)
    return gym.make(task.env_id, max_episode_steps=task.max_episode_steps, render_mode=render_mode,
                    **task.make_kwargs)


def run_episode(
    env: gym.Env,
    policy: Callable[[Any], Any],
    seed: int,
    on_step: Callable[[Any, Any, float, Any, bool], None] | None = None,
) -> tuple[float, int]:
    """One episode from ``env.reset(seed=seed)`` to termination or truncation; returns its
    return and length. ``on_step(obs, action, reward, next_obs, terminated)`` sees every step."""
    obs, _ = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        action = policy(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        if on_step is not None:
            on_step(obs, action, float(reward), next_obs, bool(terminated))
        total, steps, obs = total + float(reward), steps + 1, next_obs
        done = terminated or truncated
    return total, steps
