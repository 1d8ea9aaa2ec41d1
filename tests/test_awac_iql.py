"""AWAC and IQL: the tanh-squashed Gaussian actor, each method's distinguishing term, a short
real Hopper-v5 run of each through the trainer, exact resume, and bad parameters refused.

Small networks (32 units) and one torch thread, as tests/test_baselines.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from algorithms.stochastic import TanhGaussianActor, weighted_log_likelihood_loss
from baselines.awac import AWAC
from baselines.iql import IQL, expectile_loss
from harness.core.rundir import ACTOR_FILE, CHECKPOINT_FILE
from harness.core.tasks import get_task
from harness.trial.config import ConfigError
from harness.trial.registry import ALGORITHMS
from harness.trial.trainer import Trainer
from tests.test_baselines import (
    ACT_DIM,
    OBS_DIM,
    assert_resume_equals_an_uninterrupted_run,
    fill,
    params,
    read_metrics,
    same,
    small_run,
)

TINY = {"actor_hidden": (32, 32), "critic_hidden": (32, 32), "batch_size": 32}


pytestmark = pytest.mark.usefixtures("one_thread")


def make(cls, seed: int = 0, **overrides):
    return cls(OBS_DIM, ACT_DIM, 1.0, cls.Config(**{**TINY, **overrides}), seed)


# ---------------------------------------------------------------------- the stochastic actor
@pytest.mark.parametrize("state_dependent_std", [False, True])
def test_tanh_gaussian_log_prob_matches_the_change_of_variables(state_dependent_std):
    torch.manual_seed(0)
    actor = TanhGaussianActor(OBS_DIM, ACT_DIM, (16,), act_limit=2.0, state_dependent_std=state_dependent_std)
    obs = torch.randn(64, OBS_DIM)
    actions, log_prob = actor.sample(obs, torch.Generator().manual_seed(1))
    assert actions.shape == (64, ACT_DIM) and actions.abs().max() < 2.0
    mean, log_std = actor.distribution(obs)
    u = torch.atanh(actions / 2.0)
    normal = torch.distributions.Normal(mean, log_std.exp())
    expected = (normal.log_prob(u) - torch.log(2.0 * (1 - torch.tanh(u) ** 2))).sum(-1)
    torch.testing.assert_close(log_prob, expected, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(actor.log_prob(obs, actions), expected, rtol=1e-3, atol=1e-3)
    torch.testing.assert_close(actor(obs), 2.0 * torch.tanh(mean))  # the deterministic action


def test_log_prob_of_actions_on_the_bounds_is_finite_and_clipped():
    actor = TanhGaussianActor(OBS_DIM, ACT_DIM, (16,), act_limit=1.0, action_eps=1e-4)
    obs = torch.randn(4, OBS_DIM)
    on_bound = torch.ones(4, ACT_DIM)
    inside = torch.full((4, ACT_DIM), 1 - 1e-4)
    assert torch.isfinite(actor.log_prob(obs, on_bound)).all()
    torch.testing.assert_close(actor.log_prob(obs, on_bound), actor.log_prob(obs, inside))
    with pytest.raises(ValueError, match="action_eps"):
        TanhGaussianActor(OBS_DIM, ACT_DIM, (16,), 1.0, action_eps=0.0)


def test_weighted_log_likelihood_and_its_gradient():
    log_prob = torch.tensor([-1.0, -2.0, 0.5], requires_grad=True)
    weights = torch.tensor([2.0, 0.5, 1.0], requires_grad=True)
    loss = weighted_log_likelihood_loss(log_prob, weights)
    assert loss.item() == pytest.approx(-(2.0 * -1.0 + 0.5 * -2.0 + 1.0 * 0.5) / 3)
    loss.backward()
    torch.testing.assert_close(log_prob.grad, -torch.tensor([2.0, 0.5, 1.0]) / 3)  # ∂L/∂log π = −w/B
    assert weights.grad is None  # the weights are held fixed


@pytest.mark.parametrize("cls", [AWAC, IQL])
def test_actor_loss_is_the_weighted_log_likelihood_of_the_buffer_actions(cls):
    algo = make(cls)
    fill(algo, 64)
    batch = algo.sample_batch()
    state = algo.torch_rng.get_state()
    loss, metrics = algo.actor_loss(batch)
    algo.torch_rng.set_state(state)  # AWAC's advantage draws a policy action: replay it
    w = algo.weights(algo.advantage(batch))
    log_prob = algo.actor.log_prob(batch.obs, batch.actions)
    assert loss.item() == pytest.approx(-(w * log_prob).mean().item(), rel=1e-5)
    assert metrics["losses/weight_max"] == pytest.approx(w.max().item(), rel=1e-5)
    # Its gradient is the sum over transitions of −w_i · ∇log π(a_i|s_i) / B, w fixed.
    algo.actor.zero_grad()
    loss.backward()
    grad = [p.grad.clone() for p in algo.actor.parameters()]
    algo.actor.zero_grad()
    for i in range(len(w)):
        (-(w[i] * algo.actor.log_prob(batch.obs[i : i + 1], batch.actions[i : i + 1])[0]) / len(w)).backward()
    for g, p in zip(grad, algo.actor.parameters()):
        torch.testing.assert_close(p.grad, g, rtol=1e-4, atol=1e-6)
    # The critics get no gradient from the actor loss.
    assert all(p.grad is None for p in algo.critics.parameters())


# ---------------------------------------------------------------------- AWAC
def test_awac_advantage_is_min_q_of_the_action_minus_min_q_of_a_policy_sample():
    algo = make(AWAC)
    fill(algo, 64)
    batch = algo.sample_batch()
    state = algo.torch_rng.get_state()
    advantage = algo.advantage(batch)
    algo.torch_rng.set_state(state)
    with torch.no_grad():
        policy_action, _ = algo.actor.sample(batch.obs, algo.torch_rng)
        q = algo.critics(batch.obs, batch.actions)  # (2, B)
        v = algo.critics(batch.obs, policy_action)
    expected = torch.minimum(q[0], q[1]) - torch.minimum(v[0], v[1])
    torch.testing.assert_close(advantage, expected)


def test_awac_weights_softmax_over_the_batch_or_clipped_exp():
    advantage = torch.tensor([0.0, 1.0, 2.0, 10.0])
    softmax = make(AWAC, awac_lambda=2.0).weights(advantage)
    e = np.exp(np.array([0.0, 0.5, 1.0, 5.0]))
    np.testing.assert_allclose(softmax.numpy(), 4 * e / e.sum(), rtol=1e-5)
    assert softmax.mean().item() == pytest.approx(1.0)  # B·softmax has mean 1
    clipped = make(AWAC, awac_lambda=2.0, weights="clip", exp_adv_max=100.0).weights(advantage)
    np.testing.assert_allclose(clipped.numpy(), np.minimum(e, 100.0), rtol=1e-5)
    assert clipped[-1].item() == 100.0  # exp(5) = 148 is clipped


def test_awac_target_uses_a_policy_sample_at_the_next_state():
    algo = make(AWAC)
    fill(algo, 64)
    batch = algo.sample_batch()
    state = algo.torch_rng.get_state()
    y = algo.td_target(batch)
    algo.torch_rng.set_state(state)
    with torch.no_grad():
        next_action, _ = algo.actor.sample(batch.next_obs, algo.torch_rng)
        q_next = algo.critics_target(batch.next_obs, next_action).min(dim=0).values
    torch.testing.assert_close(y, batch.rewards + 0.99 * (1 - batch.terminals) * q_next)


# ---------------------------------------------------------------------- IQL
def test_expectile_loss_against_a_hand_computed_value():
    u = torch.tensor([1.0, -2.0, 0.5, -0.5])
    # τ = 0.7: positive residuals weigh 0.7, negative 0.3.
    # (0.7·1 + 0.3·4 + 0.7·0.25 + 0.3·0.25) / 4 = 2.15 / 4
    assert expectile_loss(u, 0.7).item() == pytest.approx(0.5375)
    assert expectile_loss(u, 0.5).item() == pytest.approx(0.5 * (u**2).mean().item())  # τ = ½: half the MSE


def test_expectile_regression_lands_on_the_upper_expectile():
    # Minimising over a constant V: the τ-expectile of the samples, above their mean for τ > ½.
    q = torch.tensor([0.0, 1.0, 2.0, 10.0])
    v = torch.zeros((), requires_grad=True)
    opt = torch.optim.Adam([v], lr=0.05)
    for _ in range(3000):
        loss = expectile_loss(q - v, 0.7)
        opt.zero_grad()
        loss.backward()
        opt.step()
    # The 0.7-expectile e solves 0.7·Σ_{q>e}(q − e) = 0.3·Σ_{q<e}(e − q); e in [2, 10]:
    # 0.7·(10 − e) = 0.3·(3e − 3) → e = 7.9 / 1.6 = 4.9375.
    assert v.item() == pytest.approx(4.9375, abs=1e-2)


def test_iql_value_step_critic_target_and_weights():
    algo = make(IQL, expectile=0.7, beta=3.0)
    fill(algo, 64)
    batch = algo.sample_batch()
    with torch.no_grad():
        q_hat = algo.critics_target(batch.obs, batch.actions).min(dim=0).values
        v = algo.value(batch.obs)
    metrics = algo.update_value(batch)
    assert metrics["losses/value"] == pytest.approx(expectile_loss(q_hat - v, 0.7).item(), rel=1e-5)
    with torch.no_grad():
        y_expected = batch.rewards + 0.99 * (1 - batch.terminals) * algo.value(batch.next_obs)
        advantage_expected = q_hat - algo.value(batch.obs)
    torch.testing.assert_close(algo.td_target(batch), y_expected)  # Q from V's target
    torch.testing.assert_close(algo.advantage(batch), advantage_expected)
    advantage = torch.tensor([-1.0, 0.0, 1.0, 2.0])
    np.testing.assert_allclose(algo.weights(advantage).numpy(),
                               np.minimum(np.exp(3.0 * advantage.numpy()), 100.0), rtol=1e-6)


def test_one_update_moves_every_network_and_the_targets():
    for cls in (AWAC, IQL):
        algo = make(cls)
        fill(algo, 64)
        before = {name: params(getattr(algo, name)) for name in ("actor", "critics", "critics_target")}
        if cls is IQL:
            before["value"] = params(algo.value)
        metrics = algo.update()
        assert {"losses/actor", "losses/critic", "losses/advantage"} <= set(metrics)
        assert all(not same(p, params(getattr(algo, name))) for name, p in before.items())
        assert algo.updates == 1


# ---------------------------------------------------------------------- defaults and refusals
def test_defaults_follow_the_papers():
    awac = AWAC.Config()
    assert (awac.awac_lambda, awac.weights, awac.batch_size, awac.actor_hidden, awac.critic_hidden) == (
        1.0, "softmax", 1024, (256, 256, 256, 256), (256, 256))
    assert (awac.actor_lr, awac.critic_lr, awac.actor_weight_decay, awac.log_std_min, awac.log_std_max) == (
        3e-4, 3e-4, 1e-4, -6.0, 0.0)
    iql = IQL.Config()
    assert (iql.expectile, iql.beta, iql.exp_adv_max, iql.batch_size, iql.actor_hidden) == (
        0.7, 3.0, 100.0, 256, (256, 256))
    for cfg in (awac, iql):
        assert (cfg.num_critics, cfg.gamma, cfg.tau, cfg.start_steps) == (2, 0.99, 0.005, 0)
    for name in ("awac", "iql"):
        steps = {family: ALGORITHMS[name].make_config(get_task(f"{family}-v5"), {}).pretrain_steps
                 for family in ("Hopper", "Walker2d", "HalfCheetah", "Ant")}
        assert steps == {"Hopper": 10_000, "Walker2d": 20_000, "HalfCheetah": 30_000, "Ant": 10_000}
        assert ALGORITHMS[name].cls.uses_demos and "\n" not in ALGORITHMS[name].description


@pytest.mark.parametrize("algo, key, value, message", [
    ("awac", "awac_lambda", 0.0, "awac_lambda must be positive"),
    ("awac", "weights", "normalised", "weights 'normalised' is not one of"),
    ("awac", "exp_adv_max", -1.0, "exp_adv_max must be positive"),
    ("awac", "pretrain_steps", -5, "pretrain_steps must be 0 or more"),
    ("iql", "expectile", 1.0, "expectile must be in (0, 1)"),
    ("iql", "beta", -3.0, "beta must be positive"),
    ("iql", "log_std_min", 3.0, "need log_std_min < log_std_max"),
    ("iql", "action_eps", 0.0, "action_eps must be in (0, 1)"),
    ("iql", "num_critics", 0, "num_critics must be at least 1"),
    ("iql", "batch_size", "big", "is not a valid int"),
])
def test_bad_parameters_are_refused_with_one_line(algo, key, value, message):
    with pytest.raises(ConfigError) as info:
        ALGORITHMS[algo].make_config(get_task("Hopper-v5"), {key: value})
    text = str(info.value)
    assert message in text and "\n" not in text and key in text


# ---------------------------------------------------------------------- offline then online
def test_pretraining_on_the_demos_alone_then_online_with_them_kept(demos):
    for cls in (AWAC, IQL):
        algo = make(cls, pretrain_steps=30)
        metrics = algo.pretrain(demos)
        assert algo.updates == algo.pretrain_steps_done == 30 and metrics["steps"] == 30
        assert len(algo.replay) == algo.replay.demo_count == len(demos)
        assert {"actor", "critic", "advantage"} <= set(metrics)
        fill(algo, 10)
        assert len(algo.replay) == len(demos) + 10 and algo.replay.demo_count == len(demos)
        # Online it acts from the first step with the policy: samples, not uniform noise.
        s = demos.obs[0]
        a1, a2 = algo.act(s, explore=True), algo.act(s, explore=True)
        assert not np.array_equal(a1, a2) and np.array_equal(algo.act(s, False), algo.act(s, False))


# ---------------------------------------------------------------------- real runs via the Trainer
SMALL = {"actor_hidden": [32, 32], "critic_hidden": [32, 32], "batch_size": 32, "pretrain_steps": 20}


@pytest.mark.parametrize("algo", ["awac", "iql"])
def test_short_hopper_run_finishes_and_logs_pretraining_apart(algo, tmp_path, demos_dir):
    trainer = Trainer.create(small_run(algo, 250, demos_dir), SMALL, tmp_path / algo, progress=False)
    final = trainer.train()
    rows = read_metrics(tmp_path / algo)
    assert int(final["step"]) == 250 and len(rows) >= 2
    assert all(math.isfinite(float(r["eval/return_mean"])) for r in rows)
    for key in ("losses/critic", "losses/actor", "pretrain/critic"):
        assert math.isfinite(float(rows[-1][key]))
    # Figure 4's x-axis: `step` counts online steps only; the offline updates are their own column.
    assert float(rows[-1]["pretrain/steps"]) == 20 and int(rows[0]["step"]) <= 150
    state = torch.load(tmp_path / algo / CHECKPOINT_FILE, weights_only=True)
    assert state["algo"]["env_steps"] > 0 and state["algo"]["updates"] > 20
    actor = TanhGaussianActor(OBS_DIM, ACT_DIM, (32, 32), 1.0)
    actor.load_state_dict(torch.load(tmp_path / algo / ACTOR_FILE, weights_only=True))


@pytest.mark.parametrize("algo", ["awac", "iql"])
def test_resume_equals_an_uninterrupted_run(algo, tmp_path, demos_dir):
    assert_resume_equals_an_uninterrupted_run(algo, SMALL, tmp_path, demos_dir)
