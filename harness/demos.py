"""Loading the paper's demonstration files, safely.

The files (from illidanlab/opolo-code and illidanlab/SAIL, see DESIGN.md) are ``.npz`` archives
with ``obs``, ``actions``, ``rewards``, ``episode_returns``, sometimes ``next_obs``, and an
``episode_starts`` object array that only pickle can read. Demonstration files are untrusted:
nothing here ever unpickles; ``episode_starts`` is never touched, because episode boundaries
can be read from the observations' last column, a time feature 1 − t/1000 that is 1.0 at every
episode's first step.

What the loader derives:

- observations: the time feature dropped, and only the task's columns kept (Ant: the first 27
  of 111; the other 84 are v2 contact forces, all zero in these files);
- ``next_obs``: the next row of the same episode. For an episode's last step the recorded
  ``next_obs`` is usually the *reset* observation of the following episode (its time feature
  is 1.0), which is wrong. A terminal last step keeps any successor (it is never bootstrapped);
  a truncated one (1000 steps) whose true successor was not recorded is dropped, one transition
  in a thousand. Its reward still counts in the episode's return;
- terminal flags: an episode shorter than the time limit ended by termination;
- returns: the sum of each episode's rewards, checked against ``episode_returns``.

Demo sets: ``expert`` (4 OPOLO trajectories), ``imperfect`` (4 SAIL trajectories) and ``mixed``
(the first 2 expert + the first 2 imperfect, as the authors' ``mix`` files are built). A set is
one file per task in ``<demos dir>/<folder>/`` (``opolo_expert``, ``sail_imperfect``, or the
set's own name), named as upstream; files of the harness's own format (``demo_format.py``) are
recognised by their content. ``minari:<dataset_id>`` reads a local Minari dataset.
"""

from __future__ import annotations

import os
import re
import zipfile
from pathlib import Path

import numpy as np
import platformdirs

from algorithms.base import Demonstrations
from harness.envs import HarnessError, TaskSpec, did_you_mean

DEMO_SETS = ("expert", "mixed", "imperfect")
QUALITY_DIRS = {"expert": "opolo_expert", "imperfect": "sail_imperfect"}
DEMOS_DIR_ENV = "HARNESS_DEMOS_DIR"
REQUIRED_KEYS = ("obs", "actions", "rewards", "episode_returns")
TIME_STEP = 1.0 / 1000  # the time feature's decrement per step
MAX_FILE_BYTES = 2 * 1024**3
MINARI_PREFIX = "minari:"
SET_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}")
RESERVED_NAMES = ("mixed", "none", *QUALITY_DIRS.values())


class DemoError(HarnessError):
    """A demonstration file or set that cannot be used; the message names it."""


class MissingDemos(DemoError):
    """A demo set whose file is not in the demos directory (it may be fetched)."""

    def __init__(self, message: str, quality: str, task: TaskSpec, demos_dir: Path):
        super().__init__(message)
        self.quality, self.task, self.demos_dir = quality, task, demos_dir


def default_demos_dir() -> Path:
    """``$HARNESS_DEMOS_DIR``, else the user cache directory."""
    env = os.environ.get(DEMOS_DIR_ENV)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_cache_dir("asilfd-harness")) / "demos"


def set_dir(demos_dir: Path, name: str) -> Path:
    """The folder of a demo set: the paper's folder names for ``expert`` and ``imperfect``, the
    set's own name for any other (``harness demos import --name``, ``authors_mix``)."""
    return Path(demos_dir) / QUALITY_DIRS.get(name, name)


def demo_file_name(task: TaskSpec, score: float, episodes: int) -> str:
    """The upstream naming convention, which every stored set keeps."""
    return f"expert_data_no_img_{task.family}_scores_{round(score)}_episodes_{episodes}.npz"


def find_demo_file(demos_dir: Path, task: TaskSpec, quality: str) -> Path:
    folder = set_dir(demos_dir, quality)
    pattern = f"expert_data_no_img_{task.family}_scores_*_episodes_*.npz"
    matches = sorted(folder.glob(pattern))
    if not matches:
        raise MissingDemos(
            f"no {quality} demonstrations for {task.env_id} in {folder} (expected {pattern})",
            quality, task, demos_dir,
        )
    if len(matches) > 1:
        raise DemoError(
            f"{len(matches)} {quality} demo files for {task.env_id} in {folder} "
            f"({', '.join(m.name for m in matches)}); keep one"
        )
    return matches[0]


