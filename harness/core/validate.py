"""Type and range checks of values read back from the harness's own files (checkpoints,
``status.json``, ``sweep.json``): a file edited, truncated or written by another version fails
with a one-line error naming the file and the value, never with a traceback or silently wrong
numbers (a negative row count would otherwise drop rows)."""

from __future__ import annotations

import math
import numbers
import pickle
from pathlib import Path
from typing import Any

from harness.core.errors import HarnessError, reason, shown


class CorruptFile(HarnessError):
    """A harness file whose content is not what the harness writes."""


def integer(value: Any, where: str, low: int = 0, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]`` (bools and floats refused: the harness writes ints)."""
    if isinstance(value, bool) or not isinstance(value, int):
        # torch.load gives plain ints; a 0-d integer tensor or numpy int is fine too
        if not (hasattr(value, "item") and isinstance(value.item(), int) and not isinstance(value.item(), bool)):
            raise CorruptFile(f"{where} must be an integer, not {shown(value)}")
        value = value.item()
    if value < low or (high is not None and value > high):
        bounds = f"at least {low}" if high is None else f"in [{low}, {high}]"
        raise CorruptFile(f"{where} must be {bounds}, got {shown(value)}")
    return int(value)


def number(value: Any, where: str, low: float = -math.inf, allow_nan: bool = False) -> float:
    """``value`` as a float ≥ ``low``, finite (NaN only where ``allow_nan``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise CorruptFile(f"{where} must be a number, not {shown(value)}")
    value = float(value)
    if math.isnan(value):
        if allow_nan:
            return value
        raise CorruptFile(f"{where} is NaN")
    if math.isinf(value) or value < low:
        raise CorruptFile(f"{where} must be finite and at least {low}, got {value}")
    return value


def mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise CorruptFile(f"{where} must be a mapping of names, not {type(value).__name__}")
    return value


def sequence(value: Any, where: str) -> list[Any]:
    if not isinstance(value, (list, tuple)):
        raise CorruptFile(f"{where} must be a list, not {type(value).__name__}")
    return list(value)


def choice(value: Any, where: str, valid: tuple[str, ...]) -> str:
    if value not in valid:
        raise CorruptFile(f"{where} must be one of {', '.join(valid)}, not {shown(value)}")
    return value


def load_tensors(path: Path, what: str) -> Any:
    """``torch.load`` of a harness weights file on the CPU, tensors and plain values only: a file
    holding any other object is refused, never unpickled, and never with torch's advice to load it
    with ``weights_only=False`` (the file is untrusted)."""
    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        if isinstance(e, pickle.UnpicklingError) or "weights_only" in str(e):
            raise CorruptFile(f"{what} {path} cannot be read: it holds objects other than tensors and plain "
                              "values, and is refused (a weights file is untrusted: nothing in it is unpickled)") from e
        raise CorruptFile(f"{what} {path} cannot be read: {reason(e)}") from e
