"""Replay storage: the sample buffer B_m, the per-episode trajectory buffer B_ς and A-SILfD's
experience buffer B_e.

``ReplayBuffer`` is preallocated numpy storage with uniform sampling, first-in first-out once
full (Stable-Baselines3's layout); on a GPU its ``DeviceMirror`` keeps a copy of the rows there,
so that a batch is drawn and gathered on the device. ``ExperienceBuffer`` decides which whole trajectories enter
B_e, under one of two admission policies (an ``Admission`` each):

- ``authors`` (the authors' implementation, our default): a trajectory is admitted when its
  return beats the lowest of the best ``capacity`` returns seen so far, **or** beats a fixed
  per-task threshold (r_max·T/scale). Admitted transitions are never removed.
- ``best_k`` (the paper's text, Algorithm 1): B_e holds at most ``capacity`` trajectories; one
  is admitted when its return beats r_min, the lowest return in B_e, and the lowest is then
  evicted if B_e holds more than ``capacity``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from algorithms.base import Batch, Demonstrations, Transition

ADMISSION_POLICIES = ("authors", "best_k")  # AuthorsAdmission, BestKAdmission
BATCH_FIELDS = Batch._fields


def transition_bytes(obs_dim: int, act_dim: int) -> int:
    """Bytes one stored transition takes in a ``ReplayBuffer`` (float32 fields, a bool flag)."""
    return 4 * (2 * obs_dim + act_dim + 2) + 1


class ReplayBuffer:
    """Preallocated transition storage with uniform sampling.

    ``is_demo`` marks transitions that came from demonstrations, so a buffer can report the
    share of demonstration data it holds.
    """

    FIELDS = ("obs", "actions", "rewards", "next_obs", "terminals", "is_demo")

    def __init__(self, obs_dim: int, act_dim: int, capacity: int):
        if capacity <= 0:
            raise ValueError(f"buffer capacity must be positive, got {capacity}")
        self.capacity = capacity
        self.obs = np.empty((capacity, obs_dim), np.float32)
        self.actions = np.empty((capacity, act_dim), np.float32)
        self.rewards = np.empty(capacity, np.float32)
        self.next_obs = np.empty((capacity, obs_dim), np.float32)
        self.terminals = np.empty(capacity, np.float32)
        self.is_demo = np.empty(capacity, np.bool_)
        self.size = 0
        self.ptr = 0  # next slot to write
        self.writes = 0  # rows written so far, counting rewrites: what a DeviceMirror has not yet copied
        self._mirror: DeviceMirror | None = None

    def __len__(self) -> int:
        return self.size

    def add(self, t: Transition) -> None:
        """Store one online (not demonstration) transition."""
        i = self.ptr
        self.obs[i] = t.obs
        self.actions[i] = t.action
        self.rewards[i] = t.reward
        self.next_obs[i] = t.next_obs
        self.terminals[i] = float(t.terminated)
        self.is_demo[i] = False
        self.ptr = (self.ptr + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.writes += 1

    def extend(self, data: dict[str, np.ndarray]) -> None:
        """Append many transitions at once; ``data`` holds one array per field."""
        n = len(data["obs"])
        if n > self.capacity:
            raise ValueError(f"{n} transitions do not fit a buffer of capacity {self.capacity}")
        slots = (self.ptr + np.arange(n)) % self.capacity
        for name in self.FIELDS:
            getattr(self, name)[slots] = data[name]
        self.ptr = (self.ptr + n) % self.capacity
        self.size = min(self.size + n, self.capacity)
        self.writes += n

    def sample_indices(self, rng: np.random.Generator, count: int) -> np.ndarray:
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty buffer")
        return rng.integers(0, self.size, size=count)

    def gather(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        """The rows ``idx`` of the fields a training batch needs."""
        return {name: getattr(self, name)[idx] for name in BATCH_FIELDS}

    def on(self, device: torch.device) -> DeviceMirror:
        """This buffer's copy on ``device``, made on first use and brought up to date by its ``gather``."""
        if self._mirror is None or self._mirror.device != device:
            self._mirror = DeviceMirror(self, device)
        return self._mirror

    @property
    def demo_count(self) -> int:
        return int(self.is_demo[: self.size].sum())

    def state_dict(self) -> dict[str, Any]:
        # Only the filled rows travel; stored as tensors so torch.load(weights_only=True) works.
        state: dict[str, Any] = {"size": self.size, "ptr": self.ptr}
        for name in self.FIELDS:
            state[name] = torch.from_numpy(getattr(self, name)[: self.size].copy())
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.size, self.ptr = int(state["size"]), int(state["ptr"])
        for name in self.FIELDS:
            getattr(self, name)[: self.size] = state[name].numpy()
        self.writes += self.capacity  # any row may have changed: a mirror copies them all


