"""The tuning spaces of ``harness tune`` and the files it writes: ``tuned: SPACE`` and
``lambda: tuned`` in a run's or a sweep's parameters (``resolve_tuned``), and the instruction
that names them (``how_to_use``). No torch, no Ray: ``harness run`` and sweep files read tuned
files through here. See harness/tune/study.py for the search."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from algorithms.schedules import SCHEDULES
from harness.core import validate
from harness.core.errors import ConfigError, HarnessError, shown
from harness.core.tasks import PAPER_STEPS
from harness.trial.config import read_yaml

TUNED_DIR_ENV = "HARNESS_TUNED_DIR"
TIME_KEYS = ("lambda_interval", "lambda_horizon")
"""tuned parameters measured in environment steps: rescaled to the run's budget"""
AUTHORS_INTERVAL = 1000  # the step schedule's interval in the authors' code, at PAPER_STEPS
TUNED_KEY = "tuned"
"""the override key that reads any space's tuned file (``lambda`` reads the λ space's too)"""


# ---------------------------------------------------------------------- the spaces
def suggest_lambda(trial: Any, steps: int) -> dict[str, Any]:
    """One point of the λ space, as A-SILfD parameters."""
    schedule = trial.suggest_categorical("lambda_schedule", SCHEDULES)
    lambda0 = trial.suggest_float("lambda0", 0.05, 2.0, log=True)
    params: dict[str, Any] = {"lambda_schedule": schedule, "lambda0": lambda0}
    if schedule == "constant":
        params["lambda_min"] = 0.0
        return params
    # λ_min as a fraction of λ₀, so that every sampled floor lies below its start
    params["lambda_min"] = lambda0 * trial.suggest_float("lambda_min_fraction", 0.0, 0.5)
    if schedule == "step":
        params["lambda_decrement"] = trial.suggest_float("lambda_decrement", 1e-3, 0.1, log=True)
        params["lambda_interval"] = max(1, round(AUTHORS_INTERVAL * steps / PAPER_STEPS))
    else:
        params["lambda_horizon"] = trial.suggest_int("lambda_horizon", max(1, steps // 20), max(1, steps), log=True)
    return params


def suggest_ratio(trial: Any, steps: int) -> dict[str, Any]:
    """B_e's share α of each batch, over Figure 6's range."""
    return {"ratio": trial.suggest_float("ratio", 0.0, 0.75)}


def is_lambda_key(key: str) -> bool:
    return key.startswith("lambda_") or key == "lambda0"


@dataclass(frozen=True)
class Space:
    """A declared set of A-SILfD parameters that ``harness tune`` can search."""

    parts: tuple[str, ...]
    """the elementary spaces it joins (``PARTS``)"""

    @property
    def name(self) -> str:
        return "+".join(self.parts)

    def suggest(self, trial: Any, steps: int) -> dict[str, Any]:
        return {k: v for part in self.parts for k, v in PARTS[part][0](trial, steps).items()}

    def owns(self, key: str) -> bool:
        """Whether parameter ``key`` is one this space tunes (so ``--set`` may not fix it)."""
        return any(PARTS[part][1](key) for part in self.parts)


PARTS: dict[str, tuple[Callable[[Any, int], dict[str, Any]], Callable[[str], bool]]] = {
    "lambda": (suggest_lambda, is_lambda_key),
    "ratio": (suggest_ratio, lambda key: key == "ratio"),
}
SPACES = {space.name: space for space in (Space(("lambda",)), Space(("ratio",)), Space(("lambda", "ratio")))}


def get_space(name: str) -> Space:
    if name not in SPACES:
        raise HarnessError(f"no tuning space {name!r}; choose one of {', '.join(SPACES)}")
    return SPACES[name]


# ---------------------------------------------------------------------- `tuned: SPACE`, `lambda: tuned`
def tuned_dir() -> Path:
    return Path(os.environ.get(TUNED_DIR_ENV, "tuned"))


def tuned_file(task: str, directory: Path | None = None, space: str = "lambda") -> Path:
    """The default tuned file of ``space`` on ``task`` (``task``: ``A+B`` for several)."""
    return (directory or tuned_dir()) / f"{space}_{task}.yaml"


def resolve_tuned(overrides: dict[str, Any], task: str, steps: int) -> dict[str, Any]:
    """Replace ``tuned: SPACE`` or ``tuned: FILE.yaml`` (and the λ space's ``lambda: tuned`` or
    ``lambda: FILE.yaml``) in ``overrides`` by the tuned parameters for ``task``, their step
    counts rescaled to ``steps``. Parameters given beside it win over the tuned ones."""
    resolved: dict[str, Any] = {}
    for key, space in ((TUNED_KEY, None), ("lambda", SPACES["lambda"])):
        if key in overrides:
            spec = overrides[key]
            resolved.update(_read_tuned(key, spec, _tuned_path(key, spec, task, space), task, steps, space))
    rest = {k: v for k, v in overrides.items() if k not in (TUNED_KEY, "lambda")}
    return {**resolved, **rest} if resolved else overrides


def _tuned_path(key: str, spec: Any, task: str, space: Space | None) -> Path:
    if isinstance(spec, str) and spec.endswith((".yaml", ".yml")):
        return Path(spec)
    if space is not None and spec == "tuned":
        return tuned_file(task, space=space.name)
    if space is None and isinstance(spec, str) and spec in SPACES:
        return tuned_file(task, space=spec)
    expected = "'tuned'" if space is not None else f"a tuning space ({', '.join(SPACES)})"
    raise ConfigError(f"{key}: {shown(spec)} is neither {expected} nor the YAML file of `harness tune`")


def _read_tuned(key: str, spec: Any, path: Path, task: str, steps: int, space: Space | None) -> dict[str, Any]:
    if not path.is_file():
        what = space.name if space is not None else spec if spec in SPACES else "SPACE"
        raise ConfigError(f"{key}: {spec}: {path} does not exist; run `harness tune {what} --task {task}` "
                          f"first (or set ${TUNED_DIR_ENV} to the directory of its file)")
    data = read_yaml(path)
    params, tuned_steps = data.get("params"), data.get("steps")
    if not isinstance(params, dict) or not isinstance(tuned_steps, int) or tuned_steps < 1:
        raise ConfigError(f"{key}: {path} is not a file of `harness tune` (it needs params and steps)")
    tasks = data.get("tasks", [data.get("task")])
    if task not in tasks:
        raise ConfigError(f"{key}: {path} was tuned for {'+'.join(map(str, tasks))}, not {task}")
    space = space or SPACES.get(data.get("space", "lambda"))
    if space is None:
        raise ConfigError(f"{key}: {path}: space {data.get('space')!r} is none of {', '.join(SPACES)}")
    unknown = [k for k in params if not space.owns(k)]
    if unknown:
        raise ConfigError(f"{key}: {path}: {unknown[0]!r} is not a parameter of the {space.name} space")
    resolved = dict(params)
    for time_key in TIME_KEYS:
        if time_key in resolved:
            steps_of = validate.integer(resolved[time_key], f"{key}: {path}: {time_key}", low=1)
            resolved[time_key] = max(1, round(steps_of * steps / tuned_steps))
    return resolved


def how_to_use(path: Path, task: str, space: str = "lambda") -> str:
    """The exact option and sweep key that read a tuned file. The short forms (``lambda=tuned``,
    ``tuned=SPACE``) find only the default file of one task; any other file is named by its path.
    ``task``: the tuned tasks, ``A+B`` for several (the file serves each of them)."""
    tasks = task.split("+")
    default = len(tasks) == 1 and Path(path).resolve() == tuned_file(task, space=space).resolve()
    key = "lambda" if space == "lambda" else TUNED_KEY
    spec = ("tuned" if space == "lambda" else space) if default else str(path)
    also = f" (or --task {' or '.join(tasks[1:])})" if len(tasks) > 1 else ""
    return (f"use it with `harness run --algo asilfd --task {tasks[0]} --set {key}={spec}`{also} "
            f"or a sweep's `params: {{asilfd: {{{key}: {spec}}}}}`")
