"""The TD3-style actor-critic update that A-SILfD and every TD3 / REDQ baseline specialise.

Deterministic actor π_θ, critic ensemble Q_φ1..Q_φN with targets, and per critic update
(Fujimoto et al. 2018, "Addressing Function Approximation Error in Actor-Critic Methods";
Chen et al. 2021, "Randomized Ensembled Double Q-Learning", REDQ):

    ã  = clip(π_θ'(s') + clip(ε, −c, c), −limit, limit),   ε ~ N(0, σ²)
    y  = r + γ (1 − terminal) · min_{i ∈ M} Q_φi'(s', ã),    M: M of the N targets, redrawn
    L_critic = mean_{i, batch} (Q_φi(s, a) − y)²

and every ``policy_delay`` critic updates (TD3's delayed policy update)

    L_actor = −mean_batch Q(s, π_θ(s))     Q = mean of all N critics (REDQ) or Q_φ1 (TD3)
    θ' ← τθ + (1−τ)θ',  φ_i' ← τφ_i + (1−τ)φ_i'

Subclasses change the parts that differ by overriding ``sample_batch`` (where the batch comes
from), ``actor_loss`` (what the policy minimises) and, rarely, ``critic_loss`` (OPOLO adds its
dual term there). TD3 is N = M = 2 with ``actor_q="first"``;
REDQ-TD3 is N = 10, M = 2 with ``actor_q="mean"``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from algorithms import config_checks as checks
from algorithms.base import Batch, Metrics, Transition
from algorithms.networks import CRITIC_INITS, Actor, CriticEnsemble, soft_update
from algorithms.off_policy import OffPolicyAlgorithm, optimizer_step

ACTOR_Q = ("mean", "first")


@dataclass(frozen=True)
class ActorCriticConfig:
    hidden: tuple[int, ...] = (256, 256)
    """hidden layer sizes of actor and critics (the paper's text: a single layer of 256)"""
    num_critics: int = 10
    """N, critics in the ensemble"""
    num_target_critics: int = 2
    """M, target critics drawn at random for each target's min"""
    actor_q: str = "mean"
    """what the actor maximises: 'mean' of all N critics (REDQ) or the 'first' critic (TD3)"""
    utd: int = 1
    """critic updates per environment step (update-to-data ratio; the REDQ paper uses 20)"""
    policy_delay: int = 2
    """critic updates between actor and target-network updates (TD3's delay; 1: every update)"""
    gamma: float = 0.99
    """discount γ"""
    tau: float = 0.005
    """Polyak coefficient τ for the target networks"""
    batch_size: int = 256
    """mini-batch size b"""
    actor_lr: float = 1e-3
    """actor Adam learning rate"""
    critic_lr: float = 1e-3
    """critic Adam learning rate"""
    target_noise: float = 0.2
    """σ of the target policy smoothing noise, as a fraction of the action limit"""
    target_noise_clip: float = 0.5
    """c, clip of the target policy noise, as a fraction of the action limit"""
    exploration_noise: float = 0.1
    """σ of the Gaussian exploration noise, as a fraction of the action limit"""
    start_steps: int = 10_000
    """environment steps with uniformly random actions before the policy acts"""
    buffer_capacity: int = 1_000_000
    """capacity of the sample replay buffer B_m"""
    critic_init: str = "authors"
    """critic weights: 'authors' (normal σ = 1/(2√in), zero bias) or 'linear' (nn.Linear's)"""
    truncation_terminal: bool = False
    """fidelity switch: a time-limit truncation cuts the return like termination (no bootstrap), as
    in the A-SILfD authors' gym-0.18 code, whose ``done`` was terminated or truncated"""

    def __post_init__(self) -> None:
        if not 1 <= self.num_target_critics <= self.num_critics:
            raise ValueError(
                f"num_target_critics (M={self.num_target_critics}) must be between 1 and "
                f"num_critics (N={self.num_critics})"
            )
        checks.one_of(self, "critic_init", CRITIC_INITS)
        checks.one_of(self, "actor_q", ACTOR_Q)
        checks.at_least_one(self, "utd", "policy_delay", "batch_size", "buffer_capacity")
        checks.non_negative(self, "exploration_noise", "target_noise", "target_noise_clip", "start_steps")
        checks.positive(self, "actor_lr", "critic_lr")
        checks.discount_and_polyak(self)
        if not self.hidden or min(self.hidden) < 1:
            raise ValueError(f"hidden must list layer sizes of at least 1, got {self.hidden}")


def normalised_q_bc_loss(
    q_pi: torch.Tensor, pi: torch.Tensor, actions: torch.Tensor, q_coef: float, bc_coef: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """−q_coef · mean Q(s, π(s)) / mean|Q| + bc_coef · mean (π(s) − a)², mean|Q| detached.

    TD3+BC's policy loss with q_coef = α, bc_coef = 1 (Fujimoto & Gu 2021); A-SILfD's (the
    authors' form) with q_coef = 1, bc_coef = λ. Returns the loss and the BC term.
    """
    assert pi.shape == actions.shape and q_pi.shape == (len(pi),), (pi.shape, actions.shape, q_pi.shape)
    bc_term = ((pi - actions) ** 2).mean()
    return -q_coef * q_pi.mean() / q_pi.abs().mean().detach() + bc_coef * bc_term, bc_term


class ActorCritic(OffPolicyAlgorithm):
    """Deterministic actor + critic ensemble, trained online from its own replay buffer B_m."""

    Config = ActorCriticConfig
    COUNTERS = ("env_steps", "critic_updates")
    # The target and the N critics' forward and loss: +11% env steps/s compiled (A-SILfD, fp32 and bf16).
    # The actor loss is left eager: A-SILfD's reads λ from env_steps, and compiled it ran slower.
    COMPILABLE = ("critic_loss",)

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        act_limit: float,
        cfg: ActorCriticConfig,
        seed: int,
        device: str | torch.device = "cpu",
    ):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.actor = Actor(obs_dim, act_dim, cfg.hidden, act_limit).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critics = CriticEnsemble(
            obs_dim, act_dim, cfg.hidden, cfg.num_critics, cfg.critic_init
        ).to(self.device)
        self.critics_target = copy.deepcopy(self.critics).requires_grad_(False)
        # Fused Adam: one kernel for all parameters; on CPU it halves the optimizer's time.
        fused = self.device.type in ("cpu", "cuda")
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=fused)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=cfg.critic_lr, fused=fused)
        self.critic_updates = 0

    # ----------------------------------------------------------------- acting
    def policy_action(self, obs: torch.Tensor, explore: bool) -> np.ndarray:
        action = self.actor(obs).cpu().numpy()
        if explore:  # Gaussian exploration noise, clipped to the bounds
            noise = self.rng.normal(0.0, self.cfg.exploration_noise * self.act_limit, self.act_dim)
            action = np.clip(action + noise, -self.act_limit, self.act_limit)
        return action

    # ----------------------------------------------------------------- storing
    def stored(self, transition: Transition) -> Transition:
        """The transition as the buffers keep it: with ``truncation_terminal``, truncation is terminal."""
        if self.cfg.truncation_terminal and transition.truncated:
            return transition._replace(terminated=True)
        return transition

    def observe(self, transition: Transition) -> None:
        super().observe(self.stored(transition))

    # ----------------------------------------------------------------- learning
    def ready(self) -> bool:
        """Updates start once B_m holds more than one batch (Algorithm 1, line 9)."""
        return len(self.replay) > self.cfg.batch_size

    def update(self) -> Metrics:
        if not self.ready():
            return {}
        metrics: Metrics = {}
        for _ in range(self.cfg.utd):
            metrics.update(self.train_step(self.sample_batch()))
        return metrics

    def train_step(self, batch: Batch) -> Metrics:
        """One critic update on ``batch`` and, every ``policy_delay``-th, the actor's and the
        targets'. Online learning calls it ``utd`` times per environment step; offline
        pre-training (``pretraining.py``) calls it on demonstration batches."""
        metrics = self.update_critics(batch)
        self.critic_updates += 1
        # Delayed policy updates: actor and every target network move together.
        if self.critic_updates % self.cfg.policy_delay == 0:
            metrics.update(self.update_actor(batch))
            soft_update(self.critics_target, self.critics, self.cfg.tau)
            soft_update(self.actor_target, self.actor, self.cfg.tau)
        return metrics

    def target_members(self) -> torch.Tensor:
        """The random subset M of target critics for one update."""
        n, m = self.cfg.num_critics, self.cfg.num_target_critics
        if m == n:
            return torch.arange(n, device=self.device)
        return torch.randperm(n, generator=self.torch_rng, device=self.device)[:m]

    def td_target(self, batch: Batch) -> torch.Tensor:
        cfg, limit = self.cfg, self.act_limit
        with torch.no_grad():
            # Target policy smoothing: clipped Gaussian noise on the target action.
            eps = torch.randn(
                batch.actions.shape, generator=self.torch_rng, device=self.device
            ) * (cfg.target_noise * limit)
            eps = eps.clamp(-cfg.target_noise_clip * limit, cfg.target_noise_clip * limit)
            next_action = (self.actor_target(batch.next_obs) + eps).clamp(-limit, limit)
            q_next = self.critics_target(batch.next_obs, next_action, self.target_members())
            q_next_min = q_next.min(dim=0).values  # (B,) min over the subset M
            # Bootstrap through time-limit truncation; only termination cuts the return.
            return batch.rewards + cfg.gamma * (1.0 - batch.terminals) * q_next_min

    def critic_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        y = self.td_target(batch)  # (B,)
        q = self.critics(batch.obs, batch.actions)  # (N, B)
        assert q.shape == (self.cfg.num_critics, len(y)), q.shape
        return ((q - y) ** 2).mean(), {"losses/q_mean": q.mean().detach()}

    def update_critics(self, batch: Batch) -> Metrics:
        critic_loss, metrics = self.critic_loss(batch)
        optimizer_step(self.critic_optimizer, critic_loss)
        return {"losses/critic": critic_loss.detach(), **metrics}

    def policy_q(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q(s, a) as the actor sees it, (B,). Critic parameters get no gradient."""
        if self.cfg.actor_q == "first":
            first = torch.zeros(1, dtype=torch.long, device=self.device)
            return self.critics(obs, action, first, detach_params=True)[0]
        return self.critics(obs, action, detach_params=True).mean(dim=0)

    def actor_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        q_pi = self.policy_q(batch.obs, self.actor(batch.obs))
        return -q_pi.mean(), {}

    def update_actor(self, batch: Batch) -> Metrics:
        loss, metrics = self.actor_loss(batch)
        optimizer_step(self.actor_optimizer, loss)
        return {"losses/actor": loss.detach(), **metrics}

    # ----------------------------------------------------------------- state
    def modules(self) -> dict[str, Any]:
        return {
            "actor": self.actor,
            "actor_target": self.actor_target,
            "critics": self.critics,
            "critics_target": self.critics_target,
            "actor_optimizer": self.actor_optimizer,
            "critic_optimizer": self.critic_optimizer,
            "replay": self.replay,
        }
