"""REDQ-TD3: Randomized Ensembled Double Q-learning (Chen, Wang, Zhou & Ross, ICLR 2021,
"Randomized Ensembled Double Q-Learning: Learning Fast Without a Model") on a TD3 base, as the
A-SILfD paper runs it (its Table 1 "REDQ"; authors' code: ccclll777/A-SILfD,
``algo/redq_td3/redq_td3.py``). No demonstrations.

Deterministic actor π_θ, N critics, per critic update (``utd`` per environment step)

    ã = clip(π_θ'(s') + clip(ε, −c, c), −limit, limit),   ε ~ N(0, σ²)
    y = r + γ (1 − terminal) · min_{i ∈ M} Q_φi'(s', ã),   M: M = 2 of the N = 10 targets, redrawn
    L_critic = mean_{i, batch} (Q_φi(s, a) − y)²

and every ``policy_delay`` critic updates

    L_actor = −mean_batch Q̄(s, π_θ(s)),   Q̄ = (1/N) Σ_i Q_φi     (the authors' "basic" loss)

All of it is ``ActorCritic``'s update at its defaults, which are the authors' REDQ-TD3
settings: UTD 1, policy delay 2, 10000 uniform-random start steps, lr 1e-3.

Departures from the REDQ paper (deliberate; see docs/algorithms.md): TD3's deterministic actor
with target smoothing instead of SAC's entropy-regularised one; UTD 1 instead of G = 20
(``utd: 20`` restores it); lr 1e-3 instead of 3e-4; 10000 random start steps instead of 5000.
"""

from __future__ import annotations

from dataclasses import dataclass

from algorithms.actor_critic import ActorCritic, ActorCriticConfig


@dataclass(frozen=True)
class REDQConfig(ActorCriticConfig):
    """The shared update's defaults are REDQ-TD3's (N 10, M 2, actor on the mean Q, UTD 1)."""


class REDQ(ActorCritic):
    Config = REDQConfig
