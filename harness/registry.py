"""Name → algorithm. Every method the harness can run is one entry here."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from algorithms.asilfd import AUTHORS_TASK_DEFAULTS, ASILfD
from algorithms.base import Algorithm
from algorithms.pretraining import AUTHORS_PRETRAIN_STEPS
from baselines.awac import AWAC
from baselines.dac import DAC
from baselines.iql import IQL
from baselines.opolo import OPOLO, OPOLO_TASK_DEFAULTS
from baselines.redq import REDQ
from baselines.redq_bc import REDQBC
from baselines.redq_lfd import REDQLfD
from baselines.sail import SAIL
from baselines.td3 import TD3, TD3BCInit, TD3LfD
from baselines.td3_bc import TD3BC
from harness.config import build
from harness.errors import HarnessError, suggest
from harness.tasks import TaskSpec


@dataclass(frozen=True)
class AlgoEntry:
    cls: type[Algorithm]
    description: str
    task_defaults: dict[str, dict[str, Any]] = field(default_factory=dict)
    """per task family (Hopper, ...): settings that override the config's defaults"""

    def make_config(self, task: TaskSpec, overrides: dict[str, Any]) -> Any:
        values = {**self.task_defaults.get(task.family, {}), **overrides}
        return build(self.cls.Config, values, where=f"{self.cls.name} params")


ALGORITHMS: dict[str, AlgoEntry] = {
    "asilfd": AlgoEntry(
        ASILfD,
        "A-SILfD (AAMAS 2023): REDQ-TD3 + experience buffer B_e + decaying policy constraint",
        AUTHORS_TASK_DEFAULTS,
    ),
    "redq": AlgoEntry(REDQ, "REDQ (Chen et al. 2021) on TD3: 10 critics, min over 2, actor on the mean Q; no demos"),
    "redq_bc": AlgoEntry(REDQBC, "REDQ-TD3 after behaviour cloning of the actor on the demos; demos unused online"),
    "redq_lfd": AlgoEntry(
        REDQLfD,
        "REDQ-TD3 pre-trained offline on the demos in its replay buffer, which keeps them online",
        AUTHORS_PRETRAIN_STEPS,
    ),
    "td3": AlgoEntry(TD3, "TD3 (Fujimoto et al. 2018) from scratch: twin critics, target smoothing, delayed actor"),
    "td3_bc": AlgoEntry(
        TD3BC,
        "TD3+BC (Fujimoto & Gu 2021) offline on the demos, then fine-tuned online with them in the buffer",
        AUTHORS_PRETRAIN_STEPS,
    ),
    "td3_bc_init": AlgoEntry(TD3BCInit, "TD3 after behaviour cloning of the actor on the demos (Fig. 3 'TD3-BC')"),
    "td3_lfd": AlgoEntry(
        TD3LfD,
        "TD3 pre-trained offline on the demos in its replay buffer, which keeps them online (Fig. 3 'TD3-LfD')",
        AUTHORS_PRETRAIN_STEPS,
    ),
    "awac": AlgoEntry(
        AWAC,
        "AWAC (Nair et al. 2020) offline on the demos, then online with them in the buffer: exp(A/λ)-weighted policy",
        AUTHORS_PRETRAIN_STEPS,
    ),
    "iql": AlgoEntry(
        IQL,
        "IQL (Kostrikov et al. 2022) offline on the demos, fine-tuned online: expectile V, exp(βA)-weighted actor",
        AUTHORS_PRETRAIN_STEPS,
    ),
    "dac": AlgoEntry(DAC, "DAC (Kostrikov et al. 2019) on TD3: (s, a) discriminator reward only, absorbing states"),
    "opolo": AlgoEntry(
        OPOLO,
        "OPOLO (Zhu et al. 2020) on TD3: state-only (s, s') discriminator, dual objective, inverse-action regulariser",
        OPOLO_TASK_DEFAULTS,
    ),
    "sail": AlgoEntry(SAIL, "SAIL (Zhu et al. 2022) on TD3: self-adaptive teacher buffer, r_env + 0.1 r_D"),
}


def get_algo(name: str) -> AlgoEntry:
    if name not in ALGORITHMS:
        raise HarnessError(f"unknown algorithm {name!r}.{suggest(name, list(ALGORITHMS))}")
    return ALGORITHMS[name]
