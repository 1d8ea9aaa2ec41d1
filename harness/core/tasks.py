"""The benchmark's tasks and the protocol constants of Table 1 (torch- and gymnasium-free).

The tasks are the Gymnasium MuJoCo v5 versions of the paper's four v2 tasks; ``basic_reward``
is Table 1's threshold. The ``PAPER_*`` constants are the protocol a run or sweep is measured
against (with less it is 'reduced'): the paper's steps and seeds, and the evaluation cadence of
the authors' code, which the paper does not state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from harness.core.errors import HarnessError, suggest

PAPER_STEPS = 500_000
"""online environment steps of every run in the paper's Table 1"""
PAPER_EVAL_EVERY = 2000
"""environment steps between evaluations (the authors' code)"""
PAPER_EVAL_EPISODES = 10
"""deterministic-policy episodes per evaluation (the authors' code)"""
PAPER_SEEDS = (10, 20, 30)
"""the seeds of Table 1"""


@dataclass(frozen=True)
class TaskSpec:
    env_id: str
    """Gymnasium id, e.g. Hopper-v5"""
    family: str
    """the task without version: the key of the authors' per-task settings and demo files"""
    obs_dim: int
    """observation columns of the v5 task"""
    act_dim: int
    """action dimensions"""
    basic_reward: float
    """Table 1's "basic reward" threshold"""
    demo_obs_dim: int
    """observation columns in the paper's demo files, before the trailing time feature"""
    act_limit: float = 1.0
    """actions lie in [-act_limit, act_limit] in every dimension (all four tasks: 1)"""
    max_episode_steps: int = 1000
    """the time limit"""
    make_kwargs: dict[str, Any] = field(default_factory=dict)
    """extra ``gymnasium.make`` arguments"""


TASKS: dict[str, TaskSpec] = {
    spec.env_id: spec
    for spec in (
        TaskSpec("Hopper-v5", "Hopper", 11, 3, 3500.0, 11),
        TaskSpec("Walker2d-v5", "Walker2d", 17, 6, 3400.0, 17),
        TaskSpec("HalfCheetah-v5", "HalfCheetah", 17, 6, 6000.0, 17),
        # v2's Ant observation carried 84 contact-force columns that were all zero; v5 without
        # them keeps the same first 27 columns.
        TaskSpec("Ant-v5", "Ant", 27, 8, 4600.0, 111,
                 make_kwargs={"include_cfrc_ext_in_observation": False}),
    )
}
FAMILIES: dict[str, TaskSpec] = {spec.family: spec for spec in TASKS.values()}
"""task family (Hopper, ...) → task"""


def get_task(name: str) -> TaskSpec:
    if name not in TASKS:
        raise HarnessError(f"unknown task {name!r}.{suggest(name, list(TASKS))}")
    return TASKS[name]
