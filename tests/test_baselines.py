"""Baselines: the term that distinguishes each, a short real run of each, and exact resume.

Every test is small (32-unit networks, a few hundred steps) and runs on one torch thread.
"""

from __future__ import annotations

import copy
import csv
import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
import torch

from algorithms.actor_critic import ActorCritic
from algorithms.base import Transition
from algorithms.networks import Actor
from baselines.redq import REDQ, REDQConfig
from baselines.redq_bc import REDQBC
from baselines.redq_lfd import REDQLfD
from baselines.td3 import TD3, TD3BCInit, TD3Config, TD3LfD
from baselines.td3_bc import TD3BC
from harness.commands.eval import load_policy
from harness.core.rundir import ACTOR_FILE, CHECKPOINT_FILE, METRICS_FILE, NOT_DETERMINISTIC
from harness.core.tasks import get_task
from harness.trial.config import RunConfig
from harness.trial.registry import ALGORITHMS
from harness.trial.trainer import PRETRAINED_EVALUATION, Trainer

BASELINES = tuple(name for name in ALGORITHMS if name != "asilfd")  # every registered method is covered
HOPPER = get_task("Hopper-v5")
OBS_DIM, ACT_DIM = HOPPER.obs_dim, HOPPER.act_dim
TINY = {"hidden": (32, 32), "batch_size": 32}

pytestmark = pytest.mark.usefixtures("one_thread")


def make(cls, seed: int = 0, **overrides):
    cfg = cls.Config(**{**TINY, "start_steps": 0, **overrides})
    return cls(OBS_DIM, ACT_DIM, 1.0, cfg, seed)


