"""Evaluation episodes played together return exactly what each returns alone.

The trainer plays its K evaluation episodes at once, one policy call per step on the (K, obs_dim)
observations of the running episodes (``harness.trial.envs.run_episodes``). That is only the same
evaluation if a row's action does not depend on the batch it is in: a plain batched matrix
product does (its kernel, and so its rounding, follows the batch's shape), and a few float32 ulps
are enough for a MuJoCo episode to diverge. ``Algorithm.evaluation_actions`` computes every row
as its own product (``MLP.rowwise``); these tests hold it to that for every registered method.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from harness.core.tasks import get_task
from harness.trial.envs import make_env, run_episode, run_episodes
from harness.trial.registry import ALGORITHMS
from harness.trial.trainer import eval_seed
from tests.conftest import TINY_PARAMS

pytestmark = pytest.mark.usefixtures("one_thread")

TASK = get_task("Hopper-v5")


def fresh(name: str, seed: int = 0):
    entry = ALGORITHMS[name]
    overrides = {k: v for k, v in TINY_PARAMS.items() if k in {f for f in entry.cls.Config.__dataclass_fields__}}
    cfg = entry.make_config(TASK, overrides)
    return entry.cls(TASK.obs_dim, TASK.act_dim, 1.0, cfg, seed)


def observations(count: int, seed: int = 0) -> np.ndarray:
    """Observations of the task's scale: states from random-action Hopper episodes."""
    env, rng, rows = make_env(TASK), np.random.default_rng(seed), []
    obs, _ = env.reset(seed=seed)
    while len(rows) < count:
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, TASK.act_dim))
        rows.append(obs)
        if terminated or truncated:
            obs, _ = env.reset()
    return np.asarray(rows, dtype=np.float32)


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_each_row_of_a_batch_is_what_that_observation_gives_alone(name):
    algo = fresh(name)
    obs = observations(7)
    batch = algo.evaluation_actions(obs)
    assert batch.shape == (7, TASK.act_dim) and batch.dtype == np.float32
    for k in range(len(obs)):
        np.testing.assert_array_equal(algo.evaluation_actions(obs[k : k + 1])[0], batch[k])
        np.testing.assert_array_equal(algo.evaluation_actions(obs[k:])[0], batch[k])
    # The same policy as the single-observation path, up to the rounding of the products' order:
    # each pre-activation sums at most 256 products, so it may differ by 256 float32 epsilons of
    # its magnitude, and tanh (slope ≤ 1) passes no more than that on to the action (limit 1).
    single = np.stack([algo.act(row, explore=False) for row in obs])
    np.testing.assert_allclose(batch, single, rtol=0, atol=256 * np.finfo(np.float32).eps)


def test_episodes_played_together_return_what_each_returns_alone():
    algo = fresh("asilfd")
    with torch.no_grad():  # a policy that keeps Hopper up for a while, so the episodes differ in length
        for p in algo.actor.parameters():
            p.mul_(0.3)
    seeds = [eval_seed(3, 0, episode) for episode in range(5)]
    envs = [make_env(TASK) for _ in range(3)]  # fewer than the episodes: the later ones wait for one
    together = run_episodes(envs, algo.evaluation_actions, seeds)
    alone = [run_episodes([make_env(TASK)], algo.evaluation_actions, [seed])[0] for seed in seeds]
    assert together == alone
    assert len(set(together)) == len(seeds)  # five different episodes, not one repeated

    def one(obs: np.ndarray) -> np.ndarray:
        return algo.evaluation_actions(obs[None])[0]

    assert [run_episode(make_env(TASK), one, seed)[0] for seed in seeds] == alone

