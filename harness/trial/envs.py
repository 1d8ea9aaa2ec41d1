"""Environments of the benchmark's tasks (``harness.core.tasks``) and the episode loops: one episode, or
many played together with one policy call per step."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.core.tasks import TaskSpec

if TYPE_CHECKING:
    import gymnasium as gym


# Gymnasium's HalfCheetah model (half_cheetah.xml) sets <compiler settotalmass="14">. MuJoCo 4.1
# still applies it, and the masses are the ones every HalfCheetah result was made with, but warns
# that the attribute is deprecated, once for every model it compiles: once per env made, so a sweep
# printed it dozens of times. That message is dropped here and nowhere else. MuJoCo's own handler
# also appends every warning to MUJOCO_LOG.TXT in the working directory (a checkout, a run's
# folder); the other warnings (an unstable simulation, ...) go to stderr instead, unchanged.
_SETTOTALMASS_DEPRECATION = "'settotalmass' is deprecated"

EVALUATION_ENVS = 10
"""the most evaluation episodes a trainer plays at once (one environment each); more wait for one"""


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


def run_episodes(
    envs: Sequence[gym.Env],
    policy: Callable[[np.ndarray], np.ndarray],
    seeds: Sequence[int],
    between_steps: Callable[[], None] | None = None,
) -> list[float]:
    """One episode per seed, up to ``len(envs)`` at a time: each environment plays the next
    waiting seed when its episode ends, and ``policy`` gets the observations of every running
    episode in one (K, obs_dim) array. Returns the returns in the order of ``seeds``: the same as
    ``run_episode`` one seed at a time when ``policy``'s rows do not depend on each other
    (``Algorithm.evaluation_actions``). ``between_steps`` runs before each joint step."""
    returns = [0.0] * len(seeds)
    waiting = iter(range(len(seeds)))
    running: dict[int, tuple[gym.Env, Any]] = {}  # episode → (its environment, its observation)

    def start(env: gym.Env) -> None:
        episode = next(waiting, None)
        if episode is not None:
            running[episode] = (env, env.reset(seed=seeds[episode])[0])

    for env in envs[: len(seeds)]:
        start(env)
    while running:
        if between_steps is not None:
            between_steps()
        episodes = list(running)
        actions = policy(np.stack([running[e][1] for e in episodes]))
        for episode, action in zip(episodes, actions):
            env = running[episode][0]
            obs, reward, terminated, truncated, _ = env.step(action)
            returns[episode] += float(reward)
            if terminated or truncated:
                del running[episode]
                start(env)
            else:
                running[episode] = (env, obs)
    return returns