def is_set_name(name: str) -> bool:
    """Whether ``name`` can name a stored demo set (a plain word, not a path)."""
    return bool(SET_NAME.fullmatch(name)) and name not in RESERVED_NAMES and not name.endswith(".npz")


def load_demos(spec: str, task: TaskSpec, demos_dir: Path | None = None) -> Demonstrations:
    """A demo set by name (``expert``, ``mixed``, ``imperfect``, or a set stored under another
    name), ``minari:<dataset_id>`` (a locally installed Minari dataset) or an ``.npz`` path."""
    demos_dir = Path(demos_dir) if demos_dir is not None else default_demos_dir()
    if spec in QUALITY_DIRS:
        return load_demo_file(find_demo_file(demos_dir, task, spec), task)
    if spec == "mixed":
        expert = load_demos("expert", task, demos_dir)
        imperfect = load_demos("imperfect", task, demos_dir)
        return Demonstrations.concatenate(
            [expert.select([0, 1]), imperfect.select([0, 1])], source=f"mixed:{task.env_id}"
        )
    if spec.startswith(MINARI_PREFIX):
        from harness.demo_minari import load_minari_demos

        return load_minari_demos(spec[len(MINARI_PREFIX):], task)
    path = Path(spec)
    if path.suffix != ".npz" and is_set_name(spec) and set_dir(demos_dir, spec).is_dir():
        return load_demo_file(find_demo_file(demos_dir, task, spec), task)
    if path.suffix == ".npz" or path.exists():
        return load_demo_file(path, task)
    stored = sorted(d.name for d in demos_dir.iterdir() if is_set_name(d.name)) if demos_dir.is_dir() else []
    raise DemoError(
        f"demos {spec!r} is neither a demo set ({', '.join(DEMO_SETS)}, or a set stored in "
        f"{demos_dir}: see `harness demos list`), minari:<dataset_id>, nor an existing file."
        f"{did_you_mean(spec, [*DEMO_SETS, 'none', *stored])}"
    )


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    """The archive's plain arrays, refusing anything that would need pickle."""
    if not path.is_file():
        raise DemoError(f"demo file {path} does not exist")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise DemoError(f"demo file {path} is larger than {MAX_FILE_BYTES} bytes")
    if not zipfile.is_zipfile(path):
        with open(path, "rb") as f:
            starts_like_zip = f.read(4) == b"PK\x03\x04"
        if starts_like_zip:  # the zip directory sits at the end: a cut-off download loses it
            raise DemoError(f"demo file {path} is truncated or corrupt (its zip directory is missing)")
        raise DemoError(f"demo file {path} is not an .npz archive (not a zip file)")
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as archive:
            for key in archive.files:
                if key == "episode_starts":
                    continue  # an object array in the paper's files: pickle only, never read
                try:
                    arrays[key] = archive[key]
                except ValueError as e:
                    raise DemoError(
                        f"demo file {path}: array {key!r} can only be loaded with pickle, "
                        "which is refused for untrusted files"
                    ) from e
    except DemoError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise DemoError(f"demo file {path} is truncated or corrupt: {e}") from e
    return arrays


