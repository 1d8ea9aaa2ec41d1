"""Name → method. Every method the harness can run is one entry here, and the entry is everything
the rest of the harness knows of it: its class, its one-line description, its label and place in
the figures and tables, and its per-task defaults. Its key is the method's one name: the class
gets it as ``name`` when the registry imports it, and configs and run directories record it.

The class (and with it torch) is imported the first time ``entry.cls`` is read, so that the reports
and ``harness --help`` can read labels and order without it. A method defined elsewhere is added
with ``register`` (``docs/extending.md``); Ray workers and other processes find it through the
modules named in ``$HARNESS_PLUGINS``, imported with this one.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

from harness.core.errors import HarnessError, suggest
from harness.core.tasks import TaskSpec
from harness.trial.config import build

PLUGINS_ENV = "HARNESS_PLUGINS"
"""comma-separated modules that ``register`` methods of their own, imported with the registry"""


def _resolve(path: str) -> Any:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class AlgoEntry:
    path: str
    """``module:Class`` of the method's ``Algorithm`` subclass"""
    description: str
    """one line for ``harness algos``"""
    label: str
    """the method's name in figures and tables"""
    order: int | None = None
    """its place in the figures' legends and the tables' rows (Table 1's, then Figure 4's, A-SILfD
    last; colours follow it); None: after those, alphabetically"""
    task_defaults_path: str | None = None
    """``module:NAME`` of a per-task-family mapping of settings that override the config's defaults"""
    name: str = field(default="", compare=False)
    """its key in ``ALGORITHMS``, filled in there (and by ``register``), not given"""

    @cached_property
    def cls(self) -> type:
        """The ``Algorithm`` subclass, imported now, its ``name`` set to the entry's."""
        cls = _resolve(self.path)
        cls.name = self.name
        return cls

    @cached_property
    def task_defaults(self) -> dict[str, dict[str, Any]]:
        """per task family (Hopper, ...): settings that override the config's defaults"""
        return _resolve(self.task_defaults_path) if self.task_defaults_path else {}

    def make_config(self, task: TaskSpec, overrides: dict[str, Any]) -> Any:
        values = {**self.task_defaults.get(task.family, {}), **overrides}
        return build(self.cls.Config, values, where=f"{self.name} params")


AUTHORS_PRETRAIN = "algorithms.pretraining:AUTHORS_PRETRAIN_STEPS"

ALGORITHMS: dict[str, AlgoEntry] = {
    "asilfd": AlgoEntry(
        "algorithms.asilfd:ASILfD",
        "A-SILfD (AAMAS 2023): REDQ-TD3 + experience buffer B_e + decaying policy constraint",
        "A-SILfD", 10, "algorithms.asilfd:AUTHORS_TASK_DEFAULTS",
    ),
    "redq": AlgoEntry("baselines.redq:REDQ",
                      "REDQ (Chen et al. 2021) on TD3: 10 critics, min over 2, actor on the mean Q; no demos",
                      "REDQ", 0),
    "redq_bc": AlgoEntry("baselines.redq_bc:REDQBC",
                         "REDQ-TD3 after behaviour cloning of the actor on the demos; demos unused online",
                         "REDQ-BC", 1),
    "redq_lfd": AlgoEntry(
        "baselines.redq_lfd:REDQLfD",
        "REDQ-TD3 pre-trained offline on the demos in its replay buffer, which keeps them online",
        "REDQ-LfD", 2, AUTHORS_PRETRAIN,
    ),
    "td3": AlgoEntry("baselines.td3:TD3",
                     "TD3 (Fujimoto et al. 2018) from scratch: twin critics, target smoothing, delayed actor",
                     "TD3", 3),
    "td3_bc": AlgoEntry(
        "baselines.td3_bc:TD3BC",
        "TD3+BC (Fujimoto & Gu 2021) offline on the demos, then fine-tuned online with them in the buffer",
        "TD3+BC", 4, AUTHORS_PRETRAIN,
    ),
    "td3_bc_init": AlgoEntry("baselines.td3:TD3BCInit",
                             "TD3 after behaviour cloning of the actor on the demos (Fig. 3 'TD3-BC')",
                             "TD3 (BC init)"),
    "td3_lfd": AlgoEntry(
        "baselines.td3:TD3LfD",
        "TD3 pre-trained offline on the demos in its replay buffer, which keeps them online (Fig. 3 'TD3-LfD')",
        "TD3-LfD", None, AUTHORS_PRETRAIN,
    ),
    "awac": AlgoEntry(
        "baselines.awac:AWAC",
        "AWAC (Nair et al. 2020) offline on the demos, then online with them in the buffer: exp(A/λ)-weighted policy",
        "AWAC", 5, AUTHORS_PRETRAIN,
    ),
    "iql": AlgoEntry(
        "baselines.iql:IQL",
        "IQL (Kostrikov et al. 2022) offline on the demos, fine-tuned online: expectile V, exp(βA)-weighted actor",
        "IQL", 6, AUTHORS_PRETRAIN,
    ),
    "dac": AlgoEntry("baselines.dac:DAC",
                     "DAC (Kostrikov et al. 2019) on TD3: (s, a) discriminator reward only, absorbing states",
                     "DAC", 7),
    "opolo": AlgoEntry(
        "baselines.opolo:OPOLO",
        "OPOLO (Zhu et al. 2020) on TD3: state-only (s, s') discriminator, dual objective, inverse-action regulariser",
        "OPOLO", 8, "baselines.opolo:OPOLO_TASK_DEFAULTS",
    ),
    "sail": AlgoEntry("baselines.sail:SAIL",
                      "SAIL (Zhu et al. 2022) on TD3: self-adaptive teacher buffer, r_env + 0.1 r_D",
                      "SAIL", 9),
}
ALGORITHMS = {name: replace(entry, name=name) for name, entry in ALGORITHMS.items()}  # each told its key


def register(name: str, entry: AlgoEntry) -> None:
    """Add a method defined outside this package (``docs/extending.md``)."""
    if name in ALGORITHMS and ALGORITHMS[name] != entry:
        raise HarnessError(f"algorithm {name!r} is registered already, as {ALGORITHMS[name].path}")
    ALGORITHMS[name] = replace(entry, name=name)


def get_algo(name: str) -> AlgoEntry:
    if name not in ALGORITHMS:
        raise HarnessError(f"unknown algorithm {name!r}.{suggest(name, list(ALGORITHMS))}")
    return ALGORITHMS[name]


def method_order() -> tuple[str, ...]:
    """The registered methods that have a place in the figures and tables, in that order."""
    placed = [(entry.order, name) for name, entry in ALGORITHMS.items() if entry.order is not None]
    return tuple(name for _, name in sorted(placed))


for _plugin in filter(None, (m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(","))):
    try:
        importlib.import_module(_plugin)  # registers its methods
    except ImportError as e:
        raise HarnessError(f"${PLUGINS_ENV}: cannot import {_plugin!r} ({e})") from e