MIRROR_ROWS = 4096
"""rows a ``DeviceMirror`` starts with; it doubles as its buffer grows, up to the capacity"""


class DeviceMirror:
    """The batch fields of a ``ReplayBuffer`` on the training device, packed into one matrix.

    On a GPU, gathering a batch on the host and copying it over costs one transfer per field at
    every update, and a transfer from pageable memory waits for the device to finish its queue.
    The mirror instead copies the rows written since its last ``gather`` (one row per environment
    step, in one transfer) and gathers the batch on the device. The host buffer stays the record:
    checkpoints and statistics read it.
    """

    def __init__(self, buffer: ReplayBuffer, device: torch.device):
        self.buffer, self.device = buffer, device
        shapes = [getattr(buffer, name).shape[1:] for name in BATCH_FIELDS]
        widths = [int(np.prod(shape)) for shape in shapes]
        ends = np.cumsum(widths).tolist()
        self.layout = [(name, end - width, end, shape)
                       for name, shape, width, end in zip(BATCH_FIELDS, shapes, widths, ends)]
        """each field's columns in ``rows`` and its shape per transition"""
        # Grown with the buffer, not its capacity: B_e's 1e6 rows would be 0.9 GB on Ant, mostly empty.
        self.rows = torch.empty((min(buffer.capacity, MIRROR_ROWS), ends[-1]), dtype=torch.float32, device=device)
        self.copied = 0  # buffer.writes at the last update

    def update(self) -> None:
        b = self.buffer
        # The last `count` slots written; until it wraps the buffer fills slots 0 … size − 1, the rest unused.
        count = min(b.writes - self.copied, b.size)
        if len(self.rows) < b.size:  # outgrown: a larger copy, refilled with everything the buffer holds
            self.rows = torch.empty((min(b.capacity, max(b.size, 2 * len(self.rows))), self.rows.shape[1]),
                                    dtype=torch.float32, device=self.device)
            count = b.size
        start = (b.ptr - count) % b.capacity
        for lo, hi in ((start, min(start + count, b.capacity)), (0, max(start + count - b.capacity, 0))):
            if hi > lo:
                block = np.concatenate([getattr(b, name)[lo:hi].reshape(hi - lo, -1) for name in BATCH_FIELDS], axis=1)
                self.rows[lo:hi] = torch.from_numpy(block).to(self.device)
        self.copied = b.writes

    def gather(self, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """The rows ``idx`` (a tensor on the device), as ``ReplayBuffer.gather`` gives them."""
        if self.copied != self.buffer.writes:
            self.update()
        packed = self.rows[idx]
        return {name: packed[:, lo:hi].reshape(len(idx), *shape) for name, lo, hi, shape in self.layout}


def to_batch(parts: list[dict[str, torch.Tensor]]) -> Batch:
    """Concatenate drawn rows (from one or several buffers) into one batch."""
    return Batch(**{name: parts[0][name] if len(parts) == 1 else torch.cat([p[name] for p in parts])
                    for name in BATCH_FIELDS})


class TrajectoryBuffer:
    """B_ς: the transitions of the episode in progress, and that episode's return."""

    def __init__(self) -> None:
        self.transitions: list[Transition] = []
        self.episode_return = 0.0

    def __len__(self) -> int:
        return len(self.transitions)

    def add(self, t: Transition) -> None:
        self.transitions.append(t)
        self.episode_return += float(t.reward)

    def arrays(self) -> dict[str, np.ndarray]:
        ts = self.transitions
        return {
            "obs": np.asarray([t.obs for t in ts], np.float32),
            "actions": np.asarray([t.action for t in ts], np.float32),
            "rewards": np.asarray([t.reward for t in ts], np.float32),
            "next_obs": np.asarray([t.next_obs for t in ts], np.float32),
            "terminals": np.asarray([t.terminated for t in ts], np.float32),
            "is_demo": np.zeros(len(ts), np.bool_),
        }

    def clear(self) -> None:
        self.transitions = []
        self.episode_return = 0.0

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"episode_return": self.episode_return, "length": len(self)}
        if self.transitions:
            arrays = self.arrays()
            state.update({k: torch.from_numpy(v) for k, v in arrays.items() if k != "is_demo"})
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.clear()
        for i in range(int(state["length"])):
            self.transitions.append(
                Transition(
                    obs=state["obs"][i].numpy(),
                    action=state["actions"][i].numpy(),
                    reward=float(state["rewards"][i]),
                    next_obs=state["next_obs"][i].numpy(),
                    terminated=bool(state["terminals"][i]),
                )
            )
        self.episode_return = float(state["episode_return"])


