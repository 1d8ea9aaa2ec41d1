"""REDQ-LfD: REDQ-TD3 pre-trained on the demonstrations in its replay buffer (the A-SILfD paper's
Table 1 "REDQ-LfD": "We use the offline data for pre-training before the REDQ-TD3 training and
still use the offline data for the subsequent online training"; Chen et al., AAMAS 2023, after
DDPGfD, Večerík et al. 2017).

1. The demonstrations D go into the (single) replay buffer B_m, marked ``is_demo``.
2. ``pretrain_steps`` REDQ-TD3 updates on batches drawn from D alone, the same losses as online
   and no BC term (``algorithms/pretraining.py``):

       L_critic = mean_{i, batch} (Q_φi(s, a) − y)²,    L_actor = −mean_batch Q̄(s, π_θ(s))

3. ``redq`` online with D kept in B_m, so each online batch draws demos and agent data
   uniformly from their union.

Per-task pre-training steps are the authors' (``configs/mujoco/*.yaml``, ``redq.pretrain_epoch``):
Hopper 10k, Walker2d 20k, HalfCheetah 30k, Ant 10k (``AUTHORS_PRETRAIN_STEPS``). As in their
code, the first ``start_steps`` online actions are still uniformly random.
"""

from __future__ import annotations

from dataclasses import dataclass

from algorithms.pretraining import DemoReplayPretraining, DemoReplayPretrainingConfig
from baselines.redq import REDQ, REDQConfig


@dataclass(frozen=True)
class REDQLfDConfig(DemoReplayPretrainingConfig, REDQConfig):
    """``redq``'s settings plus ``pretrain_steps``."""


class REDQLfD(DemoReplayPretraining, REDQ):
    Config = REDQLfDConfig
