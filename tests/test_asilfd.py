"""The update rules of the shared actor-critic and of A-SILfD, term by term."""

import io
import re

import numpy as np
import pytest
import torch

from algorithms.asilfd import ASILfD, ASILfDConfig
from algorithms.base import Batch, Demonstrations, Transition

OBS, ACT = 3, 2


def make(seed: int = 0, **overrides) -> ASILfD:
    cfg = ASILfDConfig(**{"hidden": (16, 16), "batch_size": 32, "start_steps": 0, **overrides})
    return ASILfD(OBS, ACT, 1.0, cfg, seed=seed)


def demos(n: int = 50, reward: float = 1.0) -> Demonstrations:
    rng = np.random.default_rng(1)
    return Demonstrations(
        obs=rng.normal(size=(n, OBS)).astype(np.float32),
        actions=rng.uniform(-1, 1, (n, ACT)).astype(np.float32),
        rewards=np.full(n, reward, np.float32),
        next_obs=rng.normal(size=(n, OBS)).astype(np.float32),
        terminals=np.zeros(n, bool),
        episode_index=np.zeros(n, np.int64),
        episode_returns=np.array([reward * n]),
        episode_lengths=np.array([n]),
    )


def fill_online(agent: ASILfD, n: int, reward: float = -1.0) -> None:
    rng = np.random.default_rng(2)
    for _ in range(n):
        agent.observe(Transition(rng.normal(size=OBS), rng.uniform(-1, 1, ACT), reward,
                                 rng.normal(size=OBS), False))


@pytest.mark.parametrize("ratio", [0.0, 0.25, 0.5, 0.75])
def test_batch_holds_exactly_ratio_times_b_experience_samples(ratio):
    agent = make(ratio=ratio, batch_size=64)
    agent.pretrain(demos(reward=1.0))  # B_e rewards are +1
    fill_online(agent, 200, reward=-1.0)  # B_m rewards are -1
    for _ in range(5):
        batch = agent.sample_batch()
        assert len(batch.rewards) == 64
        assert int((batch.rewards == 1.0).sum()) == round(ratio * 64)


def test_target_is_min_over_a_random_subset_of_m_target_critics():
    agent = make(num_critics=6, num_target_critics=3)
    # Make target critic i output the constant i + 1: zero weights, last bias i + 1.
    with torch.no_grad():
        for layer in agent.critics_target.layers:
            layer.weight.zero_()
            layer.bias.zero_()
        agent.critics_target.layers[-1].bias.copy_(torch.arange(1.0, 7.0).view(6, 1, 1))
    drawn = []
    original = agent.target_members

    def recording():
        members = original()
        drawn.append(members.tolist())
        return members

    agent.target_members = recording
    batch = Batch(torch.zeros(4, OBS), torch.zeros(4, ACT), torch.full((4,), 0.5),
                  torch.zeros(4, OBS), torch.tensor([0.0, 1.0, 0.0, 1.0]))
    for _ in range(20):
        y = agent.td_target(batch)
        members = drawn[-1]
        assert len(members) == 3 and len(set(members)) == 3
        q_min = min(members) + 1.0
        expected = torch.tensor([0.5 + 0.99 * q_min, 0.5, 0.5 + 0.99 * q_min, 0.5])
        torch.testing.assert_close(y, expected)
    assert len({tuple(sorted(m)) for m in drawn}) > 1, "the subset must be redrawn"


def test_target_noise_is_clipped():
    agent = make(target_noise=100.0, target_noise_clip=0.5)
    with torch.no_grad():  # target actor outputs 0
        agent.actor_target.net[-1].weight.zero_()
        agent.actor_target.net[-1].bias.zero_()
    seen = []

    class Probe(torch.nn.Module):
        def forward(self, obs, act, members=None, detach_params=False):
            seen.append(act.clone())
            return torch.zeros(len(members), len(obs))

    agent.critics_target = Probe()
    agent.td_target(Batch(torch.zeros(256, OBS), torch.zeros(256, ACT), torch.zeros(256),
                          torch.zeros(256, OBS), torch.zeros(256)))
    noise = seen[0]
    assert noise.abs().max() <= 0.5 + 1e-6
    assert (noise.abs() > 0.49).float().mean() > 0.9, "σ=100 clipped at 0.5: nearly all at the clip"


@pytest.mark.parametrize("truncation_terminal", [False, True])
def test_truncated_steps_bootstrap_terminated_steps_do_not(truncation_terminal):
    """Unless ``truncation_terminal`` (the authors' old-gym ``done``) makes truncation terminal,
    in B_m and in the trajectory that B_e would admit alike."""
    agent = make(truncation_terminal=truncation_terminal)
    for terminated, truncated in ((False, False), (True, False), (False, True)):
        agent.observe(Transition(np.zeros(OBS), np.zeros(ACT), 1.0, np.zeros(OBS), terminated, truncated))
    expected = [0.0, 1.0, float(truncation_terminal)]
    assert agent.replay.terminals[:3].tolist() == expected
    assert agent.trajectory.arrays()["terminals"].tolist() == expected


