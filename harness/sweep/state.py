"""Reading ``sweep.json`` back (``--resume``, reports): every value the driver relies on checked."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.core import validate
from harness.sweep.errors import SweepError


def read_state(path: Path) -> dict[str, Any]:
    """``sweep.json`` with its types and ranges checked; a bad one fails naming the value."""
    try:
        state = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise SweepError(f"cannot resume from {path}: it is not readable JSON ({e})") from e
    if not isinstance(state, dict) or not {"budget", "trials"} <= set(state):
        raise SweepError(f"cannot resume from {path}: it is not a sweep state (no budget / trials)")
    try:
        if not isinstance(state["budget"], str):
            raise validate.CorruptFile(f"{path}: budget must be a name, not {state['budget']!r}")
        for i, trial in enumerate(validate.sequence(state["trials"], f"{path}: trials")):
            trial = validate.mapping(trial, f"{path}: trials[{i}]")
            if not isinstance(trial.get("trial_id"), str):
                raise validate.CorruptFile(f"{path}: trials[{i}] has no trial_id string")
            validate.mapping(trial.get("run"), f"{path}: trials[{i}].run")
        if state.get("steps_override") is not None:
            validate.integer(state["steps_override"], f"{path}: steps_override", low=1)
        if state.get("demos_dir") is not None and not isinstance(state["demos_dir"], str):
            raise validate.CorruptFile(f"{path}: demos_dir must be a path, not {state['demos_dir']!r}")
        for key, values in validate.mapping(state.get("only", {}), f"{path}: only").items():
            if not all(isinstance(v, str) for v in validate.sequence(values, f"{path}: only.{key}")):
                raise validate.CorruptFile(f"{path}: only.{key} must list strings")
        for i, launch in enumerate(validate.sequence(state.get("launches", []), f"{path}: launches")):
            validate.number(validate.mapping(launch, f"{path}: launches[{i}]").get("wall_time"),
                            f"{path}: launches[{i}].wall_time", low=0.0)
    except validate.CorruptFile as e:
        raise SweepError(f"cannot resume: {e}") from e
    return state
