"""A-SILfD against the authors' code (issue 15, item 5): the same update, and the right data.

``evidence/authors_update/fixture.json`` holds what the authors' ``REDQTD3.learn`` computed from
the weights, batches and random draws of ``compare.build_inputs()`` (their code is not in this
repository; ``compare.py --authors PATH`` reruns it). Our update must reproduce those numbers
to float32 rounding: a different λ (1.0 for 0.9) moves the actor's outputs by 4e-3, a thousand
times the tolerance.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

from harness.trainer import Trainer
from tests.conftest import TINY_PARAMS
from tests.test_trainer import tiny_run

COMPARE = Path(__file__).parents[1] / "evidence" / "authors_update" / "compare.py"


def load_compare():
    spec = importlib.util.spec_from_file_location("authors_update_compare", COMPARE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_our_update_reproduces_the_authors_numbers():
    compare = load_compare()
    theirs = json.loads(compare.FIXTURE.read_text())
    ours = compare.run_ours(compare.build_inputs())
    np.testing.assert_allclose(ours["critic_losses"], theirs["critic_losses"], rtol=1e-6)
    for key in ("actor", "actor_target", "critics", "critics_target"):
        np.testing.assert_allclose(ours[key], theirs[key], rtol=0, atol=2e-6, err_msg=key)


class RecordSteps(gym.Wrapper):
    """Every (s, a, r, s', terminated) the environment produced, as float32 like the buffer."""

    def __init__(self, env):
        super().__init__(env)
        self.rows: list[tuple] = []
        self.ends: list[bool] = []

    def reset(self, **kwargs):
        self.obs, info = self.env.reset(**kwargs)
        return self.obs, info

    def step(self, action):
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        self.rows.append((self.obs, action, reward, next_obs, terminated))
        self.ends.append(terminated or truncated)
        self.obs = next_obs
        return next_obs, reward, terminated, truncated, info


def as_rows(*columns: np.ndarray) -> set[bytes]:
    """Each row of the side-by-side columns as bytes, to test membership of whole transitions."""
    table = np.concatenate([np.asarray(c, np.float32).reshape(len(c), -1) for c in columns], axis=1)
    return {row.tobytes() for row in table}


def test_the_buffers_serve_what_the_environment_and_the_demo_file_gave(tmp_path, demos_dir):
    steps = 600
    run = tiny_run(demos_dir, steps=steps, eval_every=steps, eval_episodes=1)
    trainer = Trainer.create(run, {**TINY_PARAMS, "start_steps": 300}, tmp_path / "r", progress=False)
    trainer.env = recorder = RecordSteps(trainer.env)
    trainer.train()
    agent = trainer.algo

    # B_m: every step, in order, exactly as the environment returned it.
    obs, actions, rewards, next_obs, terminated = (np.array(c) for c in zip(*recorder.rows))
    replay = agent.replay
    assert len(replay) == steps
    np.testing.assert_array_equal(replay.obs[:steps], obs.astype(np.float32))
    np.testing.assert_array_equal(replay.actions[:steps], actions.astype(np.float32))
    np.testing.assert_array_equal(replay.rewards[:steps], rewards.astype(np.float32))
    np.testing.assert_array_equal(replay.next_obs[:steps], next_obs.astype(np.float32))
    np.testing.assert_array_equal(replay.terminals[:steps], terminated.astype(np.float32))
    continues = ~np.array(recorder.ends[:-1])  # within an episode, s' is the next step's s
    np.testing.assert_array_equal(replay.next_obs[:steps - 1][continues], replay.obs[1:steps][continues])

    # B_e: the demonstrations as loaded, nothing admitted yet (no episode reaches the bar).
    demos, experience = trainer.demos, agent.experience.storage
    assert len(experience) == len(demos) and agent.experience.insertions == 0
    np.testing.assert_array_equal(experience.obs[:len(demos)], demos.obs)
    np.testing.assert_array_equal(experience.actions[:len(demos)], demos.actions)
    np.testing.assert_array_equal(experience.rewards[:len(demos)], demos.rewards)
    np.testing.assert_array_equal(experience.next_obs[:len(demos)], demos.next_obs)
    assert not experience.terminals[:len(demos)].any()

    # A served batch: round(0.25·b) whole demo transitions first, then whole online ones.
    batch = agent.sample_batch()
    n_e = agent.experience_batch_size
    fields = [np.asarray(f) for f in (batch.obs, batch.actions, batch.rewards, batch.next_obs, batch.terminals)]
    served_e = as_rows(*(f[:n_e] for f in fields))
    served_m = as_rows(*(f[n_e:] for f in fields))
    assert served_e <= as_rows(demos.obs, demos.actions, demos.rewards, demos.next_obs, demos.terminals)
    assert served_m <= as_rows(obs, actions, rewards, next_obs, terminated)
    assert len(batch.obs) == TINY_PARAMS["batch_size"]
