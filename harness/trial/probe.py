"""Short measured probes of training speed, for the throughput benchmark and for
``harness sweep --estimate``.

A probe builds the algorithm exactly as a trial would (its per-task defaults and overrides, the
trial's threads, precision and device) and times the three things a trial spends its time on:

- the online step (act → env step → store → update), after the random start steps;
- pre-training (behaviour cloning, LfD or offline steps), timed on a few hundred steps;
- evaluation (deterministic actor + env step).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import torch

from algorithms.base import Algorithm, Demonstrations, Transition
from algorithms.precision import update_precision
from harness.core.tasks import get_task
from harness.trial.envs import EVALUATION_ENVS, make_env
from harness.trial.registry import get_algo

PRETRAIN_FIELDS = ("bc_steps", "pretrain_steps")
"""config fields that count offline steps before online training"""


class OnlineLoop:
    """The trainer's inner loop without evaluation, logging or checkpoints."""

    def __init__(self, algo: Algorithm, env: Any, seed: int, precision: str, device: torch.device):
        self.algo, self.env, self.precision, self.device = algo, env, precision, device
        self.obs, _ = env.reset(seed=seed)

    def step(self) -> None:
        algo, obs = self.algo, self.obs
        action = algo.act(obs, explore=True)
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        algo.observe(Transition(obs, action, float(reward), next_obs, bool(terminated), bool(truncated)))
        with update_precision(self.device, self.precision):
            algo.update()
        self.obs = next_obs
        if terminated or truncated:
            algo.end_episode()
            self.obs, _ = self.env.reset()


def timed_rate(fn, count: int) -> float:
    """Calls of ``fn`` per second over ``count`` calls."""
    start = time.perf_counter()
    for _ in range(count):
        fn()
    return count / (time.perf_counter() - start)


def warm_online_loop(algo_name: str, task_name: str, params: Any, demos: Demonstrations | None, seed: int,
                     precision: str, device: torch.device, start_steps: int) -> OnlineLoop:
    """The online loop of ``params`` without its offline phases (demos loaded as pre-training
    loads them), ``start_steps`` random steps and 100 more behind it: from here every step acts
    with the policy and trains."""
    task, entry = get_task(task_name), get_algo(algo_name)
    env = make_env(task)
    no_pretrain = {f: 0 for f in PRETRAIN_FIELDS if hasattr(params, f)}
    algo = entry.cls(task.obs_dim, task.act_dim, float(env.action_space.high[0]),
                     replace(params, start_steps=start_steps, **no_pretrain), seed, device)
    if algo.uses_demos:
        algo.pretrain(demos)
    loop = OnlineLoop(algo, env, seed, precision, device)
    for _ in range(start_steps + 100):
        loop.step()
    return loop


def pretrain_steps(params: Any) -> int:
    return sum(getattr(params, f) for f in PRETRAIN_FIELDS if hasattr(params, f))


@dataclass(frozen=True)
class Rates:
    env_steps: float
    """online training steps per second"""
    pretrain_steps: float
    """pre-training steps per second (nan for a method without pre-training)"""
    eval_steps: float
    """evaluation steps per second (of all the episodes played together)"""


def probe(algo_name: str, task_name: str, overrides: dict[str, Any], demos: Demonstrations | None,
          threads: int, precision: str, device: torch.device, steps: int = 300, seed: int = 0) -> Rates:
    """Rates of one trial's configuration, measured on ``steps`` steps of each kind."""
    torch.set_num_threads(threads)
    torch.set_flush_denormal(True)  # as the trainer does
    task = get_task(task_name)
    entry = get_algo(algo_name)
    params = entry.make_config(task, overrides)
    # Pre-training, shortened to `steps` of each of its phases.
    pretrain_rate = float("nan")
    if pretrain_steps(params) > 0:
        short = {f.name: min(getattr(params, f.name), steps) for f in fields(params) if f.name in PRETRAIN_FIELDS}
        algo = entry.cls(task.obs_dim, task.act_dim, task.act_limit, replace(params, **short), seed, device)
        start = time.perf_counter()
        with update_precision(device, precision):
            algo.pretrain(demos)
        pretrain_rate = pretrain_steps(replace(params, **short)) / (time.perf_counter() - start)
    # The online step, past the random start steps so that every step acts with the policy.
    loop = warm_online_loop(algo_name, task_name, params, demos, seed, precision, device,
                            start_steps=max(params.batch_size, 200) + 1)
    algo = loop.algo
    env_rate = timed_rate(loop.step, steps)
    # Evaluation as the trainer plays it: EVALUATION_ENVS episodes together, one policy call per step.
    eval_envs = [make_env(task) for _ in range(EVALUATION_ENVS)]
    state = {"obs": np.stack([env.reset(seed=seed + k)[0] for k, env in enumerate(eval_envs)])}

    def eval_step() -> None:
        actions = algo.evaluation_actions(state["obs"])
        for k, (env, action) in enumerate(zip(eval_envs, actions)):
            obs, _, terminated, truncated, _ = env.step(action)
            state["obs"][k] = env.reset()[0] if terminated or truncated else obs

    eval_rate = EVALUATION_ENVS * timed_rate(eval_step, max(steps // EVALUATION_ENVS, 1))
    return Rates(env_rate, pretrain_rate, eval_rate)


def trial_seconds(rates: Rates, params: Any, steps: int, eval_every: int, eval_episodes: int,
                  episode_length: int = 1000) -> float:
    """Wall time of one trial at these rates (evaluation episodes taken at full length): the
    online steps, the evaluations on the ``eval_every`` grid and the final one, and for a method
    with an offline phase its pre-training steps and the evaluation of the pre-trained policy."""
    total = steps / rates.env_steps
    evaluations = steps // eval_every + 1
    if pretrain_steps(params) > 0:
        total += pretrain_steps(params) / rates.pretrain_steps
        evaluations += 1  # ``pretrain/eval_return``
    return total + evaluations * eval_episodes * episode_length / rates.eval_steps


def random_demos(task_name: str, n: int = 4000, seed: int = 0) -> Demonstrations:
    """Stand-in demonstrations of the task's shape, for timing alone (a probe's speed does not
    depend on what the demos hold)."""
    task = get_task(task_name)
    rng = np.random.default_rng(seed)
    episodes = np.repeat(np.arange(n // 1000), 1000)[:n]
    return Demonstrations(
        obs=rng.standard_normal((n, task.obs_dim)).astype(np.float32),
        actions=rng.uniform(-1, 1, (n, task.act_dim)).astype(np.float32),
        rewards=rng.standard_normal(n).astype(np.float32),
        next_obs=rng.standard_normal((n, task.obs_dim)).astype(np.float32),
        terminals=np.zeros(n, bool), episode_index=episodes.astype(np.int64),
        episode_returns=np.zeros(n // 1000), episode_lengths=np.full(n // 1000, 1000, np.int64),
        source="random (timing only)")