def fill(algo: ActorCritic, n: int, seed: int = 0) -> None:
    """Observe ``n`` random transitions."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        algo.observe(Transition(
            rng.normal(size=OBS_DIM).astype(np.float32), rng.uniform(-1, 1, ACT_DIM).astype(np.float32),
            float(rng.normal()), rng.normal(size=OBS_DIM).astype(np.float32), bool(rng.random() < 0.05),
        ))


def params(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def same(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b))


# ---------------------------------------------------------------------- registry and defaults
def test_every_baseline_is_registered_with_a_one_line_description():
    for name in BASELINES:
        entry = ALGORITHMS[name]
        assert entry.cls.name == name
        assert entry.description and "\n" not in entry.description
    assert not ALGORITHMS["redq"].cls.uses_demos and not ALGORITHMS["td3"].cls.uses_demos
    assert all(ALGORITHMS[n].cls.uses_demos for n in BASELINES if n not in ("redq", "td3"))


def test_defaults_follow_design():
    redq = REDQConfig()
    assert (redq.num_critics, redq.num_target_critics, redq.actor_q) == (10, 2, "mean")
    assert (redq.utd, redq.policy_delay, redq.start_steps, redq.actor_lr, redq.critic_lr) == (1, 2, 10_000, 1e-3, 1e-3)
    td3 = TD3Config()
    assert (td3.num_critics, td3.num_target_critics, td3.actor_q) == (2, 2, "first")
    assert (td3.actor_lr, td3.critic_lr, td3.batch_size, td3.start_steps) == (3e-4, 3e-4, 256, 25_000)
    assert (td3.target_noise, td3.target_noise_clip, td3.policy_delay, td3.exploration_noise) == (0.2, 0.5, 2, 0.1)
    assert REDQBC.Config().bc_steps == 10_000 and TD3BC.Config().alpha == 2.5
    steps = {family: ALGORITHMS["redq_lfd"].make_config(get_task(f"{family}-v5"), {}).pretrain_steps
             for family in ("Hopper", "Walker2d", "HalfCheetah", "Ant")}
    assert steps == {"Hopper": 10_000, "Walker2d": 20_000, "HalfCheetah": 30_000, "Ant": 10_000}


# ---------------------------------------------------------------------- REDQ: subset M and UTD
@pytest.mark.parametrize("m", [2, 3])
def test_redq_target_is_the_min_over_a_random_subset_of_m_critics(m):
    algo = make(REDQ, num_target_critics=m)
    fill(algo, 64)
    batch = algo.sample_batch()
    before = algo.torch_rng.get_state()
    y = algo.td_target(batch)
    # Replay the same draws by hand: the smoothing noise, then the subset.
    algo.torch_rng.set_state(before)
    eps = torch.randn(batch.actions.shape, generator=algo.torch_rng) * 0.2
    next_action = (algo.actor_target(batch.next_obs) + eps.clamp(-0.5, 0.5)).clamp(-1.0, 1.0)
    members = torch.randperm(10, generator=algo.torch_rng)[:m]
    assert len(set(members.tolist())) == m
    with torch.no_grad():
        q_all = algo.critics_target(batch.next_obs, next_action)  # (N, B)
    expected = batch.rewards + 0.99 * (1 - batch.terminals) * q_all[members].min(dim=0).values
    torch.testing.assert_close(y, expected)
    subsets = {tuple(sorted(algo.target_members().tolist())) for _ in range(20)}
    assert len(subsets) > 1 and all(len(s) == m for s in subsets)  # redrawn every update


def test_redq_utd_gives_that_many_critic_updates_per_env_step():
    algo = make(REDQ, utd=3, policy_delay=2)
    fill(algo, 64)
    actor_updates = []
    update_actor = algo.update_actor
    algo.update_actor = lambda batch: actor_updates.append(1) or update_actor(batch)
    algo.update()
    assert algo.critic_updates == 3 and len(actor_updates) == 1
    algo.update()
    assert algo.critic_updates == 6 and len(actor_updates) == 3


# ---------------------------------------------------------------------- TD3: delay, Q1, start
def test_td3_updates_the_actor_and_targets_every_second_critic_update():
    algo = make(TD3)
    fill(algo, 64)
    actor, actor_target, critics_target = params(algo.actor), params(algo.actor_target), params(algo.critics_target)
    critics = params(algo.critics)
    algo.update()
    assert not same(critics, params(algo.critics))
    assert same(actor, params(algo.actor)) and same(actor_target, params(algo.actor_target))
    assert same(critics_target, params(algo.critics_target))
    algo.update()
    assert not same(actor, params(algo.actor)) and not same(actor_target, params(algo.actor_target))
    assert not same(critics_target, params(algo.critics_target))


def test_td3_actor_maximises_the_first_critic_only():
    algo = make(TD3)
    fill(algo, 64)
    batch = algo.sample_batch()
    loss = algo.actor_loss(batch)[0].item()
    with torch.no_grad():
        algo.critics.layers[-1].bias[1] += 100.0  # the second critic
    assert algo.actor_loss(batch)[0].item() == loss
    with torch.no_grad():
        algo.critics.layers[-1].bias[0] += 100.0  # the first
    assert algo.actor_loss(batch)[0].item() == pytest.approx(loss - 100.0, rel=1e-5)


def test_td3_does_not_learn_during_its_random_start_steps():
    algo = make(TD3, start_steps=100)
    fill(algo, 100)
    assert algo.update() == {} and algo.critic_updates == 0
    fill(algo, 1)
    assert algo.update() and algo.critic_updates == 1
    eager = make(TD3, start_steps=100, update_during_start=True)
    fill(eager, 64)
    assert eager.update() and eager.critic_updates == 1


# ---------------------------------------------------------------------- BC pre-training
@pytest.mark.parametrize("cls", [REDQBC, TD3BCInit])
def test_bc_pretraining_lowers_the_bc_loss_on_the_demos(cls, demos):
    algo = make(cls, bc_steps=500, actor_lr=1e-3)
    fresh = make(cls, bc_steps=500, actor_lr=1e-3)
    obs, actions = torch.as_tensor(demos.obs), torch.as_tensor(demos.actions)

    def bc_loss() -> float:
        with torch.no_grad():
            return ((algo.actor(obs) - actions) ** 2).mean().item()

    before = bc_loss()
    metrics = algo.pretrain(demos)
    assert metrics["bc_loss_initial"] == pytest.approx(before)
    assert bc_loss() == pytest.approx(metrics["bc_loss"]) and metrics["bc_loss"] < 0.6 * before
    assert algo.pretrain_steps_done == 500
    assert same(params(algo.actor_target), params(algo.actor))  # the target starts cloned too
    assert same(params(algo.critics), params(fresh.critics))  # critics untouched
    assert len(algo.replay) == 0  # the demos are not used online


# ---------------------------------------------------------------------- LfD pre-training
@pytest.mark.parametrize("cls", [REDQLfD, TD3LfD])
def test_lfd_puts_the_demos_in_the_buffer_trains_on_them_and_keeps_them(cls, demos):
    algo = make(cls, pretrain_steps=20)
    metrics = algo.pretrain(demos)
    assert len(algo.replay) == algo.replay.demo_count == len(demos)
    np.testing.assert_array_equal(algo.replay.obs[: len(demos)], demos.obs)
    assert algo.critic_updates == algo.pretrain_steps_done == 20 and metrics["steps"] == 20
    assert {"critic", "actor", "q_mean"} <= set(metrics) and "bc" not in metrics  # no BC term
    fill(algo, 50)
    algo.update()
    assert len(algo.replay) == len(demos) + 50 and algo.replay.demo_count == len(demos)
    assert algo.stats()["buffer/demo_share_m"] == pytest.approx(len(demos) / (len(demos) + 50))


def test_methods_with_demos_do_nothing_offline_without_them():
    for cls in (REDQBC, REDQLfD, TD3BCInit, TD3LfD, TD3BC):
        algo = make(cls)
        assert algo.pretrain(None) == {} and algo.pretrain_steps_done == 0 and len(algo.replay) == 0


# ---------------------------------------------------------------------- TD3+BC
def test_td3_bc_normalises_every_observation_with_the_demo_statistics(demos):
    algo = make(TD3BC, pretrain_steps=0)
    algo.pretrain(demos)
    mean = demos.obs.astype(np.float64).mean(0)
    std = demos.obs.astype(np.float64).std(0) + 1e-3
    np.testing.assert_allclose(algo.obs_mean.numpy(), mean, rtol=1e-5)
    np.testing.assert_allclose(algo.obs_std.numpy(), std, rtol=1e-5)
    # Sampled batches: s and s' normalised, the buffer itself raw.
    state = copy.deepcopy(algo.rng.bit_generator.state)
    batch = algo.sample_batch()
    algo.rng.bit_generator.state = state
    raw = ActorCritic.sample_batch(algo)
    torch.testing.assert_close(batch.obs, (raw.obs - algo.obs_mean) / algo.obs_std)
    torch.testing.assert_close(batch.next_obs, (raw.next_obs - algo.obs_mean) / algo.obs_std)
    torch.testing.assert_close(batch.actions, raw.actions)
    # Acting: the actor sees the normalised observation.
    s = demos.obs[10]
    with torch.no_grad():
        expected = algo.actor(torch.as_tensor((s - mean) / std, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(algo.act(s, explore=False), expected, atol=1e-5)
    # The deployed actor has the normalisation folded in and acts on raw observations.
    deployed = Actor(OBS_DIM, ACT_DIM, (32, 32), 1.0)
    deployed.load_state_dict(algo.actor_state_dict())
    with torch.no_grad():
        np.testing.assert_allclose(deployed(torch.as_tensor(s)).numpy(), expected, atol=1e-5)
    # The statistics travel with the state.
    other = make(TD3BC, seed=1)
    other.load_state_dict(algo.state_dict())
    torch.testing.assert_close(other.obs_mean, algo.obs_mean)
    torch.testing.assert_close(other.obs_std, algo.obs_std)
    # normalise_obs=False: the identity.
    plain = make(TD3BC, pretrain_steps=0, normalise_obs=False)
    plain.pretrain(demos)
    assert torch.equal(plain.obs_mean, torch.zeros(OBS_DIM)) and torch.equal(plain.obs_std, torch.ones(OBS_DIM))


def test_td3_bc_actor_loss_weights_q_by_alpha_over_mean_abs_q(demos):
    algo = make(TD3BC, pretrain_steps=0, alpha=2.5)
    algo.pretrain(demos)
    batch = algo.sample_batch()
    loss, metrics = algo.actor_loss(batch)
    with torch.no_grad():
        pi = algo.actor(batch.obs)
        q1 = algo.critics(batch.obs, pi)[0]
    lam = 2.5 / q1.abs().mean()
    bc = ((pi - batch.actions) ** 2).mean()
    assert metrics["losses/q_lambda"] == pytest.approx(lam.item(), rel=1e-5)
    assert metrics["losses/bc"] == pytest.approx(bc.item(), rel=1e-5)
    assert loss.item() == pytest.approx((-lam * q1.mean() + bc).item(), rel=1e-5)
    # λ is detached, so scaling Q leaves the loss and the actor's gradient unchanged.
    algo.actor.zero_grad()
    loss.backward()
    grads = [p.grad.clone() for p in algo.actor.parameters()]
    with torch.no_grad():
        algo.critics.layers[-1].weight[0] *= 10.0
        algo.critics.layers[-1].bias[0] *= 10.0
    algo.actor.zero_grad()
    scaled, _ = algo.actor_loss(batch)
    scaled.backward()
    assert scaled.item() == pytest.approx(loss.item(), rel=1e-4)
    for g, p in zip(grads, algo.actor.parameters()):
        torch.testing.assert_close(p.grad, g, rtol=1e-4, atol=1e-6)


def test_td3_bc_pretrains_offline_then_acts_from_the_first_step(demos):
    assert TD3BC.Config().start_steps == 0
    algo = make(TD3BC, pretrain_steps=10)
    metrics = algo.pretrain(demos)
    assert algo.critic_updates == 10 and {"bc", "q_lambda"} <= set(metrics)
    assert len(algo.replay) == algo.replay.demo_count == len(demos)
    s = demos.obs[0]
    a1, a2 = algo.act(s, explore=True), algo.act(s, explore=True)
    with torch.no_grad():
        policy = algo.actor(algo.normalise(torch.as_tensor(s))).numpy()
    assert np.abs(a1 - policy).max() < 0.5 and not np.array_equal(a1, a2)  # π(s) + noise, not uniform


# ---------------------------------------------------------------------- real runs via the Trainer
SMALL = {"hidden": [32, 32], "actor_hidden": [32, 32], "critic_hidden": [32, 32], "batch_size": 32,
         "start_steps": 50}


def small_params(algo: str) -> dict:
    """SMALL's settings that the method has, and its offline phases cut short."""
    names = {f.name for f in fields(ALGORITHMS[algo].cls.Config)}
    return {**{k: v for k, v in SMALL.items() if k in names}, **offline(algo)}


