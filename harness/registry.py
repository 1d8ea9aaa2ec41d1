"""Name → algorithm. Every method the harness can run is one entry here."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from algorithms.asilfd import AUTHORS_TASK_DEFAULTS, ASILfD
from algorithms.base import Algorithm
from harness.config import build
from harness.envs import HarnessError, TaskSpec, suggest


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
}


def get_algo(name: str) -> AlgoEntry:
    if name not in ALGORITHMS:
        raise HarnessError(f"unknown algorithm {name!r}.{suggest(name, list(ALGORITHMS))}")
    return ALGORITHMS[name]
