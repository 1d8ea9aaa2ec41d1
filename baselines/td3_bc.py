"""TD3+BC (Fujimoto & Gu, NeurIPS 2021, "A Minimalist Approach to Offline Reinforcement
Learning"; author's code github.com/sfujim/TD3_BC), pre-trained offline on the demonstrations,
then fine-tuned online.

TD3 (``td3.py``) with two changes, both from the paper:

1. The actor loss gains a behaviour-cloning term, with the Q term normalised by its own scale:

       L_actor = −λ · mean_batch Q_φ1(s, π_θ(s)) + mean_batch (π_θ(s) − a)²,
       λ = α / mean_batch |Q_φ1(s, π_θ(s))|   (detached),   α = 2.5

2. Every observation the networks see is normalised, s ← (s − μ) / (σ + ε), with μ, σ the
   per-dimension mean and standard deviation of the offline data's observations (ε = 1e-3):
   in every sampled batch (s and s'), and in ``act``.

Schedule, as ``td3_lfd``: the demonstrations go into the replay buffer, ``pretrain_steps``
offline updates on them alone, then online training with them kept in the buffer. The saved
``actor.pt`` has the normalisation folded into its first layer, so it acts on raw observations.

Departures (docs/algorithms.md): the paper is offline only; the online phase is ours. Online,
α, μ and σ stay fixed and the policy acts from the first step (``start_steps`` 0: random actions
would waste the offline phase). The offline budget defaults to the LfD baselines' per-task
steps, not the paper's 1M (which assumed D4RL's 1M transitions, not four trajectories).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from algorithms import config_checks as checks
from algorithms.actor_critic import normalised_q_bc_loss
from algorithms.base import Batch, Demonstrations, Metrics
from baselines.td3 import TD3LfD, TD3LfDConfig


@dataclass(frozen=True)
class TD3BCConfig(TD3LfDConfig):
    alpha: float = 2.5
    """α: weight of the normalised Q term against the BC term (λ = α / mean|Q|)"""
    normalise_obs: bool = True
    """normalise observations with the offline data's mean and std (the paper's default)"""
    normalise_eps: float = 1e-3
    """ε added to the std of the normalisation"""
    start_steps: int = 0
    """random actions before the policy acts: none, the pre-trained policy acts from the start"""

    def __post_init__(self) -> None:
        super().__post_init__()
        checks.non_negative(self, "alpha")
        checks.positive(self, "normalise_eps")


class TD3BC(TD3LfD):
    Config = TD3BCConfig
    cfg: TD3BCConfig

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: TD3BCConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.set_obs_stats(torch.zeros(obs_dim), torch.ones(obs_dim))  # identity until pretrain

    # ------------------------------------------------------------ observation normalisation
    def set_obs_stats(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """μ and σ + ε, as tensors for batches and numpy arrays for ``act``."""
        self.obs_mean = mean.to(self.device, torch.float32)
        self.obs_std = std.to(self.device, torch.float32)
        self.obs_mean_np, self.obs_std_np = self.obs_mean.cpu().numpy(), self.obs_std.cpu().numpy()

    def normalise(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.obs_mean) / self.obs_std

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        if demos is not None and self.cfg.normalise_obs:
            mean = demos.obs.mean(axis=0, dtype=np.float64)
            std = demos.obs.std(axis=0, dtype=np.float64) + self.cfg.normalise_eps
            self.set_obs_stats(torch.from_numpy(mean), torch.from_numpy(std))
        return super().pretrain(demos)

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        return (obs - self.obs_mean_np) / self.obs_std_np

    def sample_batch(self) -> Batch:
        batch = super().sample_batch()  # raw observations, as stored
        return batch._replace(obs=self.normalise(batch.obs), next_obs=self.normalise(batch.next_obs))

    # ------------------------------------------------------------ the policy loss
    def actor_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        pi = self.actor(batch.obs)  # (B, act_dim)
        q_pi = self.policy_q(batch.obs, pi)  # (B,) Q_φ1(s, π(s))
        # −λ·mean Q + mean (π − a)², λ = α / mean|Q| (detached)
        loss, bc_term = normalised_q_bc_loss(q_pi, pi, batch.actions, q_coef=self.cfg.alpha, bc_coef=1.0)
        # in float64 and tensor by tensor: Python's alpha / x, where a scalar / tensor would round twice
        alpha = torch.full((), self.cfg.alpha, dtype=torch.float64, device=q_pi.device)
        lam = alpha / q_pi.abs().mean().detach().double()
        return loss, {"losses/bc": bc_term.detach(), "losses/q_lambda": lam}

    # ------------------------------------------------------------ state
    def actor_state_dict(self) -> dict[str, torch.Tensor]:
        # Fold the normalisation into the first layer: W((s − μ)/σ) + b = (W/σ)s + (b − (W/σ)μ),
        # so the deployed actor is a plain ``Actor`` on raw observations.
        state = {k: v.detach().clone() for k, v in self.actor.state_dict().items()}
        weight = state["net.0.weight"] / self.obs_std  # (hidden, obs_dim) / (obs_dim,)
        state["net.0.bias"] = state["net.0.bias"] - weight @ self.obs_mean
        state["net.0.weight"] = weight
        return state

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "obs_mean": self.obs_mean.cpu(), "obs_std": self.obs_std.cpu()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.set_obs_stats(state["obs_mean"], state["obs_std"])
