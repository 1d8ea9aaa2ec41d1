"""Budgets: how long a trial runs, how often it is evaluated, and how a reduced budget shrinks
the parameters that are themselves budgets.

``scale`` multiplies the resolved value of every parameter whose name matches a pattern
(``*_steps``: start, behaviour-cloning and pre-training steps), ``cap`` bounds one (``utd`` of
UTD-heavy variants). Networks and every other hyperparameter are the method's own. A sweep
file's ``budgets:`` changes the built-in budgets key by key or adds its own (``schema.py``).
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field, replace
from typing import Any

from harness.core.errors import suggest
from harness.core.tasks import PAPER_EVAL_EPISODES, PAPER_EVAL_EVERY, PAPER_STEPS
from harness.sweep.errors import SweepError
from harness.trial.config import to_dict


@dataclass(frozen=True)
class Budget:
    steps: int
    """online environment steps of every trial"""
    eval_every: int
    """environment steps between evaluations"""
    eval_episodes: int
    """episodes per evaluation"""
    checkpoint_every: int
    """environment steps between checkpoints"""
    scale: dict[str, float] = field(default_factory=dict)
    """parameter-name pattern → factor on the resolved value (ints: rounded, at least 1 unless 0)"""
    cap: dict[str, float] = field(default_factory=dict)
    """parameter-name pattern → upper bound on the resolved value"""
    note: str = ""
    """what the budget is for, shown on screen and kept in sweep.json"""

    def reduced(self) -> bool:
        """Anything less than the ``paper`` budget: fewer steps than the paper's, scaled or capped
        parameters, or sparser evaluation than the authors' code's."""
        return (self.steps < PAPER_STEPS or bool(self.scale) or bool(self.cap)
                or self.eval_every > PAPER_EVAL_EVERY or self.eval_episodes < PAPER_EVAL_EPISODES)

    def describe(self) -> str:
        """One line: how this budget differs from the ``paper`` budget."""
        parts = [f"{self.steps} steps (paper {PAPER_STEPS})"]
        if self.eval_every > PAPER_EVAL_EVERY or self.eval_episodes < PAPER_EVAL_EPISODES:
            parts.append(f"evaluation every {self.eval_every} steps over {self.eval_episodes} episodes "
                         f"(authors' code: {PAPER_EVAL_EVERY}, {PAPER_EVAL_EPISODES})")
        if self.scale:
            parts.append("scaled " + ", ".join(f"{p}×{f:g}" for p, f in self.scale.items()))
        if self.cap:
            parts.append("capped " + ", ".join(f"{p}≤{c:g}" for p, c in self.cap.items()))
        return "; ".join(parts)


# The built-in budgets; a sweep file's `budgets:` changes them key by key or adds its own.
DEFAULT_BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {
        # sized for the whole paper_table1 grid (48 trials) on 2 cores; its wall time: BENCHMARKS.md, "Smoke sweep"
        "steps": 1000, "eval_every": 500, "eval_episodes": 2, "checkpoint_every": 500,
        "scale": {"start_steps": 0.025, "*_steps": 0.01}, "cap": {"utd": 2},
        "note": "smoke test of the plumbing: 1000 steps, 250 random start steps, pre-training "
                "steps ÷100, UTD ≤ 2; learning curves mean nothing at this budget",
    },
    "short": {
        "steps": 50_000, "eval_every": 5000, "eval_episodes": 5, "checkpoint_every": 10_000,
        "scale": {"*_steps": 0.2},
        "note": "a tenth of the paper's budget, with start and pre-training steps scaled alike",
    },
    "paper": {
        "steps": PAPER_STEPS, "eval_every": PAPER_EVAL_EVERY, "eval_episodes": PAPER_EVAL_EPISODES,
        "checkpoint_every": 10_000,
        "note": "the paper's 500k steps, evaluated as the authors' code does; meant for a cluster",
    },
}



def with_steps(budget: Budget, steps: int | None) -> Budget:
    """``budget`` with ``steps`` online steps instead of its own (``--steps``)."""
    if steps is None:
        return budget
    if steps < 1:
        raise SweepError(f"--steps must be at least 1, got {steps}")
    return replace(budget, steps=steps, note=f"{budget.note} (--steps {steps})".strip())


def builtin_budget(name: str, steps: int | None = None) -> Budget:
    """One of ``DEFAULT_BUDGETS`` (for commands without a sweep file, e.g. ``harness tune``)."""
    if name not in DEFAULT_BUDGETS:
        raise SweepError(f"unknown budget {name!r}.{suggest(name, list(DEFAULT_BUDGETS))}")
    values = DEFAULT_BUDGETS[name]
    budget = Budget(**{k: v for k, v in values.items() if k not in ("scale", "cap")},
                    scale=dict(values.get("scale", {})), cap=dict(values.get("cap", {})))
    return with_steps(budget, steps)


def _match(patterns: dict[str, float], name: str) -> float | None:
    """The factor of the most specific pattern naming ``name`` (an exact name beats a glob)."""
    if name in patterns:
        return patterns[name]
    for pattern, value in patterns.items():
        if fnmatch.fnmatchcase(name, pattern):
            return value
    return None


def scale_params(params: Any, budget: Budget) -> dict[str, Any]:
    """The budget's ``scale`` and ``cap`` applied to a resolved config: the changed fields."""
    changed: dict[str, Any] = {}
    for name, value in to_dict(params).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        new = value
        factor = _match(budget.scale, name)
        if factor is not None:
            new = (max(1, round(new * factor)) if new > 0 else new) if isinstance(value, int) else new * factor
        cap = _match(budget.cap, name)
        if cap is not None and new > cap:
            new = int(cap) if isinstance(value, int) else cap
        if new != value:
            changed[name] = new
    return changed
