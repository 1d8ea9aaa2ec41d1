"""The training loop on real Hopper-v5 runs: determinism, resume, time limits, files."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import pytest
import torch

from harness import envs, tasks
from harness.config import RunConfig
from harness.rundir import NOT_DETERMINISTIC, read_status
from harness.trainer import Trainer
from tests.conftest import TINY_PARAMS


def tiny_run(demos_dir: Path, **overrides) -> RunConfig:
    values = dict(algo="asilfd", task="Hopper-v5", demos="expert", demos_dir=str(demos_dir),
                  seed=3, steps=600, eval_every=200, eval_episodes=2, checkpoint_every=150,
                  threads=1, precision="fp32")  # the same on every CI machine; bf16: test_precision
    return RunConfig(**{**values, **overrides})


def metrics(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in NOT_DETERMINISTIC} for row in csv.DictReader(f)]


def train(run: RunConfig, run_dir: Path, params=TINY_PARAMS, **kwargs) -> Trainer:
    trainer = Trainer.create(run, dict(params), run_dir, progress=False, **kwargs)
    trainer.train()
    return trainer


def test_same_seed_same_metrics_and_files(tmp_path, demos_dir):
    run = tiny_run(demos_dir)
    train(run, tmp_path / "a")
    train(run, tmp_path / "b")
    rows = metrics(tmp_path / "a")
    assert len(rows) >= 3 and rows == metrics(tmp_path / "b")
    for name in ("config.yaml", "metrics.csv", "checkpoint.pt", "actor.pt", "status.json"):
        assert (tmp_path / "a" / name).is_file(), name
    assert read_status(tmp_path / "a") == {"status": "finished", "step": 600}
    weights_a = torch.load(tmp_path / "a" / "actor.pt", weights_only=True)
    weights_b = torch.load(tmp_path / "b" / "actor.pt", weights_only=True)
    assert all(torch.equal(weights_a[k], weights_b[k]) for k in weights_a)
    # A different seed gives a different run.
    train(replace(run, seed=4), tmp_path / "c")
    assert metrics(tmp_path / "c") != rows


def test_metrics_rows_hold_the_documented_columns(tmp_path, demos_dir):
    train(tiny_run(demos_dir, steps=400), tmp_path / "r")
    with open(tmp_path / "r" / "metrics.csv", newline="") as f:
        row = list(csv.DictReader(f))[-1]
    for column in ("step", "eval/return_mean", "eval/return_std", "charts/lambda", "buffer/size_e",
                   "buffer/r_min", "buffer/mean_return_e", "buffer/insertions", "buffer/evictions",
                   "buffer/demo_share", "losses/critic", "losses/actor", "losses/q_mean",
                   "charts/wall_time", "charts/sps"):
        assert row[column] != "", column
    assert int(row["step"]) == 400
    assert float(row["buffer/size_e"]) >= 3996  # the four expert trajectories at least


def test_n_steps_then_resume_equals_2n_uninterrupted(tmp_path, demos_dir):
    run = tiny_run(demos_dir, steps=500)
    train(run, tmp_path / "split")
    resumed = Trainer.resume(tmp_path / "split", steps=1000, progress=False)
    assert 0 < resumed.step <= 500, "resumes from the last episode-boundary checkpoint"
    resumed.train()
    train(replace(run, steps=1000), tmp_path / "whole")
    assert metrics(tmp_path / "split") == metrics(tmp_path / "whole")
    a = torch.load(tmp_path / "split" / "actor.pt", weights_only=True)
    b = torch.load(tmp_path / "whole" / "actor.pt", weights_only=True)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_crash_mid_run_resumes_without_losing_or_duplicating_rows(tmp_path, demos_dir):
    run = tiny_run(demos_dir, steps=800)

    class Crash(Exception):
        pass

    def crash_on_third(row):
        if len(metrics(tmp_path / "crashed")) == 3:
            raise Crash

    with pytest.raises(Crash):
        train(run, tmp_path / "crashed", on_evaluation=crash_on_third)
    status = read_status(tmp_path / "crashed")
    assert status["status"] == "running" and status["step"] > 0, "progress is recorded at checkpoints"
    Trainer.resume(tmp_path / "crashed", progress=False).train()
    train(run, tmp_path / "clean")
    assert metrics(tmp_path / "crashed") == metrics(tmp_path / "clean")


class RecordEnds(gym.Wrapper):
    """Records the environment's own terminated / truncated flags, step by step."""

    def __init__(self, env):
        super().__init__(env)
        self.flags: list[tuple[bool, bool]] = []

    def step(self, action):
        out = self.env.step(action)
        self.flags.append((bool(out[2]), bool(out[3])))
        return out


