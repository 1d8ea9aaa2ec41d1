"""The harness's own demonstration format (canonical ``.npz``), read and written without pickle.

An ``.npz`` archive of plain arrays (``docs/demos.md`` is the reference):

    format           ()            str    "asilfd-harness-demos/1"
    task             ()            str    Gymnasium id the transitions come from, e.g. "Hopper-v5"
    metadata         ()            str    a JSON object (quality, origin, algorithm, ...)
    obs              (n, obs_dim)  float  observation before each step (the task's own columns)
    actions          (n, act_dim)  float
    rewards          (n,)          float
    next_obs         (n, obs_dim)  float  observation after each step
    terminals        (n,)          bool   the episode terminated after this step (no bootstrap)
    truncations      (n,)          bool   the episode was cut (time limit) after this step
    episode_returns  (k,)          float  optional: each episode's full return
    episode_lengths  (k,)          int    optional: steps each episode ran in the environment

Episodes are stored one after another; an episode ends at the first transition whose
``terminals`` or ``truncations`` flag is set, and the last transition must end one. Within an
episode ``next_obs[i] == obs[i + 1]``. The two optional arrays matter only for episodes whose
last transitions were not recorded (their defaults are the sums and counts of what is stored).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.base import Demonstrations
from harness.core.files import atomic_write_bytes
from harness.core.tasks import TaskSpec
from harness.demos.errors import DemoError

FORMAT_KEY = "format"
FORMAT = "asilfd-harness-demos/1"
FLOAT_KEYS = ("obs", "actions", "rewards", "next_obs")
FLAG_KEYS = ("terminals", "truncations")
STRING_KEYS = (FORMAT_KEY, "task", "metadata")
OPTIONAL_KEYS = ("episode_returns", "episode_lengths")


def is_canonical(arrays: dict[str, np.ndarray]) -> bool:
    return FORMAT_KEY in arrays


def _string(arrays: dict[str, np.ndarray], key: str, path: Path) -> str:
    value = arrays[key]
    if value.shape != () or value.dtype.kind != "U":
        raise DemoError(f"demo file {path}: {key!r} must be a single string, not {value.dtype} {value.shape}")
    return str(value)


def read_header(path: Path, arrays: dict[str, np.ndarray]) -> tuple[str, dict[str, Any]]:
    """The task id and the metadata of a canonical archive."""
    missing = [k for k in STRING_KEYS if k not in arrays]
    if missing:
        raise DemoError(f"demo file {path}: missing arrays {missing}")
    version = _string(arrays, FORMAT_KEY, path)
    if version != FORMAT:
        raise DemoError(f"demo file {path}: format {version!r} is not {FORMAT!r} (a newer harness?)")
    try:
        metadata = json.loads(_string(arrays, "metadata", path))
    except json.JSONDecodeError as e:
        raise DemoError(f"demo file {path}: metadata is not valid JSON ({e})") from e
    except RecursionError as e:
        raise DemoError(f"demo file {path}: metadata is nested too deeply to read") from e
    if not isinstance(metadata, dict):
        raise DemoError(f"demo file {path}: metadata must be a JSON object")
    return _string(arrays, "task", path), metadata


def load_canonical(path: Path, arrays: dict[str, np.ndarray], task: TaskSpec) -> Demonstrations:
    """Validate a canonical archive's arrays (already read without pickle) for ``task``."""

    def fail(problem: str) -> DemoError:
        return DemoError(f"demo file {path}: {problem}")

    file_task, _ = read_header(path, arrays)
    if file_task != task.env_id:
        raise fail(f"holds {file_task} transitions, not {task.env_id}")
    missing = [k for k in (*FLOAT_KEYS, *FLAG_KEYS) if k not in arrays]
    if missing:
        raise fail(f"missing arrays {missing} (has {sorted(arrays)})")
    unknown = sorted(set(arrays) - {*FLOAT_KEYS, *FLAG_KEYS, *STRING_KEYS, *OPTIONAL_KEYS})
    if unknown:
        raise fail(f"unknown arrays {unknown}")
    for key in FLOAT_KEYS:
        if not np.issubdtype(arrays[key].dtype, np.floating):
            raise fail(f"array {key!r} has dtype {arrays[key].dtype}, expected floats")
        if not np.isfinite(arrays[key]).all():
            raise fail(f"array {key!r} contains NaN or inf")
    for key in FLAG_KEYS:
        if arrays[key].dtype != np.bool_:
            raise fail(f"array {key!r} has dtype {arrays[key].dtype}, expected bool")

    obs, next_obs, actions = arrays["obs"], arrays["next_obs"], arrays["actions"]
    if obs.ndim != 2:
        raise fail(f"obs has shape {obs.shape}, but {task.env_id} needs (n, {task.obs_dim})")
    n = len(obs)
    if n == 0:
        raise fail("holds no transitions")
    expected = {"obs": (n, task.obs_dim), "next_obs": (n, task.obs_dim), "actions": (n, task.act_dim),
                "rewards": (n,), "terminals": (n,), "truncations": (n,)}
    for key, shape in expected.items():
        if arrays[key].shape != shape:
            raise fail(f"{key} has shape {arrays[key].shape}, but {task.env_id} needs {shape}")

    # Episodes from the end flags.
    terminals, ends_flag = arrays["terminals"], arrays["terminals"] | arrays["truncations"]
    if not ends_flag[-1]:
        raise fail("the last transition ends no episode (neither terminals nor truncations is set)")
    ends = np.flatnonzero(ends_flag)
    starts = np.r_[0, ends[:-1] + 1]
    counts = ends - starts + 1
    episode_index = np.repeat(np.arange(len(ends)), counts)
    inside = ~ends_flag[:-1]  # transition i and i+1 belong to the same episode
    mismatch = np.flatnonzero(inside & ~np.isclose(next_obs[:-1], obs[1:], rtol=1e-5, atol=1e-6).all(axis=1))
    if len(mismatch):
        i = int(mismatch[0])
        raise fail(f"next_obs[{i}] is not obs[{i + 1}] inside episode {int(episode_index[i])}")

    returns = np.bincount(episode_index, weights=arrays["rewards"].astype(np.float64))
    lengths = counts.astype(np.int64)
    if "episode_lengths" in arrays:
        recorded = arrays["episode_lengths"]
        if recorded.dtype.kind not in "iu" or recorded.shape != lengths.shape:
            raise fail(f"episode_lengths must be {len(lengths)} integers, not {recorded.dtype} {recorded.shape}")
        if (recorded < lengths).any():
            raise fail("episode_lengths are shorter than the episodes stored")
        lengths = recorded.astype(np.int64)
    if lengths.max() > task.max_episode_steps:
        raise fail(f"an episode runs {lengths.max()} steps, more than {task.max_episode_steps}")
    if "episode_returns" in arrays:
        recorded = arrays["episode_returns"]
        if not np.issubdtype(recorded.dtype, np.floating) or recorded.shape != returns.shape:
            raise fail(f"episode_returns must be {len(returns)} floats, not {recorded.dtype} {recorded.shape}")
        if not np.isfinite(recorded).all():
            raise fail("array 'episode_returns' contains NaN or inf")
        complete = lengths == counts
        if not np.allclose(recorded[complete], returns[complete], rtol=1e-4, atol=1e-2):
            raise fail(f"rewards sum to {returns.round(1)} per episode, episode_returns says {recorded.round(1)}")
        returns = recorded.astype(np.float64)

    return Demonstrations(
        obs=np.ascontiguousarray(obs, np.float32),
        actions=np.ascontiguousarray(actions, np.float32),
        rewards=arrays["rewards"].astype(np.float32),
        next_obs=np.ascontiguousarray(next_obs, np.float32),
        terminals=terminals.copy(),
        episode_index=episode_index.astype(np.int64),
        episode_returns=returns,
        episode_lengths=lengths,
        source=str(path),
    )


