"""Schedules for the weight λ of A-SILfD's policy constraint.

All schedules start at ``lambda0`` and never go below ``lambda_min``.

- ``step`` (the authors' implementation, our default): λ drops by ``lambda_decrement`` every
  ``lambda_interval`` environment steps.
- ``linear``: from λ₀ to λ_min over ``lambda_horizon`` steps (the other schedules' horizon too).
- ``exponential``: λ_min + (λ₀ − λ_min)·exp(−5 t / horizon) (down to ≈0.7% of the gap at t = horizon).
- ``cosine``: λ_min + (λ₀ − λ_min)·(1 + cos(π t / horizon)) / 2, λ_min after the horizon.
- ``constant``: λ₀ throughout; λ₀ = 0 switches the constraint off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from algorithms import config_checks as checks

SCHEDULES = ("step", "linear", "exponential", "cosine", "constant")


@dataclass(frozen=True)
class LambdaConfig:
    """λ's settings, as fields of a method's config (``ASILfDConfig`` inherits them)."""

    lambda_schedule: str = "step"
    """λ schedule: step (authors), linear, exponential, cosine, constant"""
    lambda0: float = 1.0
    """λ at the first step (the paper: "initial 1")"""
    lambda_min: float = 0.2
    """λ floor; the authors tune it per task (Hopper 0.2, Walker2d 0.1, Ant 0.1, HalfCheetah 0.0)"""
    lambda_decrement: float = 0.02
    """step schedule: drop of λ each interval"""
    lambda_interval: int = 1000
    """step schedule: environment steps between drops"""
    lambda_horizon: int = 200_000
    """linear/exponential/cosine schedules: steps from λ₀ to λ_min"""


class LambdaSchedule:
    """λ at an environment step, under the settings of a ``LambdaConfig``."""

    def __init__(self, cfg: LambdaConfig):
        if cfg.lambda_schedule not in SCHEDULES:
            raise ValueError(f"lambda schedule kind {cfg.lambda_schedule!r} is not one of {SCHEDULES}")
        if cfg.lambda_interval <= 0 or cfg.lambda_horizon <= 0:
            raise ValueError("lambda schedule interval and horizon must be positive")
        checks.non_negative(cfg, "lambda0", "lambda_min", "lambda_decrement")
        self.cfg = cfg

    def __call__(self, step: int) -> float:
        c = self.cfg
        gap = c.lambda0 - c.lambda_min
        progress = min(step / c.lambda_horizon, 1.0)
        if c.lambda_schedule == "step":
            value = c.lambda0 - c.lambda_decrement * (step // c.lambda_interval)
        elif c.lambda_schedule == "linear":
            value = c.lambda0 - gap * progress
        elif c.lambda_schedule == "exponential":
            value = c.lambda_min + gap * math.exp(-5.0 * step / c.lambda_horizon)
        elif c.lambda_schedule == "cosine":
            value = c.lambda_min + gap * 0.5 * (1.0 + math.cos(math.pi * progress))
        else:
            value = c.lambda0
        return max(value, c.lambda_min) if c.lambda_schedule != "constant" else value
