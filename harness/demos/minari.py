"""Minari interop: demo sets to local Minari datasets and back (optional extra ``minari``).

``export_minari`` writes a set as a local dataset (``$MINARI_DATASETS_PATH``, default
``~/.minari/datasets``) in Minari's ``arrow`` format; ``load_minari_demos`` is what
``--demos minari:<dataset_id>`` calls, for a dataset already installed locally (never a
download). Minari itself is imported only here, and only when one of these runs.

A Minari episode stores L+1 observations for L steps; ours store ``obs`` and ``next_obs`` per
transition, so an episode exports as ``obs`` followed by the last ``next_obs``. A paper
episode cut at 1000 steps whose last successor was not recorded (see ``paper_format.py``)
exports with 999 steps, truncated. Episodes that end with neither flag set are read back as
truncated.

Datasets are untrusted input like any demo file: a dataset whose metadata lacks its
observation or action space is refused, because Minari would then build the environment named
in the metadata (which can import arbitrary code) to find them.
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.base import Demonstrations
from harness.core.errors import reason
from harness.core.tasks import TaskSpec
from harness.demos.errors import DemoError
from harness.trial.envs import make_env

INSTALL_HINT = "pip install 'asilfd-harness[minari]' (or: pip install 'minari[arrow]')"
MAX_TRANSITIONS = 20_000_000


def require_minari() -> Any:
    try:
        import minari
    except ImportError as e:
        raise DemoError(f"Minari datasets need the optional minari package: {INSTALL_HINT}") from e
    return minari


def dataset_dir(dataset_id: str) -> Path:
    """The local folder of a dataset id (checked against Minari's id syntax)."""
    require_minari()
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage.datasets_root_dir import get_dataset_path

    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError) as e:
        raise DemoError(f"Minari dataset id {dataset_id!r} is malformed: it must look like "
                        "[namespace/]name-v<version>, e.g. asilfd/hopper-expert-v0") from e
    return Path(get_dataset_path(dataset_id))


def export_minari(demos: Demonstrations, task: TaskSpec, dataset_id: str, *, description: str = "",
                  algorithm_name: str | None = None, author: str | None = None, replace: bool = False) -> Path:
    """Write ``demos`` (trajectories of ``task``) as the local Minari dataset ``dataset_id``."""
    minari = require_minari()
    from minari.data_collector.episode_buffer import EpisodeBuffer

    path = dataset_dir(dataset_id)
    if path.exists():
        if not replace:
            raise DemoError(f"Minari dataset {dataset_id} already exists at {path}; pass --replace to overwrite it")
        shutil.rmtree(path)
    buffers = []
    for k in range(demos.num_episodes):
        ep = demos.episode(k)
        if not np.allclose(ep.next_obs[:-1], ep.obs[1:], rtol=1e-5, atol=1e-6):
            raise DemoError(f"demonstrations {demos.source}: episode {k} has gaps (next_obs is not the next obs), "
                            "which Minari's layout cannot hold")
        truncations = np.zeros(len(ep), bool)
        truncations[-1] = not ep.terminals[-1]
        buffers.append(EpisodeBuffer(
            id=k,
            observations=np.concatenate([ep.obs, ep.next_obs[-1:]]).astype(np.float64),
            actions=ep.actions.astype(np.float32),
            rewards=ep.rewards.astype(np.float64),
            terminations=ep.terminals.astype(bool),
            truncations=truncations,
            infos={},
        ))
    env = make_env(task)
    try:
        with warnings.catch_warnings():  # Minari's advice on optional metadata (permalink, e-mail, ...)
            warnings.simplefilter("ignore", UserWarning)
            minari.create_dataset_from_buffers(
                dataset_id, buffers, env=env, algorithm_name=algorithm_name or "asilfd-harness demos",
                author=author, data_format="arrow",
                description=description or f"{task.env_id} demonstrations exported by asilfd-harness "
                                           f"from {demos.source}",
            )
    except Exception as e:  # leave no half-written dataset behind
        shutil.rmtree(path, ignore_errors=True)
        raise DemoError(f"cannot write Minari dataset {dataset_id} at {path}: {e}") from e
    finally:
        env.close()
    return path


