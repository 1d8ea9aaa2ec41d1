"""Numeric precision of the updates.

``fp32``: everything in float32. ``bf16``: the networks' matrix products run in bfloat16 under
``torch.autocast`` while the weights, the optimizers' state, the losses and the TD targets stay in
float32, and so does every network's output layer (``algorithms.networks.OutputLinear``: a
Q-value near 300 has a bfloat16 spacing of 2, rounding comparable to a step's reward). On CPUs
with AVX512-BF16 or AMX the matrix products are several times faster in bfloat16
(BENCHMARKS.md), and the ten-critic update is bound by them. Acting and evaluation always run in float32.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

PRECISIONS = ("fp32", "bf16")  # configs validate against this without importing torch


def update_precision(device: torch.device, precision: str) -> torch.autocast:
    """The context every update (online and pre-training) runs in."""
    import torch

    if precision not in PRECISIONS:
        raise ValueError(f"precision {precision!r} is not one of {PRECISIONS}")
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16")