@pytest.mark.parametrize("time_limit", [10, 1000])
def test_only_termination_is_terminal(tmp_path, demos_dir, monkeypatch, time_limit):
    monkeypatch.setitem(tasks.TASKS, "Hopper-v5", replace(tasks.TASKS["Hopper-v5"], max_episode_steps=time_limit))
    run = tiny_run(demos_dir, steps=300, eval_every=300, eval_episodes=1, demos="none")
    trainer = Trainer.create(run, {**TINY_PARAMS, "start_steps": 300}, tmp_path / "r", progress=False)
    trainer.env = recorder = RecordEnds(trainer.env)
    trainer.train()
    terminated = [t for t, _ in recorder.flags]
    assert trainer.algo.replay.terminals[:300].tolist() == [float(t) for t in terminated]
    if time_limit == 10:  # the authors' switch: truncation terminal too
        switched = Trainer.create(run, {**TINY_PARAMS, "start_steps": 300, "truncation_terminal": True},
                                  tmp_path / "switched", progress=False)
        switched.env = recorder_switched = RecordEnds(switched.env)
        switched.train()
        ends = [float(te or tr) for te, tr in recorder_switched.flags]
        assert switched.algo.replay.terminals[:300].tolist() == ends and sum(ends) == switched.episodes
    truncated_only = sum(tr and not te for te, tr in recorder.flags)
    if time_limit == 10:  # random actions rarely fall within 10 steps: mostly truncations
        assert truncated_only >= 20 and trainer.episodes == 30
    else:  # a random Hopper falls long before 1000 steps
        assert truncated_only == 0 and sum(terminated) == trainer.episodes > 3


def test_checkpoint_loads_without_pickle(tmp_path, demos_dir):
    train(tiny_run(demos_dir, steps=300), tmp_path / "r")
    state = torch.load(tmp_path / "r" / "checkpoint.pt", weights_only=True)
    assert {"algo", "env_rng", "loop"} <= set(state)
    assert state["loop"]["step"] <= 300


def random_policy_return(episodes: int = 5) -> float:
    env = envs.make_env(tasks.TASKS["Hopper-v5"])
    env.action_space.seed(0)
    returns = [envs.run_episode(env, lambda _: env.action_space.sample(), seed=k)[0] for k in range(episodes)]
    return sum(returns) / episodes


@pytest.mark.slow
@pytest.mark.parametrize("seed", [10, 20])
def test_asilfd_with_expert_demos_beats_a_random_policy_quickly(tmp_path, demos_dir, seed):
    """A real learning check: 3000 steps of A-SILfD on Hopper-v5 from expert demos.

    Small networks (64×64, two critics, two updates per step) keep this to seconds; B_e's share
    of the batch and the policy constraint carry the demonstrations into the policy. A random
    policy scores about 45 here; every seed must reach three times that. (Seeds 10–40 reached
    165, 786, 485 and 209 at their best evaluation: a single seed's curve is noisy at this size,
    so the bar is per seed and modest, not a 10× bar that one lucky seed clears.)
    """
    run = tiny_run(demos_dir, steps=3000, eval_every=1000, eval_episodes=5, seed=seed)
    params = {"hidden": [64, 64], "num_critics": 2, "start_steps": 500, "ratio": 0.5,
              "policy_delay": 1, "utd": 2}
    train(run, tmp_path / "learn", params=params)
    returns = [float(r["eval/return_mean"]) for r in metrics(tmp_path / "learn")]
    random_return = random_policy_return()
    assert random_return < 50
    assert max(returns) > max(120.0, 3 * random_return), (returns, random_return)
