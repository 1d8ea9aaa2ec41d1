"""TD3: Twin Delayed Deep Deterministic policy gradient (Fujimoto, van Hoof & Meger, ICML 2018,
"Addressing Function Approximation Error in Actor-Critic Methods"), trained from scratch, with
the defaults of the author's current implementation (github.com/sfujim/TD3, ``TD3.py`` and
``main.py``: 256-256 networks, Adam lr 3e-4, batch 256, 25000 random start steps).

Twin critics Q_φ1, Q_φ2 (the shared ensemble with N = M = 2), per critic update

    ã = clip(π_θ'(s') + clip(ε, −c, c), −limit, limit),   ε ~ N(0, σ²), σ = 0.2, c = 0.5
    y = r + γ (1 − terminal) · min(Q_φ1'(s', ã), Q_φ2'(s', ã))
    L_critic = mean_{i, batch} (Q_φi(s, a) − y)²

and every second critic update (delayed policy update) the actor on the first critic alone,

    L_actor = −mean_batch Q_φ1(s, π_θ(s)),   then θ', φ' ← Polyak(τ = 0.005)

Exploration: N(0, 0.1·limit) added to π(s); uniformly random actions for the first 25000
steps, with no updates until they are over (as the author's ``main.py``).

The paper's Figure 3 variants (Chen et al., AAMAS 2023, Walker2d) differ from ``td3`` by their
offline phase only (``algorithms/pretraining.py``):

- ``td3_bc_init`` (the figure's "TD3-BC"): the actor behaviour-cloned on the demos first;
- ``td3_lfd`` ("TD3-LfD"): demos into the replay buffer, offline TD3 updates on them, kept online.

Departures (docs/algorithms.md): the critic loss is the mean over the two critics where the
author's code sums them (a constant factor of 2, which Adam's update is invariant to up to its ε); the networks
are the shared ones (ReLU MLPs; ``critic_init: linear`` initialises each member like ``nn.Linear``).
"""

from __future__ import annotations

from dataclasses import dataclass

from algorithms.actor_critic import ActorCritic, ActorCriticConfig
from algorithms.pretraining import (
    BCPretraining,
    BCPretrainingConfig,
    DemoReplayPretraining,
    DemoReplayPretrainingConfig,
)


@dataclass(frozen=True)
class TD3Config(ActorCriticConfig):
    num_critics: int = 2
    """N: TD3's twin critics"""
    num_target_critics: int = 2
    """M: the target's min is over both critics (no random subset)"""
    actor_q: str = "first"
    """the actor maximises Q_φ1 alone"""
    critic_init: str = "linear"
    """TD3's critics are ordinary nn.Linear layers, initialised as such"""
    actor_lr: float = 3e-4
    """actor Adam learning rate (author's code; the 2018 paper: 1e-3)"""
    critic_lr: float = 3e-4
    """critic Adam learning rate (author's code; the 2018 paper: 1e-3)"""
    start_steps: int = 25_000
    """uniformly random actions first (author's code; the 2018 paper: 10000, 1000 on some tasks)"""
    update_during_start: bool = False
    """learn during the random start steps too (False: the author's code, updates begin after them;
    True: the A-SILfD authors' convention, updates once B_m holds a batch)"""


class TD3(ActorCritic):
    Config = TD3Config
    cfg: TD3Config

    def ready(self) -> bool:
        # The author's main.py trains at steps t >= start_timesteps (t counted from 0), i.e. once
        # more than start_steps transitions are stored.
        after_start = self.cfg.update_during_start or self.env_steps > self.cfg.start_steps
        return after_start and super().ready()


# ---------------------------------------------------------------- the paper's Figure 3 variants
@dataclass(frozen=True)
class TD3BCInitConfig(BCPretrainingConfig, TD3Config):
    """``td3``'s settings plus ``bc_steps``."""


class TD3BCInit(BCPretraining, TD3):
    Config = TD3BCInitConfig


@dataclass(frozen=True)
class TD3LfDConfig(DemoReplayPretrainingConfig, TD3Config):
    """``td3``'s settings plus ``pretrain_steps``."""


class TD3LfD(DemoReplayPretraining, TD3):
    Config = TD3LfDConfig
