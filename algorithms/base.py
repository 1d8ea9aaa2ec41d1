"""The interface every method implements, and the data types that cross it.

The trainer (``harness/trial/trainer.py``) owns the environment loop, evaluation, checkpoints and
logging; an algorithm owns its networks, optimizers, buffers and random generators. Everything
here is plain numpy and torch: no gymnasium, no I/O.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import torch

from algorithms.networks import Actor


class Transition(NamedTuple):
    """One environment step as the trainer hands it to ``Algorithm.observe``."""

    obs: np.ndarray
    action: np.ndarray
    reward: float
    next_obs: np.ndarray
    terminated: bool  # the MDP ended: no bootstrap. Time-limit truncation is *not* terminal.
    truncated: bool = False  # the episode was cut by the time limit after this step


class Batch(NamedTuple):
    """A sampled mini-batch; every field has batch size B first."""

    obs: torch.Tensor  # (B, obs_dim)
    actions: torch.Tensor  # (B, act_dim)
    rewards: torch.Tensor  # (B,)
    next_obs: torch.Tensor  # (B, obs_dim)
    terminals: torch.Tensor  # (B,) 1.0 where the episode terminated, 0.0 otherwise


@dataclass(frozen=True)
class Demonstrations:
    """Demonstration trajectories as flat transition arrays.

    ``episode_index[i]`` says which trajectory transition ``i`` belongs to, and
    ``episode_returns[k]`` is trajectory ``k``'s recorded return (all its rewards, including a
    final transition that had to be dropped because its successor state was not recorded).
    """

    obs: np.ndarray  # (n, obs_dim) float32
    actions: np.ndarray  # (n, act_dim) float32
    rewards: np.ndarray  # (n,) float32
    next_obs: np.ndarray  # (n, obs_dim) float32
    terminals: np.ndarray  # (n,) bool
    episode_index: np.ndarray  # (n,) int64
    episode_returns: np.ndarray  # (k,) float64
    episode_lengths: np.ndarray  # (k,) int64, steps the episode ran in the environment
    source: str = ""

    def __len__(self) -> int:
        return len(self.obs)

    @property
    def num_episodes(self) -> int:
        return len(self.episode_returns)

    def buffer_arrays(self, mask: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The transitions (all, or where ``mask``) as replay-buffer fields, marked ``is_demo``."""
        mask = np.ones(len(self), bool) if mask is None else mask
        return {
            "obs": self.obs[mask],
            "actions": self.actions[mask],
            "rewards": self.rewards[mask],
            "next_obs": self.next_obs[mask],
            "terminals": self.terminals[mask].astype(np.float32),
            "is_demo": np.ones(int(mask.sum()), np.bool_),
        }

    def episode(self, k: int) -> Demonstrations:
        """Trajectory ``k`` alone."""
        return self.select([k])

    def select(self, episodes: list[int]) -> Demonstrations:
        """The given trajectories, renumbered 0..len(episodes)-1 in that order."""
        masks = [self.episode_index == k for k in episodes]
        parts = {
            name: np.concatenate([getattr(self, name)[m] for m in masks])
            for name in ("obs", "actions", "rewards", "next_obs", "terminals")
        }
        index = np.concatenate([np.full(int(m.sum()), j, np.int64) for j, m in enumerate(masks)])
        return Demonstrations(
            **parts,
            episode_index=index,
            episode_returns=self.episode_returns[episodes].copy(),
            episode_lengths=self.episode_lengths[episodes].copy(),
            source=self.source,
        )

    @staticmethod
    def concatenate(parts: list[Demonstrations], source: str = "") -> Demonstrations:
        offsets = np.cumsum([0] + [p.num_episodes for p in parts[:-1]])
        return Demonstrations(
            obs=np.concatenate([p.obs for p in parts]),
            actions=np.concatenate([p.actions for p in parts]),
            rewards=np.concatenate([p.rewards for p in parts]),
            next_obs=np.concatenate([p.next_obs for p in parts]),
            terminals=np.concatenate([p.terminals for p in parts]),
            episode_index=np.concatenate([p.episode_index + o for p, o in zip(parts, offsets)]),
            episode_returns=np.concatenate([p.episode_returns for p in parts]),
            episode_lengths=np.concatenate([p.episode_lengths for p in parts]),
            source=source or " + ".join(p.source for p in parts),
        )


Metrics = dict[str, "float | torch.Tensor"]
"""Named values of an update or a phase. A loss is a 0-dim tensor still on its device: reading it
(``.item()``) every update would stall a GPU until the update finished; ``RunningMeans`` sums it
there and reads it once per evaluation."""