@dataclass
class _StoredTrajectory:
    episode_return: float
    data: dict[str, np.ndarray]


class Admission(ABC):
    """An admission policy of B_e: which trajectories enter, and what B_e then keeps in
    ``storage`` (the buffer B_e samples from). ``return_sum`` and ``trajectory_count`` cover the
    trajectories B_e holds."""

    def __init__(self, storage: ReplayBuffer, capacity: int):
        self.storage, self.capacity = storage, capacity
        self.return_sum = 0.0
        self.trajectory_count = 0

    @property
    @abstractmethod
    def r_min(self) -> float:
        """The lowest return the policy ranks against; −inf while empty."""

    @property
    def admission_bar(self) -> float:
        """The return a new trajectory has to beat to be admitted."""
        return self.r_min

    @abstractmethod
    def insert(self, episode_return: float, data: dict[str, np.ndarray]) -> int:
        """Put a trajectory in; returns how many trajectories that evicted."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]: ...

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class AuthorsAdmission(Admission):
    """The authors' code: beat the lowest of the best ``capacity`` returns seen so far, or the
    fixed ``return_threshold``; admitted transitions stay for good."""

    def __init__(self, storage: ReplayBuffer, capacity: int, return_threshold: float | None):
        super().__init__(storage, capacity)
        self.return_threshold = return_threshold
        self.scores: list[float] = []  # the best `capacity` returns, descending

    @property
    def r_min(self) -> float:
        """The lowest of the score list. A trajectory is also admitted above
        ``return_threshold``, so the bar it really has to clear is ``admission_bar``."""
        return min(self.scores) if self.scores else -np.inf

    @property
    def admission_bar(self) -> float:
        return self.r_min if self.return_threshold is None else min(self.r_min, self.return_threshold)

    def insert(self, episode_return: float, data: dict[str, np.ndarray]) -> int:
        self.storage.extend(data)
        self.scores = sorted([*self.scores, episode_return], reverse=True)[: self.capacity]
        self.return_sum += episode_return
        self.trajectory_count += 1
        return 0

    def state_dict(self) -> dict[str, Any]:
        return {"scores": list(self.scores), "return_sum": self.return_sum,
                "trajectory_count": self.trajectory_count, "storage": self.storage.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.scores = [float(s) for s in state["scores"]]
        self.storage.load_state_dict(state["storage"])
        self.return_sum = float(state["return_sum"])
        self.trajectory_count = int(state["trajectory_count"])


class BestKAdmission(Admission):
    """The paper's text: B_e holds the best ``capacity`` trajectories; a new one must beat the
    lowest of them, which it then evicts."""

    def __init__(self, storage: ReplayBuffer, capacity: int):
        super().__init__(storage, capacity)
        self.trajectories: list[_StoredTrajectory] = []

    @property
    def r_min(self) -> float:
        return min(t.episode_return for t in self.trajectories) if self.trajectories else -np.inf

    def insert(self, episode_return: float, data: dict[str, np.ndarray]) -> int:
        self.trajectories.append(_StoredTrajectory(episode_return, data))
        evicted = 0
        if len(self.trajectories) > self.capacity:
            worst = min(range(len(self.trajectories)), key=lambda i: self.trajectories[i].episode_return)
            del self.trajectories[worst]
            evicted = 1
        self._rebuild_storage()
        return evicted

    def _rebuild_storage(self) -> None:
        # B_e holds at most K·T transitions (10·1000), so rebuilding on change is cheap and
        # keeps sampling a plain uniform draw over one array.
        self.storage.size = self.storage.ptr = 0
        for t in self.trajectories:
            self.storage.extend(t.data)
        self.return_sum = sum(t.episode_return for t in self.trajectories)
        self.trajectory_count = len(self.trajectories)

    def state_dict(self) -> dict[str, Any]:
        return {
            "return_sum": self.return_sum,
            "trajectory_count": self.trajectory_count,
            "trajectories": [
                {"episode_return": t.episode_return, **{k: torch.from_numpy(v) for k, v in t.data.items()}}
                for t in self.trajectories
            ],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.trajectories = [
            _StoredTrajectory(
                float(t["episode_return"]),
                {k: v.numpy() for k, v in t.items() if k != "episode_return"},
            )
            for t in state["trajectories"]
        ]
        self._rebuild_storage()


@dataclass(frozen=True)
class ExperienceBufferConfig:
    """B_e's settings, as fields of a method's config (``ASILfDConfig`` inherits them)."""

    be_policy: str = "authors"
    """B_e admission: 'authors' (score list or fixed threshold, never evicts) or 'best_k' (paper)"""
    be_capacity: int = 10
    """K: returns tracked (authors) or trajectories kept (best_k)"""
    be_return_threshold: float | None = 6.918 * 1000 / 4
    """authors' policy: admit any trajectory whose return exceeds this (r_max·T/scale; the
    authors' Hopper value, per task in A-SILfD's task defaults; None: no such rule)"""
    be_max_transitions: int = 1_000_000
    """B_e storage (1e6 in the authors' code)"""

    def check_experience_buffer(self) -> None:
        if self.be_policy not in ADMISSION_POLICIES:
            raise ValueError(f"be_policy {self.be_policy!r} is not one of {ADMISSION_POLICIES}")
        if self.be_capacity < 1 or self.be_max_transitions < 1:
            raise ValueError("be_capacity and be_max_transitions must be at least 1")


class ExperienceBuffer:
    """B_e: demonstrations and the agent's own successful trajectories (transition sizes
    ``obs_dim``, ``act_dim``; settings ``cfg``)."""

    def __init__(self, obs_dim: int, act_dim: int, cfg: ExperienceBufferConfig):
        cfg.check_experience_buffer()
        self.storage = ReplayBuffer(obs_dim, act_dim, cfg.be_max_transitions)
        self.admission: Admission = (
            AuthorsAdmission(self.storage, cfg.be_capacity, cfg.be_return_threshold) if cfg.be_policy == "authors"
            else BestKAdmission(self.storage, cfg.be_capacity)
        )
        self.insertions = 0
        self.evictions = 0

    def __len__(self) -> int:
        return len(self.storage)

    @property
    def r_min(self) -> float:
        """The lowest return of the score list (``authors``) or of B_e (``best_k``); −inf while
        empty. A trajectory has to beat ``admission_bar``."""
        return self.admission.r_min

    @property
    def admission_bar(self) -> float:
        """The return a new trajectory has to beat to be admitted."""
        return self.admission.admission_bar

    @property
    def mean_return(self) -> float:
        count = self.admission.trajectory_count
        return self.admission.return_sum / count if count else float("nan")

    @property
    def demo_share(self) -> float:
        return self.storage.demo_count / len(self) if len(self) else float("nan")

    def add_demonstrations(self, demos: Demonstrations) -> None:
        """Put every demonstration trajectory into B_e unconditionally (Algorithm 1, line 1)."""
        for k in range(demos.num_episodes):
            data = demos.buffer_arrays(demos.episode_index == k)
            self.evictions += self.admission.insert(float(demos.episode_returns[k]), data)

    def admits(self, episode_return: float) -> bool:
        return episode_return > self.admission_bar

    def offer(self, episode_return: float, data: dict[str, np.ndarray]) -> bool:
        """Admit the trajectory if its return earns it; returns whether it was admitted."""
        if not self.admits(episode_return):
            return False
        self.insertions += 1
        self.evictions += self.admission.insert(episode_return, data)
        return True

    def state_dict(self) -> dict[str, Any]:
        return {"insertions": self.insertions, "evictions": self.evictions, **self.admission.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.insertions, self.evictions = int(state["insertions"]), int(state["evictions"])
        self.admission.load_state_dict(state)