@pytest.mark.parametrize("policy_loss", ["normalised", "raw"])
def test_policy_loss_bc_term_and_its_gradient(policy_loss):
    agent = make(policy_loss=policy_loss, lambda_schedule="constant", lambda0=0.7)
    agent.pretrain(demos())
    fill_online(agent, 100)
    batch = agent.sample_batch()
    loss, _ = agent.actor_loss(batch)

    pi = agent.actor(batch.obs)
    q = agent.critics(batch.obs, pi).mean(0)
    if policy_loss == "normalised":
        q_term = -q.mean() / q.abs().mean().detach()
        bc = ((pi - batch.actions) ** 2).mean()
    else:
        q_term = -q.mean()
        bc = ((pi - batch.actions) ** 2).sum(-1).mean()
    torch.testing.assert_close(loss, q_term + 0.7 * bc)

    # The BC term's gradient with respect to the policy's actions: 2λ(π − a)/(B·A) (normalised).
    pi_leaf = pi.detach().requires_grad_(True)
    diff = pi_leaf - batch.actions
    term = 0.7 * ((diff**2).mean() if policy_loss == "normalised" else (diff**2).sum(-1).mean())
    (grad,) = torch.autograd.grad(term, pi_leaf)
    scale = batch.actions.numel() if policy_loss == "normalised" else len(batch.actions)
    torch.testing.assert_close(grad, 2 * 0.7 * diff.detach() / scale)

    # Constraint off: the BC term disappears.
    off = make(policy_loss=policy_loss, constraint=False)
    off.load_state_dict(agent.state_dict())
    loss_off, _ = off.actor_loss(batch)
    q_off = off.critics(batch.obs, off.actor(batch.obs)).mean(0)
    expected = -q_off.mean() / q_off.abs().mean() if policy_loss == "normalised" else -q_off.mean()
    torch.testing.assert_close(loss_off, expected)


def test_actor_update_leaves_critics_untouched():
    agent = make()
    agent.pretrain(demos())
    fill_online(agent, 100)
    before = [p.clone() for p in agent.critics.parameters()]
    agent.update_actor(agent.sample_batch())
    for b, p in zip(before, agent.critics.parameters()):
        assert p.grad is None
        torch.testing.assert_close(b, p)


def test_delayed_actor_updates_and_utd():
    agent = make(utd=3, policy_delay=2)
    fill_online(agent, 100)
    actor_updates = []
    original = agent.update_actor
    agent.update_actor = lambda batch: actor_updates.append(1) or original(batch)
    for _ in range(4):
        agent.update()
    assert agent.critic_updates == 12 and len(actor_updates) == 6


def test_admission_judges_the_episode_not_the_backlog():
    agent = make(be_policy="authors", be_return_threshold=None)
    agent.pretrain(demos(n=10, reward=1.0))  # one demo trajectory, return 10
    low, high = 1.0, 5.0
    for reward in (low, high):  # a rejected episode (return 3), then an admitted one (15)
        for _ in range(3):
            agent.observe(Transition(np.zeros(OBS), np.zeros(ACT), reward, np.zeros(OBS), False))
        agent.end_episode()
    assert agent.experience.insertions == 1
    assert len(agent.experience) == 10 + 3, "only the admitted episode's 3 transitions"

    buggy = make(be_policy="authors", be_return_threshold=None, authors_trajectory_bug=True)
    buggy.pretrain(demos(n=10, reward=1.0))
    for reward in (low, high):
        for _ in range(3):
            buggy.observe(Transition(np.zeros(OBS), np.zeros(ACT), reward, np.zeros(OBS), False))
        buggy.end_episode()
    assert len(buggy.experience) == 10 + 6, "the authors' code also moves the rejected episode"


def test_state_dict_round_trip_continues_identically():
    a = make()
    a.pretrain(demos())
    fill_online(a, 100)
    for _ in range(3):
        a.update()
    b = make(seed=1)  # other initialisation and generators: all must be overwritten
    blob = io.BytesIO()
    torch.save(a.state_dict(), blob)  # through bytes, as a checkpoint travels
    blob.seek(0)
    b.load_state_dict(torch.load(blob, weights_only=True))
    ma = [a.update() for _ in range(3)]
    mb = [b.update() for _ in range(3)]
    assert ma == mb


def test_authors_critic_init_is_a_normal_of_std_one_over_two_root_fan_in():
    """The authors' ``trunc_normal_(w, std=σ)`` keeps torch's absolute cut-offs ±2, which never
    bite at σ = 1/(2√in): the weights are N(0, σ²). Truncating at ±2σ instead (an earlier
    version of ours) shrinks the std to 0.88σ."""
    from algorithms.networks import EnsembleLinear

    torch.manual_seed(0)
    layer = EnsembleLinear(256, 256, 10, init="authors")
    sigma = 1 / (2 * 256**0.5)
    assert layer.weight.std().item() == pytest.approx(sigma, rel=0.02)
    assert layer.weight.abs().max().item() > 3 * sigma, "no truncation at ±2σ"
    assert torch.count_nonzero(layer.bias) == 0


@pytest.mark.parametrize("field, value, message", [
    ("exploration_noise", float("nan"), "exploration_noise must be 0 or more, got nan"),
    ("actor_lr", float("nan"), "actor_lr must be positive, got nan"),
    ("tau", 0.0, "tau must be in (0, 1], got 0.0"),
    ("gamma", 1.5, "gamma must be in [0, 1], got 1.5"),
    ("utd", 0, "utd must be at least 1, got 0"),
])
def test_the_shared_config_checks_name_the_field_and_refuse_nan(field, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ASILfDConfig(**{field: value})
