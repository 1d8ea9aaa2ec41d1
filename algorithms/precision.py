"""Numeric precision of the updates.

``fp32``: everything in float32. ``bf16``: the networks' matrix products run in bfloat16 under
``torch.autocast`` while the weights, the optimizers' state, the losses and the TD targets stay in
float32, and so does every network's output layer (``algorithms.networks.OutputLinear``: a
Q-value near 300 has a bfloat16 spacing of 2, rounding comparable to a step's reward). On CPUs
with AVX512-BF16 or AMX the matrix products are several times faster in bfloat16
(BENCHMARKS.md), and the ten-critic update is bound by them. Acting and evaluation always run in float32.

``auto`` (the default of ``harness run`` and of sweeps) is bf16 on a CPU whose instruction set
multiplies bfloat16 natively (AVX512-BF16 or AMX-BF16) and fp32 everywhere else, the GPU
included (bf16 has had its learning check on CPU only). A run records the precision it resolved
to in its ``config.yaml``, so a resume, or a rerun of that file elsewhere, keeps it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

PRECISIONS = ("fp32", "bf16")  # configs validate against this without importing torch
PRECISION_CHOICES = ("auto", *PRECISIONS)
NATIVE_BF16_FLAGS = ("avx512_bf16", "amx_bf16")  # /proc/cpuinfo's names


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The CPU's feature flags as Linux reports them; empty where that file does not exist."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return set()


def native_bf16(flags: set[str] | None = None) -> bool:
    """Whether this CPU multiplies bfloat16 natively (``flags``: the running CPU's when None)."""
    return not set(NATIVE_BF16_FLAGS).isdisjoint(cpu_flags() if flags is None else flags)


def resolve_precision(precision: str, device_type: str, flags: set[str] | None = None) -> str:
    """``auto`` → bf16 on a CPU with native bfloat16 matmuls, else fp32; fp32 / bf16 unchanged."""
    if precision not in PRECISION_CHOICES:
        raise ValueError(f"precision {precision!r} is not one of {PRECISION_CHOICES}")
    if precision != "auto":
        return precision
    return "bf16" if device_type == "cpu" and native_bf16(flags) else "fp32"


def emulated_bf16_warning(precision: str, device_type: str, flags: set[str] | None = None) -> str | None:
    """Why bf16 updates on this CPU are a mistake, or None where they are not: without AVX512-BF16
    or AMX-BF16, torch emulates bfloat16 matrix products, many times slower than float32 ones (AMD
    EPYC Zen 3, AVX2 only: 18x on the A-SILfD step, 56x on a 512x512 product; BENCHMARKS.md)."""
    if precision != "bf16" or device_type != "cpu" or native_bf16(flags):
        return None
    return ("bf16 updates on a CPU without AVX512-BF16 or AMX-BF16: torch emulates its bfloat16 matrix products, "
            "many times slower than float32 (BENCHMARKS.md); use --precision fp32, or auto")


def update_precision(device: torch.device, precision: str) -> torch.autocast:
    """The context every update (online and pre-training) runs in.

    Without autocast's weight cache: the cache keeps one bfloat16 copy of each weight (a leaf that
    requires grad) for as long as the context lasts, and optimizer steps inside it change the
    float32 weights, not the copy. With it, the 10k steps of a pre-training phase (one context)
    all ran the first step's weights and behaviour cloning failed (BC loss 0.22 against 0.05),
    and with ``utd`` > 1 every critic update of a step used the first one's critics. At ``utd`` 1
    no weight is used twice with gradients in one context (the actor's loss reads detached critic
    weights), so online A-SILfD ran the same with and without it, bit for bit.
    """
    import torch

    if precision not in PRECISIONS:
        raise ValueError(f"precision {precision!r} is not one of {PRECISIONS}")
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16", cache_enabled=False)
