"""The field checks that every method's config shares, each written once.

A config's ``__post_init__`` calls them with the names of its fields; each raises ``ValueError``
naming the field and its value (the harness turns it into a one-line error naming the config).
"""

from __future__ import annotations

from typing import Any


def at_least_one(cfg: Any, *names: str) -> None:
    for name in names:
        if getattr(cfg, name) < 1:
            raise ValueError(f"{name} must be at least 1, got {getattr(cfg, name)}")


def non_negative(cfg: Any, *names: str) -> None:
    for name in names:
        if not getattr(cfg, name) >= 0:  # also refuses nan
            raise ValueError(f"{name} must be 0 or more, got {getattr(cfg, name)}")


def positive(cfg: Any, *names: str) -> None:
    for name in names:
        if not getattr(cfg, name) > 0:  # also refuses nan
            raise ValueError(f"{name} must be positive, got {getattr(cfg, name)}")


def one_of(cfg: Any, name: str, choices: tuple[str, ...]) -> None:
    if getattr(cfg, name) not in choices:
        raise ValueError(f"{name} {getattr(cfg, name)!r} is not one of {choices}")


def discount_and_polyak(cfg: Any) -> None:
    """γ in [0, 1] and τ in (0, 1]."""
    if not 0.0 <= cfg.gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {cfg.gamma}")
    if not 0.0 < cfg.tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1], got {cfg.tau}")