def load_demo_file(path: Path | str, task: TaskSpec) -> Demonstrations:
    path = Path(path)
    arrays = _read_arrays(path)
    from harness.demo_format import is_canonical, load_canonical

    if is_canonical(arrays):  # the harness's own format (docs/demos.md)
        return load_canonical(path, arrays, task)

    def fail(problem: str) -> DemoError:
        return DemoError(f"demo file {path}: {problem}")

    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise fail(f"missing arrays {missing} (has {sorted(arrays)})")
    for key, value in arrays.items():
        if not np.issubdtype(value.dtype, np.number):
            raise fail(f"array {key!r} has dtype {value.dtype}, expected numbers")
        if np.issubdtype(value.dtype, np.floating) and not np.isfinite(value).all():
            raise fail(f"array {key!r} contains NaN or inf")

    obs, actions = arrays["obs"], arrays["actions"]
    rewards = arrays["rewards"].reshape(-1) if arrays["rewards"].ndim == 2 else arrays["rewards"]
    expected_cols = task.demo_obs_dim + 1
    if obs.ndim != 2 or obs.shape[1] != expected_cols:
        raise fail(
            f"obs has shape {obs.shape}, but {task.env_id} needs (n, {expected_cols}): "
            f"{task.demo_obs_dim} observation columns and the time feature"
        )
    n = len(obs)
    if actions.shape != (n, task.act_dim):
        raise fail(f"actions has shape {actions.shape}, but {task.env_id} needs ({n}, {task.act_dim})")
    if rewards.shape != (n,):
        raise fail(f"rewards has shape {arrays['rewards'].shape}, expected ({n},) or ({n}, 1)")
    if n == 0:
        raise fail("holds no transitions")
    extra = obs[:, task.obs_dim : task.demo_obs_dim]
    if extra.size and np.abs(extra).max() > 0:
        raise fail(
            f"observation columns {task.obs_dim}..{task.demo_obs_dim - 1} are not zero; "
            f"{task.env_id} has only {task.obs_dim} observation columns"
        )

    # Episode boundaries from the time feature.
    time = obs[:, -1].astype(np.float64)
    starts = np.flatnonzero(np.isclose(time, 1.0, atol=1e-6))
    if len(starts) == 0 or starts[0] != 0:
        raise fail("the last observation column is not a time feature starting at 1.0")
    lengths = np.diff(np.r_[starts, n])
    expected_time = 1.0 - TIME_STEP * (np.arange(n) - np.repeat(starts, lengths))
    if not np.allclose(time, expected_time, atol=1e-4):
        raise fail("the time feature does not fall by 1/1000 per step within an episode")
    if lengths.max() > task.max_episode_steps:
        raise fail(f"an episode runs {lengths.max()} steps, more than {task.max_episode_steps}")
    recorded_returns = arrays["episode_returns"].astype(np.float64).reshape(-1)
    if len(recorded_returns) != len(starts):
        raise fail(
            f"episode_returns has {len(recorded_returns)} entries but the time feature shows "
            f"{len(starts)} episodes"
        )
    episode_index = np.repeat(np.arange(len(starts)), lengths)
    returns = np.bincount(episode_index, weights=rewards.astype(np.float64))
    if not np.allclose(returns, recorded_returns, rtol=1e-4, atol=1e-2):
        raise fail(f"rewards sum to {returns.round(1)} per episode, episode_returns says "
                   f"{recorded_returns.round(1)}")

    # Successor states, terminal flags and which transitions can be kept.
    ends = starts + lengths - 1
    terminal_episode = lengths < task.max_episode_steps
    next_obs = np.empty_like(obs)
    next_obs[:-1] = obs[1:]
    keep = np.ones(n, bool)
    recorded_next = arrays.get("next_obs")
    if recorded_next is not None and recorded_next.shape != obs.shape:
        raise fail(f"next_obs has shape {recorded_next.shape}, expected {obs.shape}")
    for k, end in enumerate(ends):
        true_successor = (
            recorded_next is not None
            and abs(recorded_next[end, -1] - (time[end] - TIME_STEP)) < 1e-4
        )
        if true_successor:
            next_obs[end] = recorded_next[end]
        elif terminal_episode[k]:
            next_obs[end] = obs[end]  # never bootstrapped: any finite value will do
        else:
            keep[end] = False
    terminals = np.zeros(n, bool)
    terminals[ends[terminal_episode]] = True

    cols = slice(0, task.obs_dim)
    return Demonstrations(
        obs=np.ascontiguousarray(obs[keep, cols], np.float32),
        actions=np.ascontiguousarray(actions[keep], np.float32),
        rewards=rewards[keep].astype(np.float32),
        next_obs=np.ascontiguousarray(next_obs[keep, cols], np.float32),
        terminals=terminals[keep],
        episode_index=episode_index[keep],
        episode_returns=recorded_returns,
        episode_lengths=lengths.astype(np.int64),
        source=str(path),
    )