class RunningMeans:
    """Means of metrics that arrive one value at a time (losses between two evaluations, the
    updates of a pre-training phase). A tensor is summed on its device in float64 — the same
    arithmetic as summing its ``.item()`` values — and read only by ``means`` and ``plain_sums``."""

    def __init__(self, sums: dict[str, float] | None = None, counts: dict[str, int] | None = None):
        self.sums: dict[str, float | torch.Tensor] = dict(sums or {})
        self.counts: dict[str, int] = dict(counts or {})

    def add(self, metrics: Metrics, strip_prefix: str = "") -> None:
        for key, value in metrics.items():
            name = key.removeprefix(strip_prefix)
            if isinstance(value, torch.Tensor):
                value = value.detach().double()
            self.sums[name] = self.sums.get(name, 0.0) + value
            self.counts[name] = self.counts.get(name, 0) + 1

    def plain_sums(self) -> dict[str, float]:
        """The sums as floats, for a checkpoint."""
        return {k: float(v) for k, v in self.sums.items()}

    def means(self) -> dict[str, float]:
        """Each metric's mean, by name."""
        return {k: float(self.sums[k]) / self.counts[k] for k in sorted(self.sums)}


class Algorithm(ABC):
    """A learning method, driven one environment step at a time by the trainer.

    Life cycle: ``pretrain(demos)`` once before the first environment step (``demos`` is
    ``None`` for methods that learn from scratch), then for each step ``act`` → ``observe`` →
    ``update``, and ``end_episode`` after the last step of every episode.
    """

    name: str = ""
    """the method's registry key, set on the class when the registry imports it
    (``harness.trial.registry.AlgoEntry.cls``); empty on a class used without it"""
    uses_demos: bool = False
    PROGRESS: dict[str, tuple[str, str]] = {}
    """``stats`` keys shown on the progress bar beside the return: key → (label, format spec)"""
    COMPILABLE: tuple[str, ...] = ()
    """methods ``compile_update`` wraps in ``torch.compile``: only those measured to pay for
    their compile time (BENCHMARKS.md, ``benchmarks/compile.py``)"""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # A subclass never inherits the name the registry gave its base (TD3BC is not td3_lfd).
        cls.name = cls.__dict__.get("name", "")

    def compile_update(self) -> None:
        """``harness run --compile``: the ``COMPILABLE`` methods through inductor. The random
        draws inside them still come from the method's generators, in the same order."""
        if not self.COMPILABLE:
            raise ValueError(f"{self.name or type(self).__name__} has no update part that torch.compile "
                             "was measured to speed up (--compile: the TD3 family)")
        for name in self.COMPILABLE:
            setattr(self, name, torch.compile(getattr(self, name), dynamic=False))

    @abstractmethod
    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        """The offline phase; returns summary metrics (empty for methods without one)."""

    @abstractmethod
    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """An action for one observation: with exploration noise (or uniformly random during
        the start steps) when ``explore``, the deterministic policy otherwise."""

    def evaluation_actions(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions for K observations (K, obs_dim), each row exactly what the same
        observation alone gives, so that evaluation episodes can run together and return what
        each returns alone. This fallback acts one row at a time; a method with one actor network
        answers in one batched call (``MLP.rowwise``)."""
        return np.stack([self.act(row, explore=False) for row in obs])

    @abstractmethod
    def observe(self, transition: Transition) -> None:
        """Store one environment step."""

    @abstractmethod
    def end_episode(self) -> None:
        """Called after the last transition of an episode has been observed."""

    @abstractmethod
    def update(self) -> Metrics:
        """The gradient steps that follow one environment step; returns loss metrics."""

    @abstractmethod
    def stats(self) -> dict[str, float]:
        """Current state worth logging at an evaluation (λ, buffer sizes, ...)."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-for-bit: networks, optimizers, buffers, RNGs,
        counters. Must hold only tensors, numbers, strings and containers of those, so that
        ``torch.load(weights_only=True)`` can read it back."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    @abstractmethod
    def actor_state_dict(self) -> dict[str, torch.Tensor]:
        """The policy network's weights alone (the artifact a user deploys): the state of
        ``deployed_actor``'s module, raw observation → deterministic action."""

    @classmethod
    def deployed_actor(cls, obs_dim: int, act_dim: int, act_limit: float, cfg: Any) -> torch.nn.Module:
        """An empty module of the kind ``actor_state_dict`` fills (``actor.pt``); a deterministic
        ``Actor`` unless the method deploys another kind."""
        return Actor(obs_dim, act_dim, cfg.hidden, act_limit)
