"""The training loop on real Hopper-v5 runs: determinism, resume, time limits, files."""

from __future__ import annotations

import csv
import os
import signal
import time
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import pytest
import torch

from harness.core import tasks
from harness.core.rundir import NOT_DETERMINISTIC, read_status
from harness.trial import envs
from harness.trial.config import RunConfig
from harness.trial.trainer import Interrupted, Trainer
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
                   "charts/wall_time", "charts/sps", "charts/eval_time", "charts/checkpoint_time"):
        assert row[column] != "", column
    assert int(row["step"]) == 400
    assert float(row["buffer/size_e"]) >= 3996  # the four expert trajectories at least


def test_timing_columns_hold_each_rows_evaluation_and_checkpoints(tmp_path, demos_dir, monkeypatch):
    """``charts/eval_time`` is the row's own evaluation, ``charts/checkpoint_time`` the checkpoints
    written since the previous row: each is made to take a known minimum time here."""
    from harness.trial import trainer as trainer_module
    # a write of this run's small checkpoint takes ~15 ms: the pause dwarfs it even on a loaded machine
    eval_pause, save_pause, saved_at = 0.03, 0.5, []
    real_save = trainer_module.atomic_torch_save

    def slow_episodes(*args, **kwargs):
        time.sleep(eval_pause)
        return envs.run_episodes(*args, **kwargs)

    def slow_save(state, path):
        if isinstance(state, dict) and "loop" in state:  # a checkpoint, not the final actor
            saved_at.append(state["loop"]["step"])
            time.sleep(save_pause)
        real_save(state, path)

    monkeypatch.setattr(trainer_module, "run_episodes", slow_episodes)
    monkeypatch.setattr(trainer_module, "atomic_torch_save", slow_save)
    train(tiny_run(demos_dir), tmp_path / "r")
    with open(tmp_path / "r" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    previous_step, previous_wall = 0, 0.0
    for row in rows:
        step, wall = int(row["step"]), float(row["charts/wall_time"])
        # A checkpoint due at an evaluation's step is written after it: it counts in the next row.
        # Pre-training's, at step 0, is outside the training clock and counted nowhere.
        saves = sum(previous_step <= s < step for s in saved_at if s > 0)
        eval_time, checkpoint_time = float(row["charts/eval_time"]), float(row["charts/checkpoint_time"])
        assert eval_pause <= eval_time and eval_time + checkpoint_time < wall - previous_wall, row
        # the upper bound fails if a row also counted an earlier row's checkpoints
        assert saves * save_pause <= checkpoint_time < (saves + 1) * save_pause, (row, saves)
        previous_step, previous_wall = step, wall
    assert len(rows) >= 3 and sum(s > 0 for s in saved_at) >= 3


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


# ---------------------------------------------------------------------- stops: SIGINT, SIGTERM, request_stop
def stop_at(trainer: Trainer, step: int, signum: int = signal.SIGINT) -> None:
    """Ask ``trainer`` to stop right after the update of ``step`` (as a signal handler would)."""
    update = trainer.update

    def update_then_stop() -> None:
        update()
        if trainer.step == step:
            trainer.request_stop(signum)

    trainer.update = update_then_stop


def same_run(a: Path, b: Path) -> None:
    assert metrics(a) == metrics(b)
    actor_a = torch.load(a / "actor.pt", weights_only=True)
    actor_b = torch.load(b / "actor.pt", weights_only=True)
    assert all(torch.equal(actor_a[k], actor_b[k]) for k in actor_a)
    assert read_status(a) == read_status(b)


@pytest.mark.parametrize("algo, stop", [("asilfd", 337), ("asilfd", 101), ("sail", 450)])
def test_a_stop_inside_an_episode_saves_it_and_the_resumed_run_is_the_uninterrupted_one(tmp_path, demos_dir,
                                                                                        algo, stop):
    # checkpoint_every beyond the run: before the stop only checkpoint 0 (after pre-training) exists
    run = tiny_run(demos_dir, algo=algo, checkpoint_every=10_000)
    trainer = Trainer.create(run, dict(TINY_PARAMS), tmp_path / "stopped", progress=False)
    stop_at(trainer, stop, signal.SIGTERM)
    with pytest.raises(Interrupted) as e:
        trainer.train()
    assert e.value.step == stop and e.value.exit_code == 143 and e.value.checkpoint is not None
    assert f"at step {stop}: saved" in e.value.saved()
    assert read_status(tmp_path / "stopped") == {"status": "running", "step": stop}
    state = torch.load(tmp_path / "stopped" / "checkpoint.pt", weights_only=True)
    assert state["loop"]["step"] == stop and "episode" in state["loop"], "saved inside the episode"
    assert state["loop"]["next_checkpoint"] == 10_000
    rows_before = len(metrics(tmp_path / "stopped")) if stop > 200 else 0  # the first evaluation comes at ~200
    assert (tmp_path / "stopped" / "metrics.csv").exists() == (rows_before > 0)

    resumed = Trainer.resume(tmp_path / "stopped", progress=False)
    assert resumed.step == stop and (not rows_before or len(metrics(tmp_path / "stopped")) == rows_before)
    resumed.train()
    train(run, tmp_path / "whole")
    same_run(tmp_path / "stopped", tmp_path / "whole")


@pytest.mark.parametrize("evaluation", [2, 3])
def test_a_stop_during_an_evaluation_reruns_that_evaluation_on_resume(tmp_path, demos_dir, monkeypatch, evaluation):
    """Evaluations of two episodes (played together) at ~200, ~400 and the final one at 600: the
    stop comes at the third step of the second evaluation or of the final one."""
    from harness.trial import trainer as trainer_module

    run = tiny_run(demos_dir)
    trainer = Trainer.create(run, dict(TINY_PARAMS), tmp_path / "stopped", progress=False)
    calls = []
    real_episodes = trainer_module.run_episodes

    def counted(envs, policy, seeds, between_steps=None):
        calls.append(seeds)
        steps = []

        def between() -> None:
            steps.append(1)
            if len(calls) == evaluation and len(steps) == 3:
                trainer.request_stop()
            between_steps()

        return real_episodes(envs, policy, seeds, between)

    monkeypatch.setattr(trainer_module, "run_episodes", counted)
    with pytest.raises(Interrupted) as e:
        trainer.train()
    monkeypatch.setattr(trainer_module, "run_episodes", real_episodes)
    assert e.value.exit_code == 130 and len(calls) == evaluation
    rows = metrics(tmp_path / "stopped")
    assert len(rows) == evaluation - 1, "the cut evaluation wrote no row"
    state = torch.load(tmp_path / "stopped" / "checkpoint.pt", weights_only=True)
    assert ("episode" in state["loop"]) == (evaluation == 3)  # the final evaluation comes mid-episode
    assert state["loop"]["step"] == (600 if evaluation == 3 else e.value.step)

    Trainer.resume(tmp_path / "stopped", progress=False).train()
    train(run, tmp_path / "whole")
    same_run(tmp_path / "stopped", tmp_path / "whole")


def signal_after_update(trainer: Trainer, step: int, *signums: int) -> None:
    """``trainer`` sends itself each of ``signums`` after its update at ``step``, pausing after
    each so that a handler runs before the next."""
    update = trainer.update

    def update_then_signal() -> None:
        update()
        if trainer.step == step:
            for signum in signums:
                os.kill(os.getpid(), signum)
                time.sleep(0.5)

    trainer.update = update_then_signal


def test_a_signal_during_pre_training_stops_at_once_and_a_second_signal_does_too(tmp_path, demos_dir):
    run = tiny_run(demos_dir, steps=300)
    trainer = Trainer.create(run, dict(TINY_PARAMS), tmp_path / "pre", progress=False)
    pretrain = trainer.algo.pretrain

    def pretrain_signalled(demos):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)  # the handler runs here
        return pretrain(demos)

    trainer.algo.pretrain = pretrain_signalled
    with pytest.raises(Interrupted) as e:
        trainer.train()
    assert e.value.checkpoint is None and e.value.kept is None and e.value.exit_code == 130
    assert "nothing was saved" in e.value.saved()
    assert not (tmp_path / "pre" / "checkpoint.pt").exists()
    assert read_status(tmp_path / "pre") == {"status": "running", "step": 0}
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler, "the handlers are put back"

    # Online: the first SIGTERM asks for a stop, a second one before the next step stops at once.
    trainer = Trainer.create(run, dict(TINY_PARAMS), tmp_path / "twice", progress=False)
    signal_after_update(trainer, 150, signal.SIGTERM, signal.SIGTERM)
    with pytest.raises(Interrupted) as e:
        trainer.train()
    assert e.value.checkpoint is None and e.value.kept == 0 and e.value.exit_code == 143
    assert "the last checkpoint (step 0) is kept" in e.value.saved()
    assert read_status(tmp_path / "twice")["step"] == 0
    Trainer.resume(tmp_path / "twice", progress=False).train()
    train(run, tmp_path / "whole")
    same_run(tmp_path / "twice", tmp_path / "whole")


