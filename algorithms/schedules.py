"""Schedules for the weight λ of A-SILfD's policy constraint.

All schedules start at ``lambda0`` and never go below ``lambda_min``.

- ``step`` (the authors' implementation, our default): λ drops by ``decrement`` every
  ``interval`` environment steps.
- ``linear``: from λ₀ to λ_min over ``horizon`` steps.
- ``exponential``: λ_min + (λ₀ − λ_min)·exp(−5 t / horizon) (down to ≈0.7% of the gap at t = horizon).
- ``cosine``: λ_min + (λ₀ − λ_min)·(1 + cos(π t / horizon)) / 2, λ_min after the horizon.
- ``constant``: λ₀ throughout; λ₀ = 0 switches the constraint off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SCHEDULES = ("step", "linear", "exponential", "cosine", "constant")


@dataclass(frozen=True)
class LambdaSchedule:
    kind: str = "step"
    """one of step, linear, exponential, cosine, constant"""
    lambda0: float = 1.0
    """λ at step 0 (the paper: "initial 1")"""
    lambda_min: float = 0.0
    """floor; the authors tune it per task (Hopper 0.2, Walker2d 0.1, Ant 0.1, HalfCheetah 0)"""
    decrement: float = 0.02
    """step schedule: how much λ drops each interval"""
    interval: int = 1000
    """step schedule: environment steps between drops"""
    horizon: int = 200_000
    """linear / exponential / cosine: steps over which λ goes from λ₀ to λ_min"""

    def __post_init__(self) -> None:
        if self.kind not in SCHEDULES:
            raise ValueError(f"lambda schedule kind {self.kind!r} is not one of {SCHEDULES}")
        if self.interval <= 0 or self.horizon <= 0:
            raise ValueError("lambda schedule interval and horizon must be positive")

    def __call__(self, step: int) -> float:
        gap = self.lambda0 - self.lambda_min
        progress = min(step / self.horizon, 1.0)
        if self.kind == "step":
            value = self.lambda0 - self.decrement * (step // self.interval)
        elif self.kind == "linear":
            value = self.lambda0 - gap * progress
        elif self.kind == "exponential":
            value = self.lambda_min + gap * math.exp(-5.0 * step / self.horizon)
        elif self.kind == "cosine":
            value = self.lambda_min + gap * 0.5 * (1.0 + math.cos(math.pi * progress))
        else:
            value = self.lambda0
        return max(value, self.lambda_min) if self.kind != "constant" else value
