"""What every method trained from a replay buffer shares, whatever its actor: seeding, the
buffer, uniformly random start steps, one optimizer step, the counters and the checkpoint.

``ActorCritic`` (deterministic actor: TD3, REDQ, A-SILfD and their baselines) and
``AdvantageWeighted`` (stochastic actor: AWAC, IQL) build their networks on top and name them
in ``modules()``; the checkpoint is every module's ``state_dict``, the random generators and
the ``COUNTERS``.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np
import torch
from torch import nn

from algorithms.base import Algorithm, Batch, Demonstrations, Transition
from algorithms.buffers import ReplayBuffer, to_batch

DEVICE_REPLAY = ("cuda",)
"""device types on which batches are drawn on the device (``OffPolicyAlgorithm.draw``)"""


def optimizer_step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()


class OffPolicyAlgorithm(Algorithm):
    """Seeded generators, the replay buffer B_m and ``env_steps``; subclasses add networks."""

    COUNTERS: tuple[str, ...] = ("env_steps",)
    """integer attributes that travel in the checkpoint"""
    cfg: Any  # a config with start_steps, batch_size and buffer_capacity
    actor: nn.Module

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: Any, seed: int,
                 device: str | torch.device = "cpu"):
        self.cfg = cfg
        self.obs_dim, self.act_dim, self.act_limit = obs_dim, act_dim, act_limit
        self.device = torch.device(device)
        torch.manual_seed(seed)  # network initialisation (the subclass builds them next)
        self.rng = np.random.default_rng(seed)  # batch indices, random start actions, exploration
        self.torch_rng = torch.Generator(device=self.device).manual_seed(seed)  # noise drawn in torch
        self.replay = ReplayBuffer(obs_dim, act_dim, cfg.buffer_capacity)
        # On a GPU batches are drawn there (indices from torch_rng, rows from each buffer's mirror):
        # no per-update copy from the host. Elsewhere from the numpy generator and the host arrays.
        self.replay_on_device = self.device.type in DEVICE_REPLAY
        self.env_steps = 0

    # ----------------------------------------------------------------- acting and storing
    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        return {}

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        """What the networks see of raw observations (..., obs_dim): the observations themselves
        unless a method transforms them (TD3+BC normalises, DAC appends its absorbing flag)."""
        return obs

    def policy_tensor(self, obs: np.ndarray) -> torch.Tensor:
        """Raw observations as the actor takes them: ``policy_input``, float32, on the device."""
        return torch.as_tensor(self.policy_input(obs), dtype=torch.float32, device=self.device)

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        if explore and self.env_steps < self.cfg.start_steps:
            return self.rng.uniform(-self.act_limit, self.act_limit, self.act_dim).astype(np.float32)
        with torch.no_grad():
            return self.policy_action(self.policy_tensor(obs), explore).astype(np.float32)

    def evaluation_actions(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.actor(self.policy_tensor(obs), rowwise=True).cpu().numpy().astype(np.float32)

    @abstractmethod
    def policy_action(self, obs: torch.Tensor, explore: bool) -> np.ndarray:
        """The policy's action for one observation (obs_dim,), exploring or not."""

    def observe(self, transition: Transition) -> None:
        self.replay.add(transition)
        self.env_steps += 1

    def end_episode(self) -> None:
        pass

    def draw(self, buffer: ReplayBuffer, count: int) -> dict[str, torch.Tensor]:
        """``count`` rows of ``buffer``, uniformly at random with replacement, on the device."""
        if self.replay_on_device:
            if not len(buffer):
                raise RuntimeError("cannot sample from an empty buffer")
            idx = torch.randint(0, len(buffer), (count,), generator=self.torch_rng, device=self.device)
            return buffer.on(self.device).gather(idx)
        rows = buffer.gather(buffer.sample_indices(self.rng, count))
        return {name: torch.as_tensor(array, device=self.device) for name, array in rows.items()}

    def sample_batch(self) -> Batch:
        return to_batch([self.draw(self.replay, self.cfg.batch_size)])

    # ----------------------------------------------------------------- logging and state
    def stats(self) -> dict[str, float]:
        return {"buffer/size_m": float(len(self.replay))}

    def actor_state_dict(self) -> dict[str, torch.Tensor]:
        return self.actor.state_dict()

    @abstractmethod
    def modules(self) -> dict[str, Any]:
        """Everything with a ``state_dict``, by checkpoint key (networks, optimizers, buffer)."""

    def state_dict(self) -> dict[str, Any]:
        return {
            **{key: module.state_dict() for key, module in self.modules().items()},
            "rng": self.rng.bit_generator.state,
            "torch_rng": self.torch_rng.get_state(),
            **{name: getattr(self, name) for name in self.COUNTERS},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for key, module in self.modules().items():
            module.load_state_dict(state[key])
        self.rng.bit_generator.state = state["rng"]
        self.torch_rng.set_state(state["torch_rng"])
        for name in self.COUNTERS:
            setattr(self, name, int(state[name]))
