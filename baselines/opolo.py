"""OPOLO: Off-POlicy Learning from Observations (Zhu, Lin, Dai & Zhou, NeurIPS 2020, "Off-Policy
Imitation Learning from Observations"), on TD3, with the defaults of the authors' code
(illidanlab/opolo-code, ``td3/td3opolo.py``, ``hyperparams/opolo.yml``).

State-only imitation: the demonstrations' actions are never read. A discriminator D(s, s')
(``algorithms/discriminator.py``) gives r_D(s, s') = −log(1 − D(s, s')), and the policy
solves the off-policy dual of distribution matching; with replay states standing in for the
initial-state distribution, per update on a replay batch (s, a, s'):

    L_Q = 2α(1 − γ) · mean_s min_i Q_φi(s, π(s))  +  mean_{i, batch} (Q_φi(s, a) − y)²,
          y = r_D(s, s') + γ (1 − terminal) min_i Q_φi'(s', ã)         (TD3's target)
    L_π = −2α(1 − γ) · mean_s min_i Q_φi(s, π(s))  +  β · mean_{(s_E, s'_E)} (π(s_E) − g(s_E, s'_E))²

The first term of L_Q is the dual's initial-value term (π detached there, critics detached in
L_π). The second term of L_π is the inverse-action regulariser: g is an inverse dynamics
model, a tanh MLP fitted to the agent's own replay transitions,

    L_g = mean (g(s, s') − a)² + c · Σ_w ½‖w‖²,

first for ``idm_pretrain_steps`` and then ``idm_steps`` every ``idm_every`` learning steps, and
applied to the demonstrated (s_E, s'_E) to infer the actions the expert took.

Departures (docs/algorithms.md): the target is the shared TD3 one (target actor with
smoothing noise, no bootstrap after termination); the authors' code bootstraps every
transition from the online actor's noiseless π(s'). Their actor loss also subtracts the
non-negative part of the TD error, a term with no gradient in θ (its target is detached),
left out here. One gradient step per environment step (theirs: 1000 every 1000).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from algorithms import config_checks as checks
from algorithms.base import Batch, Demonstrations, Metrics
from algorithms.discriminator import AdversarialImitation, DiscriminatorConfig
from algorithms.networks import mlp
from baselines.td3 import TD3, TD3Config

# opolo.yml: Hopper has its own learning rate, α and β; every other task the defaults.
OPOLO_TASK_DEFAULTS: dict[str, dict[str, Any]] = {
    "Hopper": {"actor_lr": 1e-4, "critic_lr": 1e-4, "disc_lr": 1e-4, "alpha": 0.01, "pi_reg": 0.01},
}


@dataclass(frozen=True)
class OPOLOConfig(DiscriminatorConfig, TD3Config):
    alpha: float = 0.1
    """α, weight of the dual's initial-value term (authors: 0.1; Hopper 0.01)"""
    pi_reg: float = 0.1
    """β, weight of the inverse-action regulariser (authors' pi_reg_coeff: 0.1; Hopper 0.01)"""
    idm_hidden: tuple[int, ...] = (256, 256)
    """inverse dynamics model hidden layers (tanh)"""
    idm_lr: float = 3e-4
    """inverse dynamics model Adam learning rate"""
    idm_l2: float = 1e-3
    """c, weight of the inverse dynamics model's L2 penalty Σ ½‖w‖²"""
    idm_every: int = 500
    """learning steps between inverse-model trainings (authors' train_idm_freq)"""
    idm_steps: int = 50
    """inverse-model gradient steps per training"""
    idm_pretrain_steps: int = 2500
    """inverse-model gradient steps at the first learning step (authors: 50 × 50)"""
    actor_lr: float = 3e-4
    """actor Adam learning rate (opolo.yml; Hopper 1e-4)"""
    critic_lr: float = 3e-4
    """critic Adam learning rate (opolo.yml; Hopper 1e-4)"""
    disc_lr: float = 3e-4
    """discriminator Adam learning rate (the authors': the policy's)"""
    batch_size: int = 100
    """mini-batch size (opolo.yml)"""
    start_steps: int = 10_000
    """uniformly random actions first, with no updates (opolo.yml learning_starts)"""
    target_noise: float = 0.1
    """σ of the target policy smoothing noise (the authors' default)"""
    reward_max: float = 9.21
    """clip of r_D (the authors clip 1 − D at 1e-4: −log 1e-4)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        checks.non_negative(self, "alpha", "pi_reg", "idm_l2", "idm_pretrain_steps")
        checks.at_least_one(self, "idm_every", "idm_steps")
        checks.positive(self, "idm_lr")


class OPOLO(AdversarialImitation, TD3):
    Config = OPOLOConfig
    cfg: OPOLOConfig
    state_only = True

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: OPOLOConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.inverse_model = mlp([2 * obs_dim, *cfg.idm_hidden, act_dim], nn.Tanh).to(self.device)
        self.idm_optimizer = torch.optim.Adam(self.inverse_model.parameters(), lr=cfg.idm_lr)
        self.dual_coef = 2 * cfg.alpha * (1 - cfg.gamma)

    def demo_arrays(self, demos: Demonstrations) -> dict[str, np.ndarray]:
        # Learning from observations: the demonstrated actions are replaced by NaN, so any use
        # of them would show at once.
        rows = super().demo_arrays(demos)
        return {**rows, "actions": np.full_like(rows["actions"], np.nan)}

    def inverse_action(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """g(s, s'): the action that led from s to s', (B, act_dim); inputs standardised as D's."""
        return self.inverse_model(self.discriminator.inputs(obs, None, next_obs))

    # ----------------------------------------------------------------- inverse dynamics model
    def update(self) -> Metrics:
        metrics: Metrics = {}
        if self.ready() and self.learning_steps % self.cfg.idm_every == 0:
            steps = self.cfg.idm_pretrain_steps if self.learning_steps == 0 else self.cfg.idm_steps
            metrics = self.train_inverse_model(steps)
        return {**metrics, **super().update()}

    def train_inverse_model(self, steps: int) -> Metrics:
        loss = torch.zeros(())
        for _ in range(steps):
            rows = self.draw(self.replay, self.cfg.batch_size)
            obs, actions, next_obs = rows["obs"], rows["actions"], rows["next_obs"]
            predicted = self.inverse_action(obs, next_obs)
            assert predicted.shape == actions.shape, (predicted.shape, actions.shape)
            l2 = sum((w**2).sum() / 2 for w in self.inverse_model.parameters())
            loss = ((predicted - actions) ** 2).mean() + self.cfg.idm_l2 * l2
            self.idm_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.idm_optimizer.step()
        return {"losses/inverse_model": loss.detach()} if steps else {}

    # ----------------------------------------------------------------- the dual objective
    def initial_value(self, obs: torch.Tensor, pi: torch.Tensor, detach_critics: bool) -> torch.Tensor:
        """2α(1 − γ) · mean_s min_i Q_φi(s, π(s)), replay states standing in for s_0."""
        q = self.critics(obs, pi, detach_params=detach_critics)  # (N, B)
        return self.dual_coef * q.min(dim=0).values.mean()

    def critic_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        td_loss, metrics = super().critic_loss(batch)
        with torch.no_grad():
            pi = self.actor(batch.obs)
        dual = self.initial_value(batch.obs, pi, detach_critics=False)
        return td_loss + dual, {**metrics, "losses/critic_td": td_loss.detach(), "losses/dual_init": dual.detach()}

    def actor_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        dual = self.initial_value(batch.obs, self.actor(batch.obs), detach_critics=True)
        rows = self.draw(self.expert, self.cfg.batch_size)
        obs_e, next_obs_e = rows["obs"], rows["next_obs"]
        with torch.no_grad():
            inverse_actions = self.inverse_action(obs_e, next_obs_e)
        reg = ((self.actor(obs_e) - inverse_actions) ** 2).mean()
        return -dual + self.cfg.pi_reg * reg, {"losses/inverse_action_reg": reg.detach()}

    # ----------------------------------------------------------------- state
    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "inverse_model": self.inverse_model.state_dict(),
                "idm_optimizer": self.idm_optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.inverse_model.load_state_dict(state["inverse_model"])
        self.idm_optimizer.load_state_dict(state["idm_optimizer"])
