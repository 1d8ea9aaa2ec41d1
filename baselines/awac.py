"""AWAC: Advantage-Weighted Actor-Critic (Nair, Gupta, Dalal & Levine 2020, "AWAC: Accelerating
Online Reinforcement Learning with Offline Datasets"; authors' code in rlkit,
``experiments/references/awac/mujoco/awac1.py`` and ``rlkit/torch/sac/awac_trainer.py``).

On the shared advantage-weighted update (``algorithms/advantage_weighted.py``), per batch:

    critic (SAC-style, entropy weight 0 as in the authors' MuJoCo runs):
        y = r + γ (1 − terminal) · min_i Q_φi'(s', ã'),   ã' ~ π_θ(·|s')
    advantage, with V^π(s) estimated by one policy sample:
        A(s, a) = min_i Q_φi(s, a) − min_i Q_φi(s, ã),   ã ~ π_θ(·|s)
    actor:  L = −mean_batch w · log π_θ(a|s),
        w = B · softmax_batch(A / λ)          (weights: softmax, the authors' code)
        w = min(exp(A / λ), exp_adv_max)      (weights: clip, CORL's awac.py)

The paper's exp(A/λ)/Z(s) drops Z(s); the authors' trainer normalises over the batch instead
(``normalize_over_batch=True``), which is our default. Schedule: demonstrations into the replay
buffer, ``pretrain_steps`` updates on them alone, online with them kept (``pretraining.py``).

Defaults (the authors' MuJoCo script and the paper's appendix): λ = 1 (the paper's MuJoCo
value; the script's sweep used 2), batch 1024, actor 4×256 with a learned state-independent
log σ in [−6, 0], critics 2×256, Adam 3e-4 for both, actor weight decay 1e-4, τ 5e-3 every
update, one update per environment step. Departures (docs/algorithms.md): the actor's
Gaussian is tanh-squashed (theirs clips an unsquashed Gaussian's samples); the offline budget
is the LfD baselines' per-task steps, not the script's 50k on its larger datasets.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from algorithms import config_checks as checks
from algorithms.advantage_weighted import AdvantageWeighted, AdvantageWeightedConfig
from algorithms.base import Batch
from algorithms.pretraining import DemoReplayPretraining, DemoReplayPretrainingConfig

AWAC_WEIGHTS = ("softmax", "clip")


@dataclass(frozen=True)
class AWACConfig(DemoReplayPretrainingConfig, AdvantageWeightedConfig):
    """The advantage-weighted update's settings (``AdvantageWeightedConfig``), the offline phase's
    ``pretrain_steps`` (``DemoReplayPretrainingConfig``) and these, in that order (a few of the
    update's defaults redefined: the authors' MuJoCo script); each base checks its own fields."""

    awac_lambda: float = 1.0
    """λ, the temperature of the advantage weights exp(A/λ) (the paper's MuJoCo value)"""
    weights: str = "softmax"
    """'softmax': B·softmax(A/λ) over the batch (authors' code); 'clip': min(exp(A/λ), exp_adv_max) (CORL)"""
    exp_adv_max: float = 100.0
    """clip of exp(A/λ) under weights: clip"""
    batch_size: int = 1024
    """mini-batch size b (authors' MuJoCo script)"""
    actor_hidden: tuple[int, ...] = (256, 256, 256, 256)
    """actor hidden layers (authors' MuJoCo script: 4×256; critics 2×256)"""
    log_std_min: float = -6.0
    """lower clamp of log σ (authors' script)"""
    log_std_max: float = 0.0
    """upper clamp of log σ (authors' script)"""
    actor_weight_decay: float = 1e-4
    """actor Adam weight decay (authors' script: policy_weight_decay)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        checks.positive(self, "awac_lambda", "exp_adv_max")
        checks.one_of(self, "weights", AWAC_WEIGHTS)


class AWAC(DemoReplayPretraining, AdvantageWeighted):
    Config = AWACConfig
    cfg: AWACConfig

    def td_target(self, batch: Batch) -> torch.Tensor:
        with torch.no_grad():
            next_action, _ = self.actor.sample(batch.next_obs, self.torch_rng)
            q_next = self.critics_target(batch.next_obs, next_action).min(dim=0).values  # (B,)
            return batch.rewards + self.cfg.gamma * (1.0 - batch.terminals) * q_next

    def advantage(self, batch: Batch) -> torch.Tensor:
        with torch.no_grad():
            q = self.critics(batch.obs, batch.actions).min(dim=0).values  # (B,)
            policy_action, _ = self.actor.sample(batch.obs, self.torch_rng)
            v = self.critics(batch.obs, policy_action).min(dim=0).values  # (B,) V^π(s) ≈ Q(s, ã)
            return q - v

    def weights(self, advantage: torch.Tensor) -> torch.Tensor:
        scores = advantage / self.cfg.awac_lambda
        if self.cfg.weights == "softmax":
            return len(scores) * torch.softmax(scores, dim=0)
        return scores.exp().clamp(max=self.cfg.exp_adv_max)
