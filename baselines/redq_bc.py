"""REDQ-BC: REDQ-TD3 whose actor is first behaviour-cloned on the demonstrations (the A-SILfD
paper's Table 1 "REDQ-BC": "We use BC combined with expert demonstrations to initialize the
policy and then train the policy online"; Chen et al., AAMAS 2023).

Offline, ``bc_steps`` Adam steps of (``algorithms/pretraining.py``)

    L_BC(θ) = mean_{(s, a) ∈ D} (π_θ(s) − a)²

then ``redq`` online, unchanged: the demonstrations are not used online, and the first
``start_steps`` (10000) actions are still uniformly random, as in the authors' code
(``trainer/redq_td3_trainer.py``), while the critics learn on them.

Departures from the authors' code: they load BC weights trained elsewhere (``bc/*.pth``, recipe
not published); ours clones for ``bc_steps`` from the chosen demos, so the BC data always matches
the run's demo set. Their target actor stays at its random initialisation after the weights
are loaded; ours starts from the cloned actor.
"""

from __future__ import annotations

from dataclasses import dataclass

from algorithms.pretraining import BCPretraining, BCPretrainingConfig
from baselines.redq import REDQ, REDQConfig


@dataclass(frozen=True)
class REDQBCConfig(BCPretrainingConfig, REDQConfig):
    """``redq``'s settings plus ``bc_steps``."""


class REDQBC(BCPretraining, REDQ):
    Config = REDQBCConfig
