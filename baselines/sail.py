"""SAIL: Self-Adaptive Imitation Learning (Zhu, Lin, Dai & Zhou, 2022, "Self-Adaptive Imitation
Learning: Learning Tasks with Delayed Rewards from Sub-optimal Demonstrations", AAAI 2022;
arXiv 2004.00530), on TD3, with the defaults of the authors' code (illidanlab/SAIL,
``stable_baselines/td3/sail.py``, ``hyperparams/sail.yml``, task ``gail-lfd-adaptive-dynamic``).

A teacher buffer B_T starts with the demonstrations, which may be sub-optimal. After every
episode the agent's trajectory is offered to B_T; it is admitted when its return beats the
lowest return in B_T, and once B_T holds more than ``teacher_capacity`` trajectories the
worst is evicted, so better agent trajectories replace worse demonstrations (the
``best_k`` policy of ``algorithms/buffers.ExperienceBuffer``). B_T serves twice:

- it is the discriminator's "expert" data: D(s, a) learns to tell B_T's pairs from the replay
  buffer's, so the imitation target improves with the agent (``algorithms/discriminator.py``);
- while ``mixing``, half of each mini-batch comes from B_T and half from the replay buffer;
  with ``dynamic`` (the authors' default) mixing stops once an agent trajectory has entered B_T.

Each transition's reward mixes the environment's with the discriminator's:

    r = r_env + 0.1 · r_D(s, a),   r_D = −log(1 − D(s, a))

(the authors' ``combine_both_rewards``; their README's command uses r_D alone, which
``env_reward_coef: 0, disc_reward_coef: 1`` gives.)

Departures (docs/algorithms.md): the authors' teacher buffer is first-in first-out over 1e5
transitions (so a demonstration leaves only after 100 admitted episodes, whatever their
return) with a list of the 10 best returns as the admission bar; ours keeps the best
``teacher_capacity`` trajectories, as the paper describes. One gradient step per environment
step (theirs: 1000 every 1000).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from algorithms.base import Batch, Demonstrations, Transition
from algorithms.buffers import ExperienceBuffer, ExperienceBufferConfig, ReplayBuffer, TrajectoryBuffer, to_batch
from algorithms.discriminator import AdversarialImitation, DiscriminatorConfig
from baselines.td3 import TD3, TD3Config


@dataclass(frozen=True)
class SAILConfig(DiscriminatorConfig, TD3Config):
    teacher_capacity: int = 10
    """K, trajectories the teacher buffer keeps (the authors track the 10 best returns)"""
    teacher_max_transitions: int = 100_000
    """teacher buffer storage (sail.yml demo_buffer_size)"""
    teacher_ratio: float = 0.5
    """share of each mini-batch drawn from the teacher buffer while mixing (authors: b // 2)"""
    dynamic: bool = True
    """stop mixing teacher data into the batches once an agent trajectory enters the teacher buffer"""
    env_reward_coef: float = 1.0
    """weight of r_env in the mini-batch reward"""
    disc_reward_coef: float = 0.1
    """weight of r_D in the mini-batch reward (the authors' combine_both_rewards)"""
    reward_max: float = 18.42
    """clip of r_D (the authors: −log(1 − D + 1e-8) ≤ −log 1e-8)"""
    disc_entropy: float = 0.01
    """c_H (the SAIL code's discriminator)"""
    disc_lr: float = 1e-3
    """discriminator Adam learning rate (the authors': the policy's)"""
    actor_lr: float = 1e-3
    """actor Adam learning rate (sail.yml)"""
    critic_lr: float = 1e-3
    """critic Adam learning rate (sail.yml)"""
    exploration_noise: float = 0.2
    """σ of the Gaussian exploration noise (sail.yml, Hopper)"""
    start_steps: int = 10_000
    """uniformly random actions first, with no updates (sail.yml learning_starts)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.teacher_capacity < 1 or self.teacher_max_transitions < 1:
            raise ValueError("teacher_capacity and teacher_max_transitions must be at least 1, got "
                             f"{self.teacher_capacity} and {self.teacher_max_transitions}")
        if not 0.0 <= self.teacher_ratio < 1.0:
            raise ValueError(f"teacher_ratio must be in [0, 1), got {self.teacher_ratio}")


class SAIL(AdversarialImitation, TD3):
    Config = SAILConfig
    cfg: SAILConfig
    PROGRESS = {"buffer/r_min": ("r_min", ".0f")}  # the teacher buffer's lowest return

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: SAILConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.teacher = ExperienceBuffer(obs_dim, act_dim, ExperienceBufferConfig(
            be_policy="best_k", be_capacity=cfg.teacher_capacity, be_max_transitions=cfg.teacher_max_transitions))
        self.trajectory = TrajectoryBuffer()
        self.mixing = True
        self.teacher_batch_size = round(cfg.teacher_ratio * cfg.batch_size)

    def expert_buffer(self) -> ReplayBuffer:
        return self.teacher.storage

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        demos = self.require_demos(demos)
        if len(demos) > self.cfg.teacher_max_transitions:
            raise ValueError(f"the demos' {len(demos)} transitions do not fit teacher_max_transitions "
                             f"({self.cfg.teacher_max_transitions})")
        self.teacher.add_demonstrations(demos)
        self.discriminator.set_obs_stats(*self.obs_stats(demos.obs))
        return {"demo_transitions": float(len(demos))}

    def observe(self, transition: Transition) -> None:
        super().observe(transition)
        self.trajectory.add(self.stored(transition))

    def end_episode(self) -> None:
        episode_return = self.trajectory.episode_return
        if self.teacher.admits(episode_return) and self.teacher.offer(episode_return, self.trajectory.arrays()):
            self.mixing = self.mixing and not self.cfg.dynamic
        self.trajectory.clear()

    def sample_batch(self) -> Batch:
        n_t = self.teacher_batch_size if self.mixing else 0
        replay_rows = self.draw(self.replay, self.cfg.batch_size - n_t)  # drawn first: the random stream's order
        parts = [self.draw(self.teacher.storage, n_t), replay_rows] if n_t else [replay_rows]
        return self.relabel(to_batch(parts))

    def stats(self) -> dict[str, float]:
        t = self.teacher
        return {
            **super().stats(),
            "buffer/r_min": float(t.r_min),
            "buffer/mean_return_e": t.mean_return,
            "buffer/insertions": float(t.insertions),
            "buffer/evictions": float(t.evictions),
            "buffer/demo_share": t.demo_share,
            "charts/mixing": float(self.mixing),
        }

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "teacher": self.teacher.state_dict(),
                "trajectory": self.trajectory.state_dict(), "mixing": self.mixing}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.teacher.load_state_dict(state["teacher"])
        self.trajectory.load_state_dict(state["trajectory"])
        self.mixing = bool(state["mixing"])