def test_a_run_started_with_sigint_ignored_keeps_ignoring_it(tmp_path, demos_dir):
    """A run the shell started in the background (SIGINT ignored, so that Ctrl-C at the terminal
    is not meant for it) trains through a SIGINT to the end, and leaves SIGINT ignored."""
    run = tiny_run(demos_dir, steps=300)
    trainer = Trainer.create(run, dict(TINY_PARAMS), tmp_path / "background", progress=False)
    signal_after_update(trainer, 150, signal.SIGINT)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        trainer.train()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
    assert read_status(tmp_path / "background") == {"status": "finished", "step": 300}


@pytest.mark.parametrize("task", ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5"])
def test_an_episode_in_flight_continues_bit_for_bit_on_every_task(tmp_path, task):
    """The simulator state a stop saves (``Trainer.episode_state``) continues every task's
    episode exactly: observations, rewards and ends of the next 200 steps."""
    import numpy as np

    run = RunConfig(algo="td3", task=task, demos="none", seed=5, steps=1000, threads=1, precision="fp32")
    first = Trainer.create(run, {"hidden": [8]}, tmp_path / "a", progress=False)
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (260, first.task.act_dim))
    first.obs, _ = first.env.reset(seed=5)
    for action in actions[:60]:
        first.obs = first.env.step(action)[0]
    first.episode_return = 12.5
    saved = torch.load(_save(first.episode_state(), tmp_path / "e.pt"), weights_only=True)
    expected = [first.env.step(a)[:4] for a in actions[60:]]
    second = Trainer.create(run, {"hidden": [8]}, tmp_path / "b", progress=False)
    second.env.reset(seed=5)
    second.restore_episode(second.checked_episode(saved, "episode"))
    assert second.episode_return == 12.5 and np.array_equal(second.obs, saved["obs"].numpy())
    got = [second.env.step(a)[:4] for a in actions[60:]]
    assert not any(te for _, _, te, _ in expected[:10]), "the saved episode runs on"
    for (o1, r1, te1, tr1), (o2, r2, te2, tr2) in zip(expected, got):
        assert np.array_equal(o1, o2) and r1 == r2 and te1 == te2 and tr1 == tr2


def _save(obj, path: Path) -> Path:
    torch.save(obj, path)
    return path
