"""The benchmark's tasks: Gymnasium MuJoCo v5 versions of the paper's four v2 tasks."""

from __future__ import annotations

import difflib
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import gymnasium as gym


class HarnessError(Exception):
    """A user-facing error: printed as one line by the CLI, never with a traceback."""


@dataclass(frozen=True)
class TaskSpec:
    env_id: str
    family: str
    """the task without version: the key of the authors' per-task settings and demo files"""
    obs_dim: int
    act_dim: int
    basic_reward: float
    """Table 1's "basic reward" threshold"""
    demo_obs_dim: int
    """observation columns in the paper's demo files, before the trailing time feature"""
    max_episode_steps: int = 1000
    make_kwargs: dict[str, Any] = field(default_factory=dict)


TASKS: dict[str, TaskSpec] = {
    spec.env_id: spec
    for spec in (
        TaskSpec("Hopper-v5", "Hopper", 11, 3, 3500.0, 11),
        TaskSpec("Walker2d-v5", "Walker2d", 17, 6, 3400.0, 17),
        TaskSpec("HalfCheetah-v5", "HalfCheetah", 17, 6, 6000.0, 17),
        # v2's Ant observation carried 84 contact-force columns that were all zero; v5 without
        # them keeps the same first 27 columns.
        TaskSpec("Ant-v5", "Ant", 27, 8, 4600.0, 111,
                 make_kwargs={"include_cfrc_ext_in_observation": False}),
    )
}


def did_you_mean(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """`` Did you mean 'x'?`` for the closest valid name, ignoring case and punctuation
    (``A-SILfD`` → ``asilfd``); empty when none is close."""
    def key(s: str) -> str:
        return re.sub(r"[\W_]", "", s.casefold())

    by_key = {key(v): v for v in valid}
    close = difflib.get_close_matches(key(name), list(by_key), n=1, cutoff=0.5)
    return f" Did you mean {by_key[close[0]]!r}?" if close else ""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    return f"{did_you_mean(name, valid)} Valid: {', '.join(valid)}."


def get_task(name: str) -> TaskSpec:
    if name not in TASKS:
        raise HarnessError(f"unknown task {name!r}.{suggest(name, list(TASKS))}")
    return TASKS[name]


def make_env(task: TaskSpec, render_mode: str | None = None) -> gym.Env:
    import gymnasium as gym  # here, not at the top: reports read TASKS without gymnasium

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
