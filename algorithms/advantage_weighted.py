"""The offline-to-online update that AWAC and IQL specialise: a stochastic actor fitted by
advantage-weighted maximum likelihood of the buffer's actions, and a critic ensemble.

Tanh-squashed Gaussian actor π_θ (``stochastic.py``), critics Q_φ1..Q_φN (the shared
vectorised ensemble, N = 2) with Polyak-averaged targets. Per update, on one batch:

    (value step: IQL only)
    L_actor  = −mean_batch w(s, a) · log π_θ(a|s),    w = f(A(s, a)) detached
    L_critic = mean_{i, batch} (Q_φi(s, a) − y)²
    φ_i' ← τφ_i + (1−τ)φ_i'

A method says how its target y, its advantage A and its weights w are formed (``td_target``,
``advantage``, ``weights``) and may add a value step (``update_value``). The actor steps before
the critics, so that both see the critics as they were when the batch was drawn (AWAC's
reference trainer computes both losses first; IQL's actor reads only the target critics).

The schedule is LfD's (``pretraining.DemoReplayPretraining``): the demonstrations go into the
replay buffer, ``pretrain_steps`` updates on them alone, then online training with them kept.
Online, the actor explores by sampling from π (no noise schedule), from the first step.
"""

from __future__ import annotations

import copy
from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from algorithms import config_checks as checks
from algorithms.base import Batch, Metrics
from algorithms.networks import CRITIC_INITS, CriticEnsemble, soft_update
from algorithms.off_policy import OffPolicyAlgorithm, optimizer_step
from algorithms.stochastic import TanhGaussianActor, weighted_log_likelihood_loss


@dataclass(frozen=True)
class AdvantageWeightedConfig:
    actor_hidden: tuple[int, ...] = (256, 256)
    """hidden layer sizes of the actor"""
    critic_hidden: tuple[int, ...] = (256, 256)
    """hidden layer sizes of the critics (and of IQL's value network)"""
    num_critics: int = 2
    """N, critics in the ensemble; targets and advantages take the min over all N"""
    gamma: float = 0.99
    """discount γ"""
    tau: float = 0.005
    """Polyak coefficient τ for the target critics, every update"""
    batch_size: int = 256
    """mini-batch size b"""
    actor_lr: float = 3e-4
    """actor Adam learning rate"""
    critic_lr: float = 3e-4
    """critic (and value) Adam learning rate"""
    actor_weight_decay: float = 0.0
    """L2 weight decay of the actor's Adam"""
    log_std_min: float = -5.0
    """lower clamp of the actor's log σ"""
    log_std_max: float = 2.0
    """upper clamp of the actor's log σ"""
    state_dependent_std: bool = False
    """σ from a network head (SAC) instead of one learned vector (AWAC's and IQL's code)"""
    action_eps: float = 1e-4
    """buffer actions are clipped to ±limit·(1 − action_eps) before atanh in log π(a|s)"""
    critic_init: str = "linear"
    """critic weights: 'linear' (nn.Linear's, as both reference codes) or 'authors' (A-SILfD's)"""
    start_steps: int = 0
    """uniformly random actions first: none, the pre-trained policy acts from the start"""
    buffer_capacity: int = 1_000_000
    """replay buffer capacity (demos and online data together)"""

    def __post_init__(self) -> None:
        checks.at_least_one(self, "num_critics", "batch_size", "buffer_capacity")
        checks.positive(self, "actor_lr", "critic_lr")
        checks.non_negative(self, "actor_weight_decay", "start_steps")
        checks.discount_and_polyak(self)
        if not self.log_std_min < self.log_std_max:
            raise ValueError(f"need log_std_min < log_std_max, got {self.log_std_min} and {self.log_std_max}")
        if not 0.0 < self.action_eps < 1.0:
            raise ValueError(f"action_eps must be in (0, 1), got {self.action_eps}")
        checks.one_of(self, "critic_init", CRITIC_INITS)


