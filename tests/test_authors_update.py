"""A-SILfD against the authors' code: the same update, and the right data.

``evidence/authors_update/fixture.json`` holds what the authors' ``REDQTD3.learn`` computed from
the weights, batches and random draws of ``compare.build_inputs()`` (their code is not in this
repository; ``compare.py --authors PATH`` reruns it). Our update must reproduce those numbers
to within float32 rounding.

The fixture was computed on another CPU, whose matrix kernels sum in another order, so "float32
rounding" has to be the rounding of this computation, not a constant that passed on one CPU. The
update amplifies it: moving every initial weight by one unit in the last place moves the actor's
outputs by up to ~80 float32 epsilons after its two Adam steps (discrete events such as a ReLU
or the ensemble's min changing side), the critics' and the losses by a few. So the tolerance of each output is
measured from the computation itself: the largest change that one-ulp perturbations of the
inputs cause, times a margin, and never below a few epsilons of the output's magnitude. A
different λ (1.0 for 0.9) moves the actor's outputs by 4e-3, far above that tolerance (checked).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from unittest import mock

import gymnasium as gym
import numpy as np

from harness.trial.trainer import Trainer
from tests.conftest import TINY_PARAMS
from tests.test_trainer import tiny_run

COMPARE = Path(__file__).parents[1] / "evidence" / "authors_update" / "compare.py"


def load_compare():
    spec = importlib.util.spec_from_file_location("authors_update_compare", COMPARE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FLOAT32_EPS = float(np.finfo(np.float32).eps)
OUTPUTS = ("critic_losses", "actor", "actor_target", "critics", "critics_target")


def rounding_tolerances(compare, inputs: dict, perturbations: int = 8, margin: float = 4.0) -> dict[str, float]:
    """Per output: how far float32 rounding alone can move it in this computation.

    Each perturbation multiplies every initial weight by (1 ± ε32), signs drawn from a seeded
    generator, reruns our update and records the largest change of each output. Another CPU's
    summation order is a perturbation of the same size, made inside the matrix products.
    """
    rng = np.random.default_rng(0)
    reference = compare.run_ours(inputs)
    spread = dict.fromkeys(OUTPUTS, 0.0)
    for _ in range(perturbations):
        perturbed = {**inputs}
        for group in ("actor", "critics"):
            perturbed[group] = {name: (w * (1 + FLOAT32_EPS * rng.choice([-1.0, 1.0], w.shape))).astype(np.float32)
                                for name, w in inputs[group].items()}
        outputs = compare.run_ours(perturbed)
        for key in OUTPUTS:
            change = np.abs(np.asarray(outputs[key]) - np.asarray(reference[key])).max()
            spread[key] = max(spread[key], float(change))
    return {key: max(margin * spread[key], 8 * FLOAT32_EPS * float(np.abs(reference[key]).max()))
            for key in OUTPUTS}


def test_our_update_reproduces_the_authors_numbers():
    compare = load_compare()
    theirs = json.loads(compare.FIXTURE.read_text())
    inputs = compare.build_inputs()
    ours = compare.run_ours(inputs)
    tolerances = rounding_tolerances(compare, inputs)
    # The check keeps its power: a tolerance near the effect of a wrong λ (4e-3) would hide it.
    assert max(tolerances.values()) < 1e-4, tolerances
    for key in OUTPUTS:
        np.testing.assert_allclose(ours[key], theirs[key], rtol=0, atol=tolerances[key],
                                   err_msg=f"{key} (tolerance {tolerances[key]:.2e} from float32 rounding)")


def test_the_comparison_sees_a_wrong_lambda():
    compare = load_compare()
    theirs = json.loads(compare.FIXTURE.read_text())
    inputs = compare.build_inputs()
    tolerances = rounding_tolerances(compare, inputs, perturbations=2)
    with mock.patch.object(compare, "LAMBDA", 1.0), mock.patch("algorithms.asilfd.ASILfD.lam", 1.0):
        wrong = compare.run_ours(inputs)
    change = np.abs(np.asarray(wrong["actor"]) - np.asarray(theirs["actor"])).max()
    assert change > 10 * tolerances["actor"], (change, tolerances["actor"])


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


def test_the_authors_run_names_a_missing_demo_file(tmp_path):
    """``evidence/authors_runs/run.py`` without ``--demos`` looks in $HARNESS_DEMOS_DIR/opolo_expert;
    an empty folder is a usage error naming it, before their code is touched."""
    script = COMPARE.parents[1] / "authors_runs" / "run.py"
    env = {**os.environ, "HARNESS_DEMOS_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, str(script), "--authors", str(tmp_path / "absent"), "--seed", "1",
                           "--out", str(tmp_path / "out.csv")], env=env, capture_output=True, text=True)
    assert done.returncode == 2
    assert f"no expert demonstrations for Hopper-v5 in {tmp_path / 'opolo_expert'} (expected " in done.stderr
    assert not list(tmp_path.glob("out.csv*"))