def offline(algo: str) -> dict[str, int]:
    """Every offline phase of the method (bc_steps, pretrain_steps, ...) cut to 20 steps."""
    return {f.name: 20 for f in fields(ALGORITHMS[algo].cls.Config)
            if f.name.endswith("_steps") and f.name != "start_steps"}


def small_run(algo: str, steps: int, demos_dir: Path) -> RunConfig:
    return RunConfig(algo=algo, task="Hopper-v5", demos="expert", demos_dir=str(demos_dir), seed=3, steps=steps,
                     eval_every=100, eval_episodes=1, checkpoint_every=60, threads=1,
                     precision="fp32")


def read_metrics(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / METRICS_FILE, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("algo", BASELINES)
def test_short_hopper_run_finishes_and_logs(algo, tmp_path, demos_dir):
    trainer = Trainer.create(small_run(algo, 250, demos_dir), small_params(algo), tmp_path / algo,
                             progress=False)
    final = trainer.train()
    rows = read_metrics(tmp_path / algo)
    assert int(final["step"]) == 250 and len(rows) >= 2
    assert all(math.isfinite(float(r["eval/return_mean"])) for r in rows)
    assert "losses/critic" in rows[-1] and math.isfinite(float(rows[-1]["losses/critic"]))
    if offline(algo):
        assert any(k.startswith("pretrain/") for k in rows[-1])
    state = torch.load(tmp_path / algo / CHECKPOINT_FILE, weights_only=True)
    assert state["algo"]["env_steps"] > 0
    policy = load_policy(tmp_path / algo)  # actor.pt, as a user loads it
    assert policy.source.name == ACTOR_FILE
    action = policy(np.zeros(OBS_DIM, np.float32))
    assert action.shape == (ACT_DIM,) and np.all(np.abs(action) <= 1.0)


@pytest.mark.parametrize("algo", ["redq", "td3_bc"])
def test_resume_equals_an_uninterrupted_run(algo, tmp_path, demos_dir):
    assert_resume_equals_an_uninterrupted_run(algo, small_params(algo), tmp_path, demos_dir)


def assert_resume_equals_an_uninterrupted_run(algo: str, overrides: dict, tmp_path: Path, demos_dir: Path) -> None:
    """400 steps in one go and 200 + a resume to 400 give the same metrics and actor."""
    whole = tmp_path / "whole"
    Trainer.create(small_run(algo, 400, demos_dir), overrides, whole, progress=False).train()
    parts = tmp_path / "parts"
    Trainer.create(small_run(algo, 200, demos_dir), overrides, parts, progress=False).train()
    assert torch.load(parts / CHECKPOINT_FILE, weights_only=True)["loop"]["step"] > 0  # resumes mid-run
    Trainer.resume(parts, steps=400, progress=False).train()
    a, b = read_metrics(whole), read_metrics(parts)
    assert len(a) == len(b) >= 3
    columns = [c for c in a[0] if c not in NOT_DETERMINISTIC]
    assert set(columns) == {c for c in b[0] if c not in NOT_DETERMINISTIC}
    for row_a, row_b in zip(a, b):
        assert {c: row_a[c] for c in columns} == {c: row_b[c] for c in columns}
    actor_a = torch.load(whole / ACTOR_FILE, weights_only=True)
    actor_b = torch.load(parts / ACTOR_FILE, weights_only=True)
    assert all(torch.equal(actor_a[k], actor_b[k]) for k in actor_a)


def test_configs_reject_negative_offline_steps():
    with pytest.raises(ValueError, match="bc_steps"):
        REDQBC.Config(bc_steps=-1)
    with pytest.raises(ValueError, match="pretrain_steps"):
        TD3LfD.Config(pretrain_steps=-1)
    with pytest.raises(ValueError, match="alpha"):
        replace(TD3BC.Config(), alpha=-1.0)


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_an_update_reads_nothing_back_from_the_device(algo, demos_dir, monkeypatch):
    """On a GPU every ``.item()`` / ``float(tensor)`` of an update stalls until the update has run;
    the losses travel as tensors and are read once per evaluation (``RunningMeans``)."""
    from harness.demos import load_demos

    task = HOPPER
    spec = ALGORITHMS[algo]
    overrides = {k: v for k, v in {"start_steps": 0, "batch_size": 16}.items()
                 if k in {f.name for f in fields(spec.cls.Config)}}
    cfg = spec.make_config(task, {**small_params(algo), **overrides})
    algo_ = spec.cls(task.obs_dim, task.act_dim, 1.0, cfg, 0)
    algo_.pretrain(load_demos("expert", task, demos_dir) if spec.cls.uses_demos else None)
    rng = np.random.default_rng(0)
    for _ in range(64):
        algo_.observe(Transition(rng.normal(size=task.obs_dim).astype(np.float32),
                                 rng.uniform(-1, 1, task.act_dim).astype(np.float32), 1.0,
                                 rng.normal(size=task.obs_dim).astype(np.float32), False))

    def read_back(*_args):
        raise AssertionError("an update read a tensor back to the host")

    item, to_float, adam_step = torch.Tensor.item, torch.Tensor.__float__, torch.optim.Adam.step

    def host_step(self, *args, **kwargs):  # a non-fused Adam keeps its step count on the host
        torch.Tensor.item, torch.Tensor.__float__ = item, to_float
        try:
            return adam_step(self, *args, **kwargs)
        finally:
            torch.Tensor.item, torch.Tensor.__float__ = read_back, read_back

    monkeypatch.setattr(torch.optim.Adam, "step", host_step)
    monkeypatch.setattr(torch.Tensor, "item", read_back)
    monkeypatch.setattr(torch.Tensor, "__float__", read_back)
    metrics = [algo_.update() for _ in range(6)]
    monkeypatch.undo()
    assert any(isinstance(v, torch.Tensor) for m in metrics for v in m.values()), "losses stay tensors"


@pytest.mark.parametrize("algo", ["td3_bc_init", "iql"])
def test_the_policy_is_evaluated_after_its_offline_phase_without_touching_the_rest(algo, tmp_path, demos_dir,
                                                                                    monkeypatch):
    """``pretrain/eval_return``: the pre-trained policy's return, on a seed stream of its own, so a
    run with it logs exactly what a run without it logs."""
    run = small_run(algo, 200, demos_dir)
    Trainer.create(run, small_params(algo), tmp_path / "with", progress=False).train()
    original = Trainer.evaluation_returns
    monkeypatch.setattr(Trainer, "evaluation_returns", lambda self, evaluation: (
        [math.nan] if evaluation == PRETRAINED_EVALUATION else original(self, evaluation)))
    Trainer.create(run, small_params(algo), tmp_path / "without", progress=False).train()
    with_rows, without_rows = read_metrics(tmp_path / "with"), read_metrics(tmp_path / "without")
    assert all(math.isfinite(float(r["pretrain/eval_return"])) for r in with_rows)
    columns = [c for c in with_rows[0] if c not in NOT_DETERMINISTIC and c != "pretrain/eval_return"]
    assert [[r[c] for c in columns] for r in with_rows] == [[r[c] for c in columns] for r in without_rows]


def test_a_method_without_an_offline_phase_logs_no_pretrained_return(tmp_path, demos_dir):
    Trainer.create(small_run("td3", 150, demos_dir), small_params("td3"), tmp_path / "td3", progress=False).train()
    assert "pretrain/eval_return" not in read_metrics(tmp_path / "td3")[0]
