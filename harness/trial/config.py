"""Typed run configuration: dataclasses, loaded from YAML and ``key=value`` overrides.

A run is described by a ``RunConfig`` (what to train, where, for how long) and the chosen
algorithm's own frozen config dataclass (its hyperparameters). Algorithm settings are
resolved in three layers, later ones winning: the dataclass defaults (the authors' settings),
the algorithm's per-task defaults (e.g. A-SILfD's λ floor), then the user's overrides.

YAML is read with ``yaml.safe_load`` only: configs are untrusted and never construct objects.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import yaml

from algorithms.precision import PRECISION_CHOICES, resolve_precision
from harness.core.errors import ConfigError, shown, suggest
from harness.core.rundir import recorded_run_keys
from harness.core.tasks import PAPER_EVAL_EPISODES, PAPER_EVAL_EVERY, PAPER_STEPS

DEVICE_PATTERN = re.compile(r"auto|cpu|cuda(:\d+)?")
SEED_MAX = 2**32 - 1
MAX_THREADS = 1024
INT_MAX = 2**63 - 1  # torch's and numpy's int64
DEVICE_HELP = "auto (cuda when available, else cpu), cpu, cuda or cuda:N"


@dataclass(frozen=True)
class RunConfig:
    algo: str = "asilfd"
    """algorithm name (``harness algos`` lists them)"""
    task: str = "Hopper-v5"
    """Gymnasium task id"""
    demos: str = "expert"
    """demo set (expert, mixed, imperfect, or a stored set's name), minari:<dataset_id>, a path
    to an .npz file, or 'none'"""
    demos_dir: str | None = None
    """where demo sets live (default: $HARNESS_DEMOS_DIR, else the user cache directory)"""
    fetch_demos: bool = True
    """fetch a missing demo set of the paper's from its upstream repository (--no-fetch: False)"""
    seed: int = 10
    """seed of networks, buffers, exploration and environments"""
    steps: int = PAPER_STEPS
    """online environment steps"""
    eval_every: int = PAPER_EVAL_EVERY
    """environment steps between evaluations (checked at episode ends)"""
    eval_episodes: int = PAPER_EVAL_EPISODES
    """deterministic-policy episodes per evaluation"""
    checkpoint_every: int = 10_000
    """environment steps between checkpoints (written at the next episode end)"""
    threads: int = 2
    """torch CPU threads; beyond the idle cores they slow a run (README: 16.6 env steps/s at 2 against 56 at 1)"""
    device: str = "auto"
    """torch device: auto (cuda when available, else cpu), cpu, cuda or cuda:N"""
    precision: str = "auto"
    """precision of the updates: fp32, bf16 (matmuls in bfloat16; weights, optimizer state and
    losses in float32), or auto (bf16 on a CPU with native bfloat16 matmuls, else fp32; a run
    writes what it resolved to into its config.yaml)"""
    compile: bool = False
    """torch.compile (inductor) the critic loss: ~10% faster once compiled (5–30 s), losses equal
    to eager within float32 rounding, not bit-for-bit (BENCHMARKS.md)"""

    def __post_init__(self) -> None:
        for name in ("steps", "eval_every", "eval_episodes", "checkpoint_every", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.precision not in PRECISION_CHOICES:
            raise ConfigError(f"precision {shown(self.precision)} is not one of {', '.join(PRECISION_CHOICES)}")
        if self.threads > MAX_THREADS:  # torch segfaults at exit with 100000
            raise ConfigError(f"threads must be at most {MAX_THREADS}, got {self.threads}")
        if not 0 <= self.seed <= SEED_MAX:
            raise ConfigError(f"seed must be in [0, {SEED_MAX}] (numpy's seed range), got {self.seed}")
        if not DEVICE_PATTERN.fullmatch(self.device):
            raise ConfigError(f"device {shown(self.device)} is not one of {DEVICE_HELP}")


def resolve_run_precision(run: RunConfig, device_type: str) -> RunConfig:
    """``run`` with precision ``auto`` resolved for a device of ``device_type`` (cpu, cuda): the one
    place a run's ``auto`` becomes fp32 or bf16. A run resolves it for the device it trains on
    (``harness.trial.device.with_resolved_precision``); a sweep, once on its driver, for the device
    its trials name (``harness.sweep.grid.expand``), so that every trial runs at one precision."""
    return replace(run, precision=resolve_precision(run.precision, device_type))


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Check a YAML value against a field's type, converting where YAML is looser (int→float,
    list→tuple)."""
    hint = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if hint in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(value, inner[0], key)
    if annotation is bool:
        if isinstance(value, bool):
            return value
    elif annotation is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, int) and not isinstance(value, bool):
            if abs(value) > INT_MAX:
                raise ConfigError(f"config key {key!r}: {shown(value)} is beyond a 64-bit integer")
            return value
    elif annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):  # NaN passes every range check: refused for every field
                raise ConfigError(f"config key {key!r}: {value} is not a finite number")
            return float(value)
    elif annotation is str:
        if isinstance(value, str):
            return value
    elif hint is tuple:
        if isinstance(value, (list, tuple)):
            return tuple(_coerce(v, args[0], key) for v in value)
    else:
        return value
    expected = getattr(annotation, "__name__", annotation)
    raise ConfigError(f"config key {key!r}: {shown(value)} is not a valid {expected}")


def build(cls: type, values: dict[str, Any], where: str = "config") -> Any:
    """``cls(**values)`` with unknown keys and wrong types reported by name."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in fields(cls)]
    unknown = [k for k in values if k not in names]
    if unknown:
        raise ConfigError(f"{where}: unknown key {shown(unknown[0])}.{suggest(str(unknown[0]), names)}")
    try:
        coerced = {k: _coerce(v, hints[k], k) for k, v in values.items()}
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    try:
        return cls(**coerced)
    except (ValueError, TypeError) as e:
        raise ConfigError(f"{where}: {e}") from e


def safe_yaml(text: str) -> Any:
    """``yaml.safe_load``; a value its constructors cannot build (a 13th month, an integer of more
    than 4300 digits) or nesting too deep to parse raise ``yaml.YAMLError`` like other bad YAML."""
    try:
        return yaml.safe_load(text)
    except RecursionError as e:
        raise yaml.YAMLError("nested too deeply") from e
    except ValueError as e:
        raise yaml.YAMLError(str(e).partition(";")[0]) from e  # not Python's advice on its digit limit


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """``["ratio=0.5", "hidden=[256]"]`` → ``{"ratio": 0.5, "hidden": [256]}`` (YAML values)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or not key:
            raise ConfigError(f"override {shown(pair)} is not of the form key=value")
        try:
            out[key.strip()] = safe_yaml(raw)
        except yaml.YAMLError as e:
            raise ConfigError(f"override {shown(pair)}: value is not valid YAML ({e})") from e
    return out


def read_yaml(path: Path | str) -> dict[str, Any]:
    path = Path(path)
    try:
        data = safe_yaml(path.read_text())
    except OSError as e:
        raise ConfigError(f"cannot read config file {path}: {e.strerror}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"config file {path} is not UTF-8 text ({e.reason} at byte {e.start})") from e
    except yaml.YAMLError as e:
        raise ConfigError(f"config file {path} is not valid YAML: {e}") from e
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping, not {type(data).__name__}")
    return data


def to_dict(cfg: Any) -> dict[str, Any]:
    """A config dataclass as plain YAML-safe values (tuples become lists)."""
    def plain(v: Any) -> Any:
        return list(v) if isinstance(v, tuple) else v
    return {k: plain(v) for k, v in dataclasses.asdict(cfg).items()}


def config_text(run: RunConfig, params: Any) -> str:
    """A run's resolved configuration as its ``config.yaml`` holds it: ``run`` and ``params``."""
    return yaml.safe_dump({"run": to_dict(run), "params": to_dict(params)}, sort_keys=False)


def read_config_file(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``--config FILE``: run keys and algorithm parameters. Either form: run keys at the top
    level beside a ``params`` mapping, or a run's own ``config.yaml`` (``run`` and ``params``)."""
    data = read_yaml(path)
    params = data.pop("params", None) or {}
    if not isinstance(params, dict):
        raise ConfigError(f"config file {path}: 'params' must be a mapping")
    if "run" in data:
        run = data.pop("run")
        if not isinstance(run, dict):
            raise ConfigError(f"config file {path}: 'run' must be a mapping")
        if data:
            raise ConfigError(f"config file {path}: run keys go either under 'run' or at the top level, "
                              f"not both (found {shown(list(data))} beside 'run')")
        data = recorded_run_keys(run)
    return data, params
