"""DAC, OPOLO and SAIL: the shared discriminator's terms, each method's distinguishing term on a
hand-made batch, a short real Hopper-v5 run of each, exact resume, and refused parameters.

Every test is small (32-unit networks, a few hundred steps) and runs on one torch thread.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from algorithms.base import Demonstrations, Transition
from algorithms.discriminator import (
    Discriminator,
    discriminator_loss,
    gradient_penalty,
    learned_reward,
)
from algorithms.networks import Actor
from baselines.dac import DAC
from baselines.opolo import OPOLO
from baselines.sail import SAIL
from harness.core.rundir import ACTOR_FILE, CHECKPOINT_FILE
from harness.core.tasks import get_task
from harness.trial.registry import ALGORITHMS
from harness.trial.trainer import Trainer
from tests.test_baselines import assert_resume_equals_an_uninterrupted_run, read_metrics, small_run
from tests.test_cli import one_line_error, run_cli

IMITATION = ("dac", "opolo", "sail")
CLASSES = {"dac": DAC, "opolo": OPOLO, "sail": SAIL}
OBS_DIM, ACT_DIM = 5, 2
TINY = {"hidden": (32, 32), "batch_size": 16, "start_steps": 0, "disc_hidden": (16, 16), "disc_every": 5,
        "disc_steps": 2}
SMALL = {"hidden": [32, 32], "batch_size": 32, "start_steps": 50, "disc_hidden": [32, 32], "disc_every": 50}
EXTRA = {"opolo": {"idm_pretrain_steps": 20, "idm_every": 50, "idm_steps": 5}}


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def make(cls, seed: int = 0, **overrides):
    extra = {"idm_pretrain_steps": 3, "idm_every": 5, "idm_steps": 2} if cls is OPOLO else {}
    cfg = cls.Config(**{**TINY, **extra, **overrides})
    return cls(OBS_DIM, ACT_DIM, 1.0, cfg, seed)


def hand_demos(returns: list[float], lengths: list[int], terminated: list[bool], seed: int = 0) -> Demonstrations:
    """Trajectories of random transitions with the given returns, lengths and endings."""
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    rewards = np.concatenate([np.full(k, r / k, np.float32) for r, k in zip(returns, lengths)])
    terminals = np.concatenate([np.r_[np.zeros(k - 1, bool), [t]] for k, t in zip(lengths, terminated)])
    return Demonstrations(
        obs=rng.normal(size=(n, OBS_DIM)).astype(np.float32),
        actions=rng.uniform(-1, 1, (n, ACT_DIM)).astype(np.float32),
        rewards=rewards,
        next_obs=rng.normal(size=(n, OBS_DIM)).astype(np.float32),
        terminals=terminals,
        episode_index=np.repeat(np.arange(len(lengths)), lengths),
        episode_returns=np.asarray(returns, np.float64),
        episode_lengths=np.asarray(lengths, np.int64),
    )


def fill(algo, n: int, seed: int = 1, reward: float | None = None, terminate_every: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for i in range(n):
        algo.observe(Transition(
            rng.normal(size=OBS_DIM).astype(np.float32), rng.uniform(-1, 1, ACT_DIM).astype(np.float32),
            float(rng.normal()) if reward is None else reward, rng.normal(size=OBS_DIM).astype(np.float32),
            bool(terminate_every and (i + 1) % terminate_every == 0),
        ))


# ---------------------------------------------------------------------- registry and defaults
def test_registered_with_one_line_descriptions_and_demos():
    for name in IMITATION:
        entry = ALGORITHMS[name]
        assert entry.cls.name == name and entry.cls.uses_demos
        assert entry.description and "\n" not in entry.description


def fields_of(cfg, names: str) -> tuple:
    return tuple(getattr(cfg, n) for n in names.split())


def test_defaults_follow_the_authors_code():
    dac = DAC.Config()
    assert fields_of(dac, "num_critics actor_q batch_size actor_lr start_steps") == (2, "first", 100, 3e-4, 10_000)
    assert fields_of(dac, "disc_hidden grad_penalty disc_entropy disc_every disc_steps") == ((256, 256), 10.0, 0.001,
                                                                                            500, 10)
    assert fields_of(dac, "env_reward_coef disc_reward_coef") == (0.0, 1.0)
    assert dac.reward_max == pytest.approx(-math.log(0.01), abs=1e-3)
    hopper = ALGORITHMS["opolo"].make_config(get_task("Hopper-v5"), {})
    assert fields_of(hopper, "alpha pi_reg actor_lr critic_lr disc_lr") == (0.01, 0.01, 1e-4, 1e-4, 1e-4)
    walker = ALGORITHMS["opolo"].make_config(get_task("Walker2d-v5"), {})
    assert fields_of(walker, "alpha pi_reg actor_lr batch_size target_noise") == (0.1, 0.1, 3e-4, 100, 0.1)
    assert walker.reward_max == pytest.approx(-math.log(1e-4), abs=1e-2)
    sail = SAIL.Config()
    assert fields_of(sail, "env_reward_coef disc_reward_coef teacher_capacity teacher_ratio") == (1.0, 0.1, 10, 0.5)
    assert fields_of(sail, "actor_lr batch_size exploration_noise disc_entropy dynamic") == (1e-3, 256, 0.2, 0.01, True)


# ---------------------------------------------------------------------- the shared discriminator
def test_gradient_penalty_is_the_squared_distance_of_the_gradient_norm_from_one():
    disc = Discriminator(1, 1, [2], state_only=False)  # x = (s, a) in R², f(x) = v·tanh(Wx + c) + d
    W = np.array([[1.0, -2.0], [0.5, 3.0]])
    c, v = np.array([0.1, -0.2]), np.array([2.0, -1.0])
    with torch.no_grad():
        disc.net[0].weight.copy_(torch.tensor(W))
        disc.net[0].bias.copy_(torch.tensor(c))
        disc.net[2].weight.copy_(torch.tensor(v)[None])
        disc.net[2].bias.fill_(0.7)
    x_e = torch.tensor([[0.3, -0.4], [1.0, 0.0]])
    x_p = torch.tensor([[-0.5, 0.2], [0.0, 2.0]])
    u = torch.tensor([[0.25], [0.9]])
    expected = []
    for i in range(2):
        x_hat = u[i, 0].item() * x_p[i].numpy() + (1 - u[i, 0].item()) * x_e[i].numpy()
        grad = W.T @ (v * (1 - np.tanh(W @ x_hat + c) ** 2))  # ∇_x f at x̂
        expected.append((np.linalg.norm(grad) - 1) ** 2)
    gp = gradient_penalty(disc, x_e, x_p, u)
    assert gp.item() == pytest.approx(np.mean(expected), rel=1e-5)
    # A linear discriminator f(x) = w·x has ∇f = w everywhere: the penalty is (‖w‖ − 1)².
    linear = Discriminator(1, 1, [], state_only=False)
    with torch.no_grad():
        linear.net[0].weight.copy_(torch.tensor([[3.0, 4.0]]))
    assert gradient_penalty(linear, x_e, x_p, u).item() == pytest.approx(16.0)
    # The penalty reaches the discriminator's weights (create_graph), so it is trained on.
    gradient_penalty(linear, x_e, x_p, u).backward()
    torch.testing.assert_close(linear.net[0].weight.grad, torch.tensor([[2 * 4 * 3 / 5, 2 * 4 * 4 / 5]]))


def test_discriminator_loss_terms_and_learned_reward():
    disc = Discriminator(1, 1, [], state_only=False)
    with torch.no_grad():
        disc.net[0].weight.copy_(torch.tensor([[1.0, 0.0]]))
        disc.net[0].bias.zero_()
    x_e, x_p = torch.tensor([[2.0, 0.0], [1.0, 5.0]]), torch.tensor([[-1.0, 1.0], [0.5, -3.0]])
    u = torch.full((2, 1), 0.5)
    loss, metrics = discriminator_loss(disc, x_e, x_p, u, grad_penalty=10.0, entropy=0.001)
    logit_e, logit_p = torch.tensor([2.0, 1.0]), torch.tensor([-1.0, 0.5])
    bce = -F.logsigmoid(logit_e).mean() - F.logsigmoid(-logit_p).mean()
    p = torch.sigmoid(torch.cat([logit_e, logit_p]))
    entropy = -(p * p.log() + (1 - p) * (1 - p).log()).mean()
    assert loss.item() == pytest.approx((bce - 0.001 * entropy).item(), rel=1e-5)  # ‖w‖ = 1: no penalty
    assert metrics["losses/disc_gp"] == pytest.approx(0.0, abs=1e-10)
    assert metrics["charts/disc_expert_acc"] == 1.0 and metrics["charts/disc_policy_acc"] == 0.5
    # r_D = −log(1 − D), clipped.
    logits = torch.tensor([-3.0, 0.0, 2.0, 30.0])
    expected = -torch.log(1 - torch.sigmoid(logits[:3]))
    r = learned_reward(logits, reward_max=4.605)
    torch.testing.assert_close(r[:3], expected)
    assert r[3].item() == pytest.approx(4.605)


@pytest.mark.parametrize("cls", [DAC, OPOLO, SAIL])
def test_discriminator_learns_to_tell_demos_from_the_agents_data(cls):
    demos = hand_demos([10.0, 10.0], [100, 100], [False, False])
    demos = Demonstrations(**{**demos.__dict__, "obs": demos.obs + 3.0, "next_obs": demos.next_obs + 3.0})
    algo = make(cls, disc_steps=200, disc_lr=1e-2, grad_penalty=1.0)
    algo.pretrain(demos)
    fill(algo, 200)
    metrics = algo.train_discriminator()
    assert algo.disc_updates == 200
    assert metrics["charts/disc_expert_acc"] > 0.9 and metrics["charts/disc_policy_acc"] > 0.9


# ---------------------------------------------------------------------- DAC: absorbing states, reward
def test_dac_turns_a_termination_into_a_transition_to_the_absorbing_state():
    algo = make(DAC)
    s, a, s1 = np.arange(OBS_DIM, dtype=np.float32), np.array([0.5, -0.5], np.float32), np.ones(OBS_DIM, np.float32)
    absorbing = np.r_[np.zeros(OBS_DIM), 1.0].astype(np.float32)
    algo.observe(Transition(s, a, 3.0, s1, False))  # an ordinary step
    algo.observe(Transition(s1, a, 2.0, s, True))  # terminated
    assert algo.env_steps == 2 and len(algo.replay) == 3  # + one absorbing self-loop
    r = algo.replay
    np.testing.assert_array_equal(r.obs[0], np.r_[s, 0.0])
    np.testing.assert_array_equal(r.next_obs[0], np.r_[s1, 0.0])
    np.testing.assert_array_equal(r.next_obs[1], absorbing)  # (s, a, s_a)
    np.testing.assert_array_equal(r.obs[2], absorbing)  # (s_a, 0, s_a)
    np.testing.assert_array_equal(r.next_obs[2], absorbing)
    np.testing.assert_array_equal(r.actions[2], np.zeros(ACT_DIM))
    assert r.terminals[:3].tolist() == [0.0, 0.0, 0.0]  # every one bootstraps
    # A time-limit truncation is not a termination: nothing absorbing is added.
    algo.observe(Transition(s, a, 1.0, s1, False))
    algo.end_episode()
    assert len(algo.replay) == 4 and r.obs[3, -1] == 0.0
    # The target of the absorbing transition bootstraps through Q'(s_a, ·).
    batch = algo.relabel(_batch(algo, [2]))
    state = algo.torch_rng.get_state()
    y = algo.td_target(batch)
    algo.torch_rng.set_state(state)
    eps = (torch.randn(batch.actions.shape, generator=algo.torch_rng) * 0.2).clamp(-0.5, 0.5)
    next_action = (algo.actor_target(batch.next_obs) + eps).clamp(-1, 1)
    with torch.no_grad():
        q_next = algo.critics_target(batch.next_obs, next_action).min(dim=0).values
    torch.testing.assert_close(y, batch.rewards + 0.99 * q_next)


def _batch(algo, idx):
    from algorithms.buffers import to_batch

    return to_batch([{k: torch.as_tensor(v) for k, v in algo.replay.gather(np.asarray(idx)).items()}])


def test_dac_adds_absorbing_states_to_terminated_demonstrations_only():
    algo = make(DAC)
    demos = hand_demos([5.0, 8.0], [7, 10], [True, False])
    metrics = algo.pretrain(demos)
    e = algo.expert
    assert len(e) == 18 and metrics["demo_transitions"] == 18  # 17 demo steps + 1 absorbing loop
    assert e.obs[:17, -1].tolist() == [0.0] * 17 and e.obs[17, -1] == 1.0
    assert e.next_obs[6, -1] == 1.0 and not e.next_obs[6, :-1].any()  # the terminated end → s_a
    assert e.next_obs[16, -1] == 0.0  # the truncated one keeps its successor
    assert not e.terminals[:18].any()
    # The flag is not standardised; the real features are, with the demos' statistics.
    assert algo.discriminator.obs_mean[-1].item() == 0.0 and algo.discriminator.obs_std[-1].item() == 1.0
    np.testing.assert_allclose(algo.discriminator.obs_mean[:-1].numpy(), demos.obs.mean(0), rtol=1e-5)


def test_dac_absorbing_terminal_marks_the_transitions_into_and_out_of_the_absorbing_state_terminal():
    """The authors' td3dac variant: the same rows as the paper's, the two absorbing ones terminal,
    so their TD target is r_D alone (no bootstrap into s_a)."""
    algo = make(DAC, absorbing_terminal=True)
    s, a = np.zeros(OBS_DIM, np.float32), np.array([0.5, -0.5], np.float32)
    algo.observe(Transition(s, a, 3.0, s, False))
    algo.observe(Transition(s, a, 2.0, s, True))
    assert algo.replay.terminals[:3].tolist() == [0.0, 1.0, 1.0]
    batch = algo.relabel(_batch(algo, [1, 2]))
    torch.testing.assert_close(algo.td_target(batch), batch.rewards)
    algo.pretrain(hand_demos([5.0, 8.0], [7, 10], [True, False]))
    e = algo.expert
    assert np.flatnonzero(e.terminals[:18]).tolist() == [6, 17]  # the terminated end and its loop


def test_dac_learns_from_the_discriminator_reward_alone():
    algo = make(DAC)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    fill(algo, 40, reward=1000.0)
    batch = algo.sample_batch()
    with torch.no_grad():
        logits = algo.discriminator(algo.discriminator.inputs(batch.obs, batch.actions, batch.next_obs))
    torch.testing.assert_close(batch.rewards, F.softplus(logits).clamp(max=algo.cfg.reward_max))
    assert batch.rewards.max().item() < 100


def test_dac_deployed_actor_acts_on_raw_observations():
    algo = make(DAC)
    deployed = Actor(OBS_DIM, ACT_DIM, (32, 32), 1.0)
    deployed.load_state_dict(algo.actor_state_dict())
    s = np.random.default_rng(0).normal(size=OBS_DIM).astype(np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(deployed(torch.as_tensor(s)).numpy(), algo.act(s, explore=False), atol=1e-6)


# ---------------------------------------------------------------------- OPOLO: dual objective, inverse action
def test_opolo_critic_loss_adds_the_dual_initial_value_term():
    algo = make(OPOLO, alpha=0.3, gamma=0.9)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    fill(algo, 40)
    batch = algo.sample_batch()
    state = algo.torch_rng.get_state()
    loss, metrics = algo.critic_loss(batch)
    algo.torch_rng.set_state(state)
    y = algo.td_target(batch)
    with torch.no_grad():
        q = algo.critics(batch.obs, batch.actions)
        q_pi = algo.critics(batch.obs, algo.actor(batch.obs)).min(dim=0).values
    td = ((q - y) ** 2).mean()
    dual = 2 * 0.3 * (1 - 0.9) * q_pi.mean()
    assert metrics["losses/dual_init"] == pytest.approx(dual.item(), rel=1e-5)
    assert loss.item() == pytest.approx((td + dual).item(), rel=1e-5)
    # The term pushes the critics down at the policy's actions and leaves the actor alone.
    algo.actor.zero_grad()
    loss.backward()
    assert all(p.grad is None for p in algo.actor.parameters())


def test_opolo_actor_loss_is_minus_the_dual_term_plus_the_inverse_action_regulariser():
    algo = make(OPOLO, alpha=0.3, gamma=0.9, pi_reg=0.7)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    fill(algo, 40)
    batch = algo.sample_batch()
    rng_state = copy.deepcopy(algo.rng.bit_generator.state)
    loss, metrics = algo.actor_loss(batch)
    algo.rng.bit_generator.state = rng_state
    idx = algo.expert.sample_indices(algo.rng, algo.cfg.batch_size)
    obs_e, next_obs_e = torch.as_tensor(algo.expert.obs[idx]), torch.as_tensor(algo.expert.next_obs[idx])
    with torch.no_grad():
        q_pi = algo.critics(batch.obs, algo.actor(batch.obs)).min(dim=0).values
        g = algo.inverse_action(obs_e, next_obs_e)
        reg = ((algo.actor(obs_e) - g) ** 2).mean()
    assert metrics["losses/inverse_action_reg"] == pytest.approx(reg.item(), rel=1e-5)
    assert loss.item() == pytest.approx((-2 * 0.3 * 0.1 * q_pi.mean() + 0.7 * reg).item(), rel=1e-5)
    algo.critics.zero_grad()
    loss.backward()
    assert all(p.grad is None for p in algo.critics.parameters())  # the critics are held fixed


def test_opolo_never_reads_the_demonstrated_actions():
    algo = make(OPOLO)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    assert np.isnan(algo.expert.actions[: len(algo.expert)]).all()
    assert algo.discriminator.state_only
    fill(algo, 60)
    metrics = {}
    for _ in range(12):
        metrics.update(algo.update())
    assert algo.disc_updates > 0 and all(math.isfinite(v) for v in metrics.values()), metrics
    assert all(torch.isfinite(p).all() for p in algo.actor.parameters())


def test_opolo_inverse_model_fits_the_agents_transitions():
    algo = make(OPOLO, idm_lr=1e-2, idm_l2=0.0)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    rng = np.random.default_rng(0)
    for _ in range(200):  # s' = s + (a, 0, 0, 0): the action is recoverable from (s, s')
        s, a = rng.normal(size=OBS_DIM).astype(np.float32), rng.uniform(-1, 1, ACT_DIM).astype(np.float32)
        algo.observe(Transition(s, a, 0.0, s + np.r_[a, np.zeros(OBS_DIM - ACT_DIM)].astype(np.float32), False))
    first = algo.train_inverse_model(1)["losses/inverse_model"]
    last = algo.train_inverse_model(300)["losses/inverse_model"]
    assert last < 0.1 * first


# ---------------------------------------------------------------------- SAIL: teacher buffer, mixed reward
def episode(algo, episode_return: float, length: int = 5, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(length):
        algo.observe(Transition(rng.normal(size=OBS_DIM).astype(np.float32), np.zeros(ACT_DIM, np.float32),
                                episode_return / length, rng.normal(size=OBS_DIM).astype(np.float32), False))
    algo.end_episode()


def test_sail_better_trajectories_replace_the_worst_in_the_teacher_buffer():
    algo = make(SAIL, teacher_capacity=3)
    algo.pretrain(hand_demos([10.0, 20.0, 30.0], [4, 4, 4], [False, False, False]))

    def held() -> list[float]:
        return sorted(round(t.episode_return) for t in algo.teacher.admission.trajectories)

    assert held() == [10, 20, 30] and algo.teacher.demo_share == 1.0 and algo.mixing
    episode(algo, 5.0)  # below the worst demonstration: rejected
    assert held() == [10, 20, 30] and algo.mixing
    episode(algo, 25.0)  # replaces the worst demonstration (10)
    assert held() == [20, 25, 30] and algo.teacher.evictions == 1
    assert not algo.mixing  # dynamic: teacher data leaves the batches once the agent got in
    episode(algo, 15.0)  # below the new worst (20): rejected
    assert held() == [20, 25, 30]
    episode(algo, 40.0)  # replaces 20, the worst remaining demonstration
    assert held() == [25, 30, 40] and algo.teacher.insertions == 2
    assert algo.teacher.demo_share == pytest.approx(4 / 14)  # one demo (4 steps) and two episodes of 5
    assert len(algo.trajectory) == 0
    static = make(SAIL, teacher_capacity=3, dynamic=False)
    static.pretrain(hand_demos([10.0], [4], [False]))
    episode(static, 25.0)
    assert static.mixing


def test_sail_batches_mix_teacher_and_replay_data_and_rewards():
    algo = make(SAIL, batch_size=16)
    algo.pretrain(hand_demos([100.0], [40], [False]))
    fill(algo, 40, reward=-7.0)
    state = copy.deepcopy(algo.rng.bit_generator.state)
    batch = algo.sample_batch()
    algo.rng.bit_generator.state = state
    idx_m = algo.replay.sample_indices(algo.rng, 8)
    idx_t = algo.teacher.storage.sample_indices(algo.rng, 8)
    torch.testing.assert_close(batch.obs[:8], torch.as_tensor(algo.teacher.storage.obs[idx_t]))
    torch.testing.assert_close(batch.obs[8:], torch.as_tensor(algo.replay.obs[idx_m]))
    with torch.no_grad():
        r_d = F.softplus(algo.discriminator(algo.discriminator.inputs(batch.obs, batch.actions, batch.next_obs)))
    r_env = torch.tensor([100.0 / 40] * 8 + [-7.0] * 8)
    torch.testing.assert_close(batch.rewards, r_env + 0.1 * r_d)
    algo.mixing = False
    batch = algo.sample_batch()
    assert (batch.obs[:, None, :] == torch.as_tensor(algo.replay.obs[:40])[None]).all(-1).any(-1).all()


# ---------------------------------------------------------------------- training cadence and demos
def test_discriminator_trains_first_then_every_disc_every_learning_steps():
    algo = make(DAC, disc_every=5, disc_steps=2)
    algo.pretrain(hand_demos([5.0], [50], [False]))
    fill(algo, 16)
    assert algo.update() == {} and algo.disc_updates == 0  # not ready: B_m holds one batch only
    fill(algo, 1)
    algo.update()
    assert algo.disc_updates == 2 and algo.critic_updates == 1  # trained before the first critic update
    for _ in range(4):
        fill(algo, 1)
        algo.update()
    assert algo.disc_updates == 2
    fill(algo, 1)
    algo.update()
    assert algo.disc_updates == 4


@pytest.mark.parametrize("cls", [DAC, OPOLO, SAIL])
def test_refuses_to_run_without_demonstrations(cls):
    with pytest.raises(ValueError, match="cannot run without them"):
        make(cls).pretrain(None)


# ---------------------------------------------------------------------- real runs via the Trainer
def overrides(algo: str) -> dict:
    return {**SMALL, **EXTRA.get(algo, {})}


@pytest.mark.parametrize("algo", IMITATION)
def test_short_hopper_run_finishes_and_logs(algo, tmp_path, demos_dir):
    final = Trainer.create(small_run(algo, 250, demos_dir), overrides(algo), tmp_path / algo, progress=False).train()
    rows = read_metrics(tmp_path / algo)
    assert int(final["step"]) == 250 and len(rows) >= 2
    assert all(math.isfinite(float(r["eval/return_mean"])) for r in rows)
    assert math.isfinite(float(rows[-1]["losses/critic"]))
    for key in ("losses/disc", "losses/disc_gp", "charts/disc_expert_acc"):  # logged where D trained
        values = [float(r[key]) for r in rows if r.get(key)]
        assert values and all(math.isfinite(v) for v in values), key
    assert float(rows[-1]["charts/disc_updates"]) > 0
    state = torch.load(tmp_path / algo / CHECKPOINT_FILE, weights_only=True)
    assert {"discriminator", "disc_optimizer", "expert"} <= set(state["algo"])
    actor = Actor(get_task("Hopper-v5").obs_dim, get_task("Hopper-v5").act_dim, (32, 32), 1.0)
    actor.load_state_dict(torch.load(tmp_path / algo / ACTOR_FILE, weights_only=True))


@pytest.mark.parametrize("algo", IMITATION)
def test_resume_equals_an_uninterrupted_run(algo, tmp_path, demos_dir):
    assert_resume_equals_an_uninterrupted_run(algo, overrides(algo), tmp_path, demos_dir)
    state = torch.load(tmp_path / "parts" / CHECKPOINT_FILE, weights_only=True)["algo"]
    assert state["disc_updates"] > 0  # the discriminator's state travelled through the resume
    assert "losses/disc" in read_metrics(tmp_path / "parts")[-1]


# ---------------------------------------------------------------------- bad parameters
@pytest.mark.parametrize("algo, setting, needle", [
    ("dac", "grad_penalty=-1", "grad_penalty must be 0 or more"),
    ("dac", "disc_every=0", "disc_every must be at least 1"),
    ("dac", "truncation_terminal=true", "truncation_terminal does not apply to dac"),
    ("opolo", "alpha=-0.5", "alpha must be 0 or more"),
    ("opolo", "idm_lr=0", "idm_lr must be positive"),
    ("sail", "teacher_ratio=1.0", "teacher_ratio must be in [0, 1)"),
    ("sail", "teacher_capacity=0", "teacher_capacity and teacher_max_transitions must be at least 1"),
    ("sail", "reward_max=0", "reward_max must be positive"),
])
def test_bad_parameters_get_a_one_line_error(capsys, tmp_path, algo, setting, needle, demos_dir):
    code, _, err = run_cli(capsys, "run", "--algo", algo, "--set", setting, "--out", str(tmp_path / "r"),
                           "--demos-dir", str(demos_dir), "--no-progress")
    one_line_error(code, err, needle)
    assert not (tmp_path / "r").exists()


def test_demos_none_gets_a_one_line_error(capsys, tmp_path, demos_dir):
    code, _, err = run_cli(capsys, "run", "--algo", "sail", "--demos", "none", "--steps", "10", "--threads", "1",
                           "--out", str(tmp_path / "r"), "--no-progress")
    one_line_error(code, err, "sail imitates demonstrations and cannot run without them")
