"""``--device``: which torch device a run trains on."""

from __future__ import annotations

import torch

from harness.core.errors import HarnessError
from harness.trial.config import DEVICE_HELP, DEVICE_PATTERN, RunConfig, resolve_run_precision


def with_resolved_precision(run: RunConfig) -> RunConfig:
    """``run`` with precision ``auto`` resolved for the device it trains on here (a device the host
    lacks fails here, whatever the precision)."""
    return resolve_run_precision(run, resolve_device(run.device).type)


def resolve_device(name: str) -> torch.device:
    """The torch device for ``name``; a one-line error where it does not exist here."""
    if not DEVICE_PATTERN.fullmatch(name):
        raise HarnessError(f"device {name!r} is not one of {DEVICE_HELP}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise HarnessError(
                f"device {name!r}: this torch ({torch.__version__}) sees no CUDA GPU; use --device cpu, "
                "or install a CUDA build of torch (README, Install)"
            )
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise HarnessError(f"device {name!r}: only {torch.cuda.device_count()} CUDA device(s) here")
    return device