def _plain(value: Any) -> Any:
    """JSON for numpy scalars in metadata."""
    return value.item() if isinstance(value, np.generic) else str(value)


def canonical_arrays(demos: Demonstrations, task: TaskSpec, metadata: dict[str, Any]) -> dict[str, np.ndarray]:
    """A ``Demonstrations`` as the canonical archive's arrays."""
    index = demos.episode_index
    if len(demos) == 0 or index[0] != 0 or not np.isin(np.diff(index), (0, 1)).all():
        raise DemoError(f"demonstrations {demos.source}: episodes must be stored one after another")
    ends = np.r_[index[1:] != index[:-1], True]
    if (demos.terminals & ~ends).any():
        raise DemoError(f"demonstrations {demos.source}: a terminal flag inside an episode")
    return {
        FORMAT_KEY: np.array(FORMAT),
        "task": np.array(task.env_id),
        "metadata": np.array(json.dumps(metadata, sort_keys=True, default=_plain)),
        "obs": np.asarray(demos.obs, np.float32),
        "actions": np.asarray(demos.actions, np.float32),
        "rewards": np.asarray(demos.rewards, np.float32),
        "next_obs": np.asarray(demos.next_obs, np.float32),
        "terminals": np.asarray(demos.terminals, bool),
        "truncations": ends & ~np.asarray(demos.terminals, bool),
        "episode_returns": np.asarray(demos.episode_returns, np.float64),
        "episode_lengths": np.asarray(demos.episode_lengths, np.int64),
    }


def save_canonical(path: Path | str, demos: Demonstrations, task: TaskSpec,
                   metadata: dict[str, Any] | None = None) -> Path:
    """Write ``demos`` as a canonical archive (atomically) and return its path."""
    path = Path(path)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **canonical_arrays(demos, task, metadata or {}))
    atomic_write_bytes(path, buffer.getvalue())
    return path
