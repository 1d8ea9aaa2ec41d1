"""Offline phases on the demonstrations, before online training: behaviour cloning and LfD.

The two ways the paper's baselines use a few demonstrations D before RL (REDQ-BC, REDQ-LfD
and the TD3 variants of its Figure 3), each a mixin over ``ActorCritic`` plus a config mixin
(LfD's also over ``AdvantageWeighted``, the offline-to-online AWAC and IQL of its Figure 4):

- ``BCPretraining``: behaviour cloning of the actor alone (Pomerleau 1991), ``bc_steps`` Adam
  steps on mini-batches of b demonstration pairs,

      L_BC(θ) = mean_{(s, a) ∈ D} (π_θ(s) − a)²        (mean over batch and action dimensions)

  then the target actor is set to the cloned actor. Critics, replay buffer and the RL
  optimizers are untouched, and the demonstrations are not used online.
- ``DemoReplayPretraining`` (LfD: DDPGfD, Večerík et al. 2017; DQfD, Hester et al. 2018): the
  demonstrations go into the replay buffer B_m (marked ``is_demo``), then ``pretrain_steps`` of
  the method's own update (its ``train_step``; for ``ActorCritic``: critic TD loss, delayed
  actor loss, Polyak) on batches drawn from them alone. They stay in B_m for online training (until its
  first-in first-out eviction reaches them, after ``buffer_capacity`` − |D| online steps).

A baseline lists the mixins before its algorithm: ``class REDQBC(BCPretraining, REDQ)`` and
``class REDQBCConfig(BCPretrainingConfig, REDQConfig)``. The config mixins hold only their own
fields (not ``ActorCriticConfig``'s), so they never reset the algorithm's defaults.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from algorithms import config_checks as checks
from algorithms.base import Algorithm, Batch, Demonstrations, Metrics, RunningMeans
from algorithms.buffers import ReplayBuffer
from algorithms.networks import Actor

# The authors' LfD pre-training steps per task family (configs/mujoco/*.yaml, redq.pretrain_epoch).
AUTHORS_PRETRAIN_STEPS: dict[str, dict[str, Any]] = {
    "Hopper": {"pretrain_steps": 10_000},
    "Walker2d": {"pretrain_steps": 20_000},
    "HalfCheetah": {"pretrain_steps": 30_000},
    "Ant": {"pretrain_steps": 10_000},
}


@dataclass(frozen=True)
class BCPretrainingConfig:
    bc_steps: int = 10_000
    """behaviour-cloning Adam steps of the actor on the demos (batch b, lr actor_lr) before online training"""

    def __post_init__(self) -> None:
        super().__post_init__()  # type: ignore[misc]  # the algorithm's config, next in the MRO
        checks.non_negative(self, "bc_steps")


@dataclass(frozen=True)
class DemoReplayPretrainingConfig:
    pretrain_steps: int = 10_000
    """offline updates on the demos alone, after they enter the replay buffer (authors: Hopper 10k,
    Walker2d 20k, HalfCheetah 30k, Ant 10k)"""

    def __post_init__(self) -> None:
        super().__post_init__()  # type: ignore[misc]  # the algorithm's config, next in the MRO
        checks.non_negative(self, "pretrain_steps")


def behaviour_cloning(
    actor: Actor,
    obs: torch.Tensor,
    actions: torch.Tensor,
    steps: int,
    batch_size: int,
    lr: float,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Fit π(s) to the demonstrated actions with ``steps`` Adam steps on mean((π(s) − a)²).

    Mini-batches are drawn uniformly with replacement from ``rng``. A fresh optimizer is used
    and dropped, so the RL phase starts with clean Adam moments (as the authors' code, which
    loads separately trained BC weights). Returns L_BC over all demos before and after.
    """
    assert obs.shape[0] == actions.shape[0] > 0, (obs.shape, actions.shape)

    def bc_loss(o: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        pi = actor(o)  # (B, act_dim)
        assert pi.shape == a.shape, (pi.shape, a.shape)
        return ((pi - a) ** 2).mean()

    with torch.no_grad():
        initial = bc_loss(obs, actions).item()
    optimizer = torch.optim.Adam(actor.parameters(), lr=lr)
    for _ in range(steps):
        idx = torch.as_tensor(rng.integers(0, len(obs), size=batch_size), device=obs.device)
        loss = bc_loss(obs[idx], actions[idx])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        final = bc_loss(obs, actions).item()
    return {"bc_loss_initial": initial, "bc_loss": final, "bc_steps": float(steps)}


def add_demonstrations(replay: ReplayBuffer, demos: Demonstrations) -> None:
    """Append every demonstration transition to ``replay``, marked ``is_demo``."""
    replay.extend(demos.buffer_arrays())


class _Pretrained(Algorithm):
    """Counts the offline steps taken, so the checkpoint after the offline phase records it.

    A mixin over any method with a replay buffer and a ``train_step(batch)``: ``ActorCritic``
    (the TD3 / REDQ family) or ``AdvantageWeighted`` (AWAC, IQL)."""

    pretrain_steps_done: int = 0
    replay: ReplayBuffer
    sample_batch: Callable[[], Batch]
    train_step: Callable[[Batch], Metrics]

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "pretrain_steps_done": self.pretrain_steps_done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.pretrain_steps_done = int(state["pretrain_steps_done"])


class BCPretraining(_Pretrained):
    """``pretrain(demos)`` = behaviour cloning of the actor (see the module docstring)."""

    uses_demos = True
    cfg: Any  # the algorithm's config with BCPretrainingConfig's fields
    actor: Actor  # an ActorCritic's deterministic actor and its target
    actor_target: Actor
    device: torch.device
    rng: np.random.Generator

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        if demos is None:  # --demos none: nothing to clone, the method is its base algorithm
            return {}
        # Copies: a sweep's demos arrive through Ray as read-only arrays, which torch will not share.
        obs = torch.tensor(demos.obs, device=self.device)
        actions = torch.tensor(demos.actions, device=self.device)
        metrics = behaviour_cloning(
            self.actor, obs, actions, self.cfg.bc_steps, self.cfg.batch_size, self.cfg.actor_lr, self.rng
        )
        # The target actor starts from the cloned policy as well. (The authors' code loads the
        # BC weights after building the target, so theirs starts random; ours is consistent.)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.pretrain_steps_done = self.cfg.bc_steps
        return metrics


class DemoReplayPretraining(_Pretrained):
    """``pretrain(demos)`` = demos into B_m, then offline updates on them (module docstring)."""

    uses_demos = True
    cfg: Any  # the algorithm's config with DemoReplayPretrainingConfig's fields

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        if demos is None:
            return {}
        add_demonstrations(self.replay, demos)
        losses = RunningMeans()
        for _ in range(self.cfg.pretrain_steps):
            losses.add(self.train_step(self.sample_batch()), strip_prefix="losses/")
            self.pretrain_steps_done += 1
        return {**losses.means(), "steps": float(self.pretrain_steps_done), "demo_transitions": float(len(demos))}

    def stats(self) -> dict[str, float]:
        return {**super().stats(), "buffer/demo_share_m": self.replay.demo_count / max(len(self.replay), 1)}
