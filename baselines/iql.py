"""IQL: Implicit Q-Learning (Kostrikov, Nair & Levine, ICLR 2022, "Offline Reinforcement
Learning with Implicit Q-Learning"; authors' code ikostrikov/implicit_q_learning), offline on
the demonstrations, then fine-tuned online with the same losses and networks, as the paper's
Section 5.3 does.

On the shared advantage-weighted update (``algorithms/advantage_weighted.py``), per batch, with
Q̂(s, a) = min_i Q_φi'(s, a) over the target critics:

    value (expectile regression, never querying an action outside the buffer):
        L_V = mean_batch |τ − 1(u < 0)| · u²,   u = Q̂(s, a) − V_ψ(s)
    critic (bootstrapped from V, not from a policy action):
        y = r + γ (1 − terminal) · V_ψ(s')
    actor (advantage-weighted regression):
        A = Q̂(s, a) − V_ψ(s),   w = min(exp(β A), exp_adv_max),   L = −mean_batch w · log π_θ(a|s)

Defaults: the paper's MuJoCo locomotion setting (its appendix B): τ = 0.7, β = 3, exp(βA)
clipped at 100, 2×256 networks, Adam 3e-4, batch 256, target τ 5e-3, γ 0.99; the policy's
log σ is a learned state-independent vector clamped to [−5, 2] (the authors' code).
Departures (docs/algorithms.md): rewards are not rescaled by 1000 / (max − min dataset
return) (four near-equal expert returns make that factor explode); the actor's learning rate
has no cosine decay (its horizon is the offline phase only, which here is followed by online
training); the Gaussian is tanh-squashed (theirs puts tanh on the mean only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from algorithms import config_checks as checks
from algorithms.advantage_weighted import AdvantageWeighted, AdvantageWeightedConfig
from algorithms.base import Batch, Metrics
from algorithms.off_policy import optimizer_step
from algorithms.pretraining import DemoReplayPretraining, DemoReplayPretrainingConfig
from algorithms.stochastic import ValueNetwork


def expectile_loss(u: torch.Tensor, expectile: float) -> torch.Tensor:
    """mean |τ − 1(u < 0)| · u²: the asymmetric squared loss whose minimiser over a constant V
    is the τ-expectile of Q̂ − V's distribution (τ > 0.5 leans towards the upper values)."""
    weight = torch.where(u < 0, 1.0 - expectile, expectile)
    return (weight * u**2).mean()


@dataclass(frozen=True)
class IQLConfig(DemoReplayPretrainingConfig, AdvantageWeightedConfig):
    """The advantage-weighted update's settings (``AdvantageWeightedConfig``), the offline phase's
    ``pretrain_steps`` (``DemoReplayPretrainingConfig``) and these, in that order; each base checks
    its own fields."""

    expectile: float = 0.7
    """τ of the expectile regression for V (the paper's MuJoCo value)"""
    beta: float = 3.0
    """β, the inverse temperature of the advantage weights exp(βA) (the paper's MuJoCo value)"""
    exp_adv_max: float = 100.0
    """clip of exp(βA) (the paper and its code)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 < self.expectile < 1.0:
            raise ValueError(f"expectile must be in (0, 1), got {self.expectile}")
        checks.positive(self, "beta", "exp_adv_max")


class IQL(DemoReplayPretraining, AdvantageWeighted):
    Config = IQLConfig
    cfg: IQLConfig

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: IQLConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.value = ValueNetwork(obs_dim, cfg.critic_hidden).to(self.device)
        self.value_optimizer = torch.optim.Adam(
            self.value.parameters(), lr=cfg.critic_lr, fused=self.device.type in ("cpu", "cuda")
        )

    def target_q(self, batch: Batch) -> torch.Tensor:
        """Q̂(s, a) = min over the target critics, (B,)."""
        with torch.no_grad():
            return self.critics_target(batch.obs, batch.actions).min(dim=0).values

    def update_value(self, batch: Batch) -> Metrics:
        v = self.value(batch.obs)  # (B,)
        u = self.target_q(batch) - v
        assert u.shape == (len(batch.obs),), u.shape
        value_loss = expectile_loss(u, self.cfg.expectile)
        optimizer_step(self.value_optimizer, value_loss)
        return {"losses/value": value_loss.detach(), "losses/v_mean": v.mean().detach()}

    def td_target(self, batch: Batch) -> torch.Tensor:
        with torch.no_grad():
            return batch.rewards + self.cfg.gamma * (1.0 - batch.terminals) * self.value(batch.next_obs)

    def advantage(self, batch: Batch) -> torch.Tensor:
        with torch.no_grad():
            return self.target_q(batch) - self.value(batch.obs)

    def weights(self, advantage: torch.Tensor) -> torch.Tensor:
        return (self.cfg.beta * advantage).exp().clamp(max=self.cfg.exp_adv_max)

    def modules(self) -> dict[str, Any]:
        return {**super().modules(), "value": self.value, "value_optimizer": self.value_optimizer}