def load_minari_demos(dataset_id: str, task: TaskSpec) -> Demonstrations:
    """A locally installed Minari dataset as demonstrations for ``task``."""
    minari = require_minari()
    path = dataset_dir(dataset_id)
    where = f"Minari dataset {dataset_id} ({path})"
    metadata_file = path / "data" / "metadata.json"
    if not metadata_file.is_file():
        raise DemoError(f"{where} is not installed locally (download it with `minari download "
                        f"{dataset_id}` or create it with `harness demos export-minari`)")
    try:
        metadata = json.loads(metadata_file.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise DemoError(f"{where}: metadata.json cannot be read ({e})") from e
    if not isinstance(metadata, dict) or not {"observation_space", "action_space"} <= set(metadata):
        raise DemoError(f"{where}: metadata.json does not name its observation and action spaces; refused")
    for space in ("observation_space", "action_space"):
        if not isinstance(metadata[space], str):  # null: Minari would build the environment to find it
            raise DemoError(f"{where}: metadata.json's {space} is {json.dumps(metadata[space])[:40]}, not a "
                            "serialised space; refused, since Minari would build the environment the dataset "
                            "names (which can run its code) to find the space")
    try:
        dataset = minari.load_dataset(dataset_id)
        obs_space, act_space = dataset.observation_space, dataset.action_space
    except Exception as e:
        raise DemoError(f"{where} cannot be read: {reason(e)}") from e
    if getattr(obs_space, "shape", None) != (task.obs_dim,) or getattr(act_space, "shape", None) != (task.act_dim,):
        raise DemoError(f"{where}: observation space {obs_space} and action space {act_space} are not "
                        f"{task.env_id}'s ({task.obs_dim},) and ({task.act_dim},)")
    env_spec = dataset.env_spec
    if env_spec is not None and env_spec.id.split("-v")[0] != task.family:
        raise DemoError(f"{where} was recorded on {env_spec.id}, not on {task.env_id}")
    if dataset.total_steps > MAX_TRANSITIONS:
        raise DemoError(f"{where} has {dataset.total_steps} steps, more than {MAX_TRANSITIONS}")

    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "actions", "rewards", "next_obs", "terminals")}
    index, returns, lengths = [], [], []
    try:
        episodes = list(dataset.iterate_episodes())
    except Exception as e:
        raise DemoError(f"{where}: episodes cannot be read: {reason(e)}") from e
    for k, ep in enumerate(episodes):
        for name in ("observations", "actions", "rewards"):
            kind = np.asarray(getattr(ep, name)).dtype
            if kind.kind not in "iuf":  # complex too: a cast to float64 would drop the imaginary part
                raise DemoError(f"{where}: episode {ep.id} {name} have dtype {kind}, expected real numbers")
        observations = np.asarray(ep.observations, np.float64)
        actions = np.asarray(ep.actions, np.float64)
        rewards = np.asarray(ep.rewards, np.float64).reshape(-1)
        terminations = np.asarray(ep.terminations, bool).reshape(-1)
        n = len(rewards)
        if n == 0 or observations.shape != (n + 1, task.obs_dim) or actions.shape != (n, task.act_dim) \
                or terminations.shape != (n,):
            raise DemoError(f"{where}: episode {ep.id} has observations {observations.shape}, actions "
                            f"{actions.shape}, rewards {rewards.shape}: not an episode of {task.env_id}")
        if n > task.max_episode_steps:
            raise DemoError(f"{where}: episode {ep.id} runs {n} steps, more than {task.max_episode_steps}")
        for name, value in (("observations", observations), ("actions", actions), ("rewards", rewards)):
            if not np.isfinite(value).all():
                raise DemoError(f"{where}: episode {ep.id} {name} contain NaN or inf")
        terminals = np.zeros(n, bool)
        terminals[-1] = bool(terminations[-1])
        parts["obs"].append(observations[:-1])
        parts["next_obs"].append(observations[1:])
        parts["actions"].append(actions)
        parts["rewards"].append(rewards)
        parts["terminals"].append(terminals)
        index.append(np.full(n, k, np.int64))
        returns.append(rewards.sum())
        lengths.append(n)
    if not episodes:
        raise DemoError(f"{where} holds no episodes")
    return Demonstrations(
        obs=np.concatenate(parts["obs"]).astype(np.float32),
        actions=np.concatenate(parts["actions"]).astype(np.float32),
        rewards=np.concatenate(parts["rewards"]).astype(np.float32),
        next_obs=np.concatenate(parts["next_obs"]).astype(np.float32),
        terminals=np.concatenate(parts["terminals"]),
        episode_index=np.concatenate(index),
        episode_returns=np.asarray(returns, np.float64),
        episode_lengths=np.asarray(lengths, np.int64),
        source=f"minari:{dataset_id}",
    )
