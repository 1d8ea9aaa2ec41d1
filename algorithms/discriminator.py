"""The adversarial-imitation pieces DAC, OPOLO and SAIL share: one discriminator network, its
loss with the gradient penalty, the learned reward, and the mixin that trains it and relabels
every mini-batch with that reward.

A discriminator D(x) = σ(f(x)) tells demonstrated inputs (label 1) from the agent's (label 0);
x = (s, a) for DAC and SAIL, x = (s, s') for the state-only OPOLO. Per discriminator update,
on b demonstrated inputs x_E and b inputs x_π from the agent's replay buffer
(GAIL, Ho & Ermon 2016; gradient penalty as in DAC, Kostrikov et al. ICLR 2019, after WGAN-GP):

    L_D = BCE(f(x_E), 1) + BCE(f(x_π), 0) − c_H · H(D) + c_GP · mean (‖∇_x̂ f(x̂)‖₂ − 1)²
    x̂  = u · x_π + (1 − u) · x_E,   u ~ U(0, 1) per sample

with H(D) the mean Bernoulli entropy of D over both batches (the authors' GAIL code). The
reward of a transition, written with the logit so that it is stable where D → 1, is

    r_D(x) = −log(1 − D(x)) = softplus(f(x)),   clipped at ``reward_max``

and the mini-batch reward is r = env_reward_coef · r_env + disc_reward_coef · r_D (DAC and
OPOLO: r_D alone; SAIL: r_env + 0.1 · r_D).

The authors' networks (illidanlab/opolo-code ``gail/adversary.py``, ``gail/gaifo.py``; the SAIL
repository's copy): two tanh layers of 256; observations standardised, there with running
statistics, here with the demonstrations' fixed mean and std (docs/algorithms.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from algorithms import config_checks as checks
from algorithms.actor_critic import ActorCritic
from algorithms.base import Batch, Demonstrations, Metrics
from algorithms.buffers import ReplayBuffer
from algorithms.networks import mlp

STD_EPS = 1e-3  # added to the demos' std, as TD3+BC does: a constant demo feature must not blow up


@dataclass(frozen=True)
class DiscriminatorConfig:
    """The discriminator's fields; a config mixin listed before the algorithm's config."""

    disc_hidden: tuple[int, ...] = (256, 256)
    """discriminator hidden layers (tanh; the authors' 256-256)"""
    disc_lr: float = 3e-4
    """discriminator Adam learning rate"""
    disc_every: int = 500
    """environment steps between discriminator trainings (the authors' train_discriminator_freq)"""
    disc_steps: int = 10
    """discriminator gradient steps per training (the authors' d_gradient_steps)"""
    grad_penalty: float = 10.0
    """c_GP, weight of the gradient penalty"""
    disc_entropy: float = 0.001
    """c_H, weight of the entropy bonus of D"""
    reward_max: float = 4.605
    """clip of r_D = −log(1 − D) (DAC's authors clip D at 0.99: −log 0.01)"""
    env_reward_coef: float = 0.0
    """weight of the environment reward in the mini-batch reward"""
    disc_reward_coef: float = 1.0
    """weight of the learned reward r_D in the mini-batch reward"""

    def __post_init__(self) -> None:
        super().__post_init__()  # type: ignore[misc]  # the algorithm's config, next in the MRO
        if not self.disc_hidden or min(self.disc_hidden) < 1:
            raise ValueError(f"disc_hidden must be one or more positive layer sizes, got {self.disc_hidden}")
        checks.at_least_one(self, "disc_every", "disc_steps")
        checks.positive(self, "disc_lr", "reward_max")
        checks.non_negative(self, "grad_penalty", "disc_entropy", "env_reward_coef", "disc_reward_coef")


class Discriminator(nn.Module):
    """f(s, y) → logit of D, y = a (``state_only=False``) or y = s' (``state_only=True``).

    s (and s' when state-only) are standardised with statistics set once from the demos
    (``set_obs_stats``); they are buffers, so they travel in ``state_dict``.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], state_only: bool):
        super().__init__()
        self.state_only = state_only
        self.net = mlp([obs_dim + (obs_dim if state_only else act_dim), *hidden, 1], nn.Tanh)
        self.register_buffer("obs_mean", torch.zeros(obs_dim))
        self.register_buffer("obs_std", torch.ones(obs_dim))

    def set_obs_stats(self, mean: np.ndarray, std: np.ndarray) -> None:
        self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32))

    def inputs(self, obs: torch.Tensor, actions: torch.Tensor | None, next_obs: torch.Tensor) -> torch.Tensor:
        """x for a batch of transitions: (B, obs_dim + act_dim), or (B, 2·obs_dim) state-only
        (``actions`` unused, may be None)."""
        s = (obs - self.obs_mean) / self.obs_std
        if self.state_only:
            y = (next_obs - self.obs_mean) / self.obs_std
        else:
            assert actions is not None
            y = actions
        return torch.cat([s, y], dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)  # (B,) logits


def gradient_penalty(disc: Discriminator, x_expert: torch.Tensor, x_policy: torch.Tensor,
                     u: torch.Tensor) -> torch.Tensor:
    """mean over the batch of (‖∇_x̂ f(x̂)‖₂ − 1)², x̂ = u·x_π + (1 − u)·x_E, u: (B, 1)."""
    assert x_expert.shape == x_policy.shape and u.shape == (len(x_expert), 1), (x_expert.shape, u.shape)
    x_hat = (u * x_policy + (1 - u) * x_expert).requires_grad_(True)
    (grad,) = torch.autograd.grad(disc(x_hat).sum(), x_hat, create_graph=True)
    return ((grad.norm(dim=-1) - 1.0) ** 2).mean()


def bernoulli_entropy(logits: torch.Tensor) -> torch.Tensor:
    """Entropy of Bernoulli(σ(logits)), elementwise: (1 − σ(x))·x − log σ(x)."""
    return (1 - torch.sigmoid(logits)) * logits - F.logsigmoid(logits)


def discriminator_loss(disc: Discriminator, x_expert: torch.Tensor, x_policy: torch.Tensor, u: torch.Tensor,
                       grad_penalty: float, entropy: float) -> tuple[torch.Tensor, Metrics]:
    """L_D of the module docstring, and its terms."""
    logit_e, logit_p = disc(x_expert), disc(x_policy)  # (B,), (B,)
    expert_loss = F.binary_cross_entropy_with_logits(logit_e, torch.ones_like(logit_e))
    policy_loss = F.binary_cross_entropy_with_logits(logit_p, torch.zeros_like(logit_p))
    h = bernoulli_entropy(torch.cat([logit_e, logit_p])).mean()
    gp = gradient_penalty(disc, x_expert, x_policy, u)
    loss = expert_loss + policy_loss - entropy * h + grad_penalty * gp
    return loss, {
        "losses/disc": loss.detach(),
        "losses/disc_gp": gp.detach(),
        "charts/disc_expert_acc": (logit_e > 0).float().mean(),
        "charts/disc_policy_acc": (logit_p < 0).float().mean(),
    }


def learned_reward(logits: torch.Tensor, reward_max: float) -> torch.Tensor:
    """r_D = −log(1 − σ(logits)) = softplus(logits), clipped at ``reward_max``."""
    return F.softplus(logits).clamp(max=reward_max)


def demo_buffer(obs_dim: int, act_dim: int, data: dict[str, np.ndarray]) -> ReplayBuffer:
    """A replay buffer holding exactly ``data`` (demonstration transitions)."""
    buffer = ReplayBuffer(obs_dim, act_dim, max(len(data["obs"]), 1))
    buffer.extend(data)
    return buffer


class AdversarialImitation(ActorCritic):
    """Mixin over ``ActorCritic``: owns a ``Discriminator``, trains it every ``disc_every``
    learning steps (first at the first one, so no batch is ever labelled by an untrained D),
    and replaces each sampled batch's reward by r = env_reward_coef·r_env + disc_reward_coef·r_D.

    A method lists it before its algorithm, ``class DAC(AdversarialImitation, TD3)``, and sets
    ``state_only``. ``pretrain`` puts the demonstrations into ``expert``, the buffer the
    discriminator's demonstrated inputs are drawn from (SAIL overrides ``expert_buffer``).
    """

    uses_demos = True
    state_only: bool = False
    cfg: Any  # the algorithm's config with DiscriminatorConfig's fields

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: Any, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.discriminator = Discriminator(self.obs_dim, act_dim, cfg.disc_hidden, self.state_only).to(self.device)
        self.disc_optimizer = torch.optim.Adam(self.discriminator.parameters(), lr=cfg.disc_lr)
        self.expert = ReplayBuffer(self.obs_dim, act_dim, 1)
        self.learning_steps = 0  # update() calls that trained (the discriminator's clock)
        self.disc_updates = 0

    def expert_buffer(self) -> ReplayBuffer:
        return self.expert

    def require_demos(self, demos: Demonstrations | None) -> Demonstrations:
        if demos is None or len(demos) == 0:
            raise ValueError(f"{self.name or type(self).__name__} imitates demonstrations and cannot run without "
                             "them (demos: none)")
        return demos

    def demo_arrays(self, demos: Demonstrations) -> dict[str, np.ndarray]:
        """The demonstrations as buffer rows (DAC adds its absorbing states here)."""
        return demos.buffer_arrays()

    def obs_stats(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std that standardise the discriminator's observations."""
        return obs.mean(0), obs.std(0) + STD_EPS

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        data = self.demo_arrays(self.require_demos(demos))
        self.expert = demo_buffer(self.obs_dim, self.act_dim, data)
        self.discriminator.set_obs_stats(*self.obs_stats(data["obs"]))
        return {"demo_transitions": float(len(self.expert))}

    # ----------------------------------------------------------------- the discriminator
    def update(self) -> Metrics:
        if not self.ready():
            return {}
        metrics: Metrics = {}
        if self.learning_steps % self.cfg.disc_every == 0:
            metrics.update(self.train_discriminator())
        self.learning_steps += 1
        return {**metrics, **super().update()}

    def train_discriminator(self) -> Metrics:
        """``disc_steps`` updates of D on b demonstrated and b replay inputs; the last one's metrics."""
        b = self.cfg.batch_size
        metrics: Metrics = {}
        for _ in range(self.cfg.disc_steps):
            expert = self.expert_buffer()
            x_e = self.disc_inputs(self.draw(expert, b))
            x_p = self.disc_inputs(self.draw(self.replay, b))
            u = torch.rand((b, 1), generator=self.torch_rng, device=self.device)
            loss, metrics = discriminator_loss(self.discriminator, x_e, x_p, u, self.cfg.grad_penalty,
                                               self.cfg.disc_entropy)
            self.disc_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.disc_optimizer.step()
            self.disc_updates += 1
        return metrics

    def disc_inputs(self, rows: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.discriminator.inputs(rows["obs"], rows["actions"], rows["next_obs"])

    # ----------------------------------------------------------------- relabelled batches
    def relabel(self, batch: Batch) -> Batch:
        """The batch with r = env_reward_coef · r_env + disc_reward_coef · r_D."""
        with torch.no_grad():
            logits = self.discriminator(self.discriminator.inputs(batch.obs, batch.actions, batch.next_obs))
            r_d = learned_reward(logits, self.cfg.reward_max)  # (B,)
        assert r_d.shape == batch.rewards.shape, (r_d.shape, batch.rewards.shape)
        return batch._replace(rewards=self.cfg.env_reward_coef * batch.rewards + self.cfg.disc_reward_coef * r_d)

    def sample_batch(self) -> Batch:
        return self.relabel(super().sample_batch())

    # ----------------------------------------------------------------- state
    def stats(self) -> dict[str, float]:
        return {**super().stats(), "buffer/size_expert": float(len(self.expert_buffer())),
                "charts/disc_updates": float(self.disc_updates)}

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "expert": self.expert.state_dict(),
            "discriminator": self.discriminator.state_dict(),
            "disc_optimizer": self.disc_optimizer.state_dict(),
            "learning_steps": self.learning_steps,
            "disc_updates": self.disc_updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.expert = ReplayBuffer(self.obs_dim, self.act_dim, max(int(state["expert"]["size"]), 1))
        self.expert.load_state_dict(state["expert"])
        self.discriminator.load_state_dict(state["discriminator"])
        self.disc_optimizer.load_state_dict(state["disc_optimizer"])
        self.learning_steps = int(state["learning_steps"])
        self.disc_updates = int(state["disc_updates"])
