"""A-SILfD: Accelerating Self-Imitation Learning from Demonstrations via Policy Constraints and
Q-Ensemble (Chen et al., AAMAS 2023). Authors' implementation: github.com/ccclll777/A-SILfD.

On top of the shared ensemble update (``actor_critic.py``, REDQ-TD3):

1. Two buffers. B_e starts with the demonstrations; after every episode the trajectory buffer
   B_ς is offered to B_e and admitted when its return earns it (``ExperienceBuffer``). B_m holds
   every online transition.
2. Each mini-batch of b transitions holds exactly round(α·b) from B_e and the rest from B_m.
3. The policy is constrained towards the batch's actions (Eq. 13, 17), with λ decaying over
   training (``schedules.py``). Over the mixed batch, with Q̄ = mean of the N critics:

       authors' form (default):  L_π = −mean(Q̄(s, π(s))) / mean|Q̄|  +  λ · mean((π(s) − a)²)
       paper's form (raw):       L_π = −mean(Q̄(s, π(s)))            +  λ · mean(‖π(s) − a‖²)

   where mean|Q̄| is detached (as in TD3+BC), so the Q term has unit scale and λ is comparable
   across tasks.

Departures from the authors' code (docs/algorithms.md): they clear B_ς only when an episode is
admitted, so an admitted "trajectory" also carries every rejected episode before it; ours
admits exactly the episode that earned it (``authors_trajectory_bug=True`` reproduces theirs).
Their batch sampling used Python's unseeded ``random``; ours is seeded and deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from algorithms.actor_critic import ActorCritic, ActorCriticConfig, normalised_q_bc_loss
from algorithms.base import Batch, Demonstrations, Metrics, Transition
from algorithms.buffers import ExperienceBuffer, ExperienceBufferConfig, TrajectoryBuffer, to_batch
from algorithms.schedules import LambdaConfig, LambdaSchedule

POLICY_LOSSES = ("normalised", "raw")

# The authors' per-task settings: λ floor and the fixed admission threshold r_max·T/scale.
AUTHORS_TASK_DEFAULTS: dict[str, dict[str, float]] = {
    "Hopper": {"lambda_min": 0.2, "be_return_threshold": 6.918 * 1000 / 4},
    "Walker2d": {"lambda_min": 0.1, "be_return_threshold": 10.271 * 1000 / 3},
    "HalfCheetah": {"lambda_min": 0.0, "be_return_threshold": 15.743 * 1000 / 5},
    "Ant": {"lambda_min": 0.1, "be_return_threshold": 6.918 * 1000 / 2},
}


@dataclass(frozen=True)
class ASILfDConfig(ExperienceBufferConfig, LambdaConfig, ActorCriticConfig):
    """The shared update's settings (``ActorCriticConfig``), λ's (``LambdaConfig``), B_e's
    (``ExperienceBufferConfig``) and these, in that order: dataclasses take the bases' fields
    last base first. ``__post_init__`` checks them all: the shared ones through ``super()``, λ's
    and B_e's with their own checks (those bases have no ``__post_init__``)."""

    ratio: float = 0.25
    """α, the share of each mini-batch drawn from B_e"""
    constraint: bool = True
    """the policy constraint λ·(π(s) − a)²; False gives λ ≡ 0 (the paper's Figure 5 ablation)"""
    policy_loss: str = "normalised"
    """'normalised' (authors: Q term divided by mean|Q̄|) or 'raw' (the paper's Eq. 17)"""
    authors_trajectory_bug: bool = False
    """fidelity switch: clear B_ς only on admission, as the authors' code does (see docstring)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.ratio < 1.0:
            raise ValueError(f"ratio must be in [0, 1), got {self.ratio}")
        if self.policy_loss not in POLICY_LOSSES:
            raise ValueError(f"policy_loss {self.policy_loss!r} is not one of {POLICY_LOSSES}")
        self.check_experience_buffer()
        self.schedule()  # validates the schedule fields

    def schedule(self) -> LambdaSchedule:
        if not self.constraint:
            return LambdaSchedule(LambdaConfig(lambda_schedule="constant", lambda0=0.0, lambda_min=0.0))
        return LambdaSchedule(self)


class ASILfD(ActorCritic):
    uses_demos = True
    Config = ASILfDConfig
    cfg: ASILfDConfig
    PROGRESS = {"charts/lambda": ("λ", ".2f"), "buffer/r_min": ("r_min", ".0f")}

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: ASILfDConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim, act_dim, act_limit, cfg, seed, device)
        self.lambda_schedule = cfg.schedule()
        self.experience = ExperienceBuffer(obs_dim, act_dim, cfg)
        self.trajectory = TrajectoryBuffer()
        self.experience_batch_size = round(cfg.ratio * cfg.batch_size)

    @property
    def lam(self) -> float:
        return self.lambda_schedule(self.env_steps)

    def pretrain(self, demos: Demonstrations | None) -> dict[str, float]:
        if demos is not None:
            self.experience.add_demonstrations(demos)
        return {}

    def observe(self, transition: Transition) -> None:
        super().observe(transition)
        self.trajectory.add(self.stored(transition))

    def end_episode(self) -> None:
        episode_return = self.trajectory.episode_return
        # Check first: most episodes are rejected, and need not be converted to arrays.
        admitted = self.experience.admits(episode_return) and self.experience.offer(
            episode_return, self.trajectory.arrays()
        )
        if admitted or not self.cfg.authors_trajectory_bug:
            self.trajectory.clear()
        else:
            self.trajectory.episode_return = 0.0  # their episode return still restarts

    def sample_batch(self) -> Batch:
        # Exactly round(α·b) transitions from B_e, the rest from B_m, in one batch.
        n_e = self.experience_batch_size if len(self.experience) else 0
        parts = [self.draw(self.experience.storage, n_e)] if n_e else []
        return to_batch([*parts, self.draw(self.replay, self.cfg.batch_size - n_e)])

    def actor_loss(self, batch: Batch) -> tuple[torch.Tensor, Metrics]:
        pi = self.actor(batch.obs)  # (B, act_dim)
        q_pi = self.policy_q(batch.obs, pi)  # (B,) mean of the N critics
        lam = self.lam
        if self.cfg.policy_loss == "normalised":
            loss, bc_term = normalised_q_bc_loss(q_pi, pi, batch.actions, q_coef=1.0, bc_coef=lam)
        else:  # the paper's Eq. 17: raw Q, squared norm of the action difference
            assert pi.shape == batch.actions.shape and q_pi.shape == (len(pi),)
            bc_term = ((pi - batch.actions) ** 2).sum(dim=-1).mean()
            loss = -q_pi.mean() + lam * bc_term
        return loss, {"losses/bc": bc_term.detach()}

    def stats(self) -> dict[str, float]:
        be = self.experience
        return {
            **super().stats(),
            "charts/lambda": self.lam,
            "buffer/size_e": float(len(be)),
            "buffer/r_min": float(be.r_min),
            "buffer/admission_bar": float(be.admission_bar),
            "buffer/mean_return_e": be.mean_return,
            "buffer/insertions": float(be.insertions),
            "buffer/evictions": float(be.evictions),
            "buffer/demo_share": be.demo_share,
        }

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "experience": self.experience.state_dict(),
            "trajectory": self.trajectory.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.experience.load_state_dict(state["experience"])
        self.trajectory.load_state_dict(state["trajectory"])
