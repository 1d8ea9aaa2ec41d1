"""Environments of the benchmark's tasks (``harness.tasks``) and the one episode loop."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from harness.tasks import TaskSpec

if TYPE_CHECKING:
    import gymnasium as gym


def make_env(task: TaskSpec, render_mode: str | None = None) -> gym.Env:
    import gymnasium as gym  # here: MuJoCo's start-up is paid only when an env is made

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