class AdvantageWeighted(OffPolicyAlgorithm):
    """Stochastic actor + critic ensemble, trained by advantage-weighted regression."""

    Config = AdvantageWeightedConfig
    COUNTERS = ("env_steps", "updates")

    @classmethod
    def deployed_actor(cls, obs_dim: int, act_dim: int, act_limit: float,
                       cfg: AdvantageWeightedConfig) -> TanhGaussianActor:
        return TanhGaussianActor(obs_dim, act_dim, cfg.actor_hidden, act_limit, cfg.log_std_min, cfg.log_std_max,
                                 cfg.state_dependent_std, cfg.action_eps)

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        act_limit: float,
        cfg: AdvantageWeightedConfig,
        seed: int,
        device: str | torch.device = "cpu",
    ):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.actor = self.deployed_actor(obs_dim, act_dim, act_limit, cfg).to(self.device)
        self.critics = CriticEnsemble(
            obs_dim, act_dim, cfg.critic_hidden, cfg.num_critics, cfg.critic_init
        ).to(self.device)
        self.critics_target = copy.deepcopy(self.critics).requires_grad_(False)
        fused = self.device.type in ("cpu", "cuda")
        self.actor_optimizer = torch.optim.Adam(
            self.actor.parameters(), lr=cfg.actor_lr, weight_decay=cfg.actor_weight_decay, fused=fused
        )
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=cfg.critic_lr, fused=fused)
        self.updates = 0

    def policy_action(self, obs: torch.Tensor, explore: bool) -> np.ndarray:
        obs = obs.unsqueeze(0)  # (1, obs_dim)
        action = self.actor.sample(obs, self.torch_rng)[0] if explore else self.actor(obs)
        return action[0].cpu().numpy()

    # ----------------------------------------------------------------- learning
    def update(self) -> Metrics:
        if len(self.replay) <= self.cfg.batch_size:
            return {}
        return self.train_step(self.sample_batch())

    def train_step(self, batch: Batch) -> Metrics:
        """One update of every network on ``batch`` (online: one per environment step; offline
        pre-training calls it on demonstration batches)."""
        metrics = self.update_value(batch)
        metrics.update(self.update_actor(batch))
        metrics.update(self.update_critics(batch))
        soft_update(self.critics_target, self.critics, self.cfg.tau)
        self.updates += 1
        return metrics

    def update_value(self, batch: Batch) -> Metrics:
        """A value network's step before the others (IQL's V); none by default."""
        return {}

    @abstractmethod
    def td_target(self, batch: Batch) -> torch.Tensor:
        """y, (B,), no gradient."""

    @abstractmethod
    def advantage(self, batch: Batch) -> torch.Tensor:
        """A(s, a) of the batch's actions, (B,), no gradient."""

    @abstractmethod
    def weights(self, advantage: torch.Tensor) -> torch.Tensor:
        """w = f(A), (B,)."""

    def update_critics(self, batch: Batch) -> Metrics:
        y = self.td_target(batch)  # (B,)
        q = self.critics(batch.obs, batch.actions)  # (N, B)
        assert q.shape == (self.cfg.num_critics, len(y)), q.shape
        critic_loss = ((q - y) ** 2).mean()
        optimizer_step(self.critic_optimizer, critic_loss)
        return {"losses/critic": critic_loss.detach(), "losses/q_mean": q.mean().detach()}

    def actor_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        advantage = self.advantage(batch)  # (B,)
        w = self.weights(advantage)  # (B,)
        log_prob = self.actor.log_prob(batch.obs, batch.actions)  # (B,)
        loss = weighted_log_likelihood_loss(log_prob, w)
        return loss, {
            "losses/advantage": advantage.mean().detach(),
            "losses/weight_max": w.max().detach(),
            "losses/log_prob": log_prob.mean().detach(),
        }

    def update_actor(self, batch: Batch) -> Metrics:
        loss, metrics = self.actor_loss(batch)
        optimizer_step(self.actor_optimizer, loss)
        return {"losses/actor": loss.detach(), **metrics}

    # ----------------------------------------------------------------- state
    def modules(self) -> dict[str, Any]:
        return {
            "actor": self.actor,
            "critics": self.critics,
            "critics_target": self.critics_target,
            "actor_optimizer": self.actor_optimizer,
            "critic_optimizer": self.critic_optimizer,
            "replay": self.replay,
        }
