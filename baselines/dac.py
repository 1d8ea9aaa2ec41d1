"""DAC: Discriminator-Actor-Critic (Kostrikov, Agrawal, Dwibedi, Levine & Tompson, ICLR 2019,
"Discriminator-Actor-Critic: Addressing Sample Inefficiency and Reward Bias in Adversarial
Imitation Learning"), on TD3, with the defaults of the TD3-DAC in the OPOLO authors' code
(illidanlab/opolo-code, ``td3/td3dac.py``, ``hyperparams/td3dac.yml``).

Off-policy adversarial imitation: a discriminator D(s, a) learns to tell demonstrated pairs
from the replay buffer's (``algorithms/discriminator.py``: BCE + gradient penalty 10), and TD3
learns from the reward r_D(s, a) = −log(1 − D(s, a)) alone; the environment reward is unused.

Absorbing states (the paper's Sec. 4.2): every observation gets one more feature, 0 for real
states and 1 for the absorbing state s_a = (0, …, 0, 1). A transition that *terminated*
(not one truncated by the time limit) becomes (s, a, s_a) and is followed by one absorbing
self-loop (s_a, 0, s_a); neither is terminal, so the critic bootstraps into s_a and learns its
value from r_D(s_a, ·), which the discriminator ranks by how often demonstrations end there:

    y = r_D(s, a) + γ · min_i Q_φi'(s', ã)      for every transition, absorbing ones included

The same is done to the demonstrations' terminated ends. The saved ``actor.pt`` drops the
flag's input column (the flag is 0 on every real state), so it acts on raw observations.

Departures (docs/algorithms.md): the authors' td3dac stores both the terminated transition and
the absorbing one with done = 1, so its critic never bootstraps into s_a; ours follows the
paper unless ``absorbing_terminal: true``. The absorbing self-loop's action is 0 (theirs: a random action; it carries no
information either way). One gradient step per environment step (theirs: 1000 every 1000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from algorithms.base import Demonstrations, Transition
from algorithms.discriminator import AdversarialImitation, DiscriminatorConfig
from baselines.td3 import TD3, TD3Config


@dataclass(frozen=True)
class DACConfig(DiscriminatorConfig, TD3Config):
    actor_lr: float = 3e-4
    """actor Adam learning rate (td3dac.yml, Hopper)"""
    critic_lr: float = 3e-4
    """critic Adam learning rate (td3dac.yml, Hopper)"""
    batch_size: int = 100
    """mini-batch size of the critic, actor and discriminator updates (td3dac.yml)"""
    start_steps: int = 10_000
    """uniformly random actions first, with no updates (td3dac.yml learning_starts)"""
    disc_lr: float = 3e-4
    """discriminator Adam learning rate (the authors': the policy's)"""
    absorbing_terminal: bool = False
    """store the transitions into and out of s_a as terminal, as the authors' td3dac does (so the
    critic never bootstraps into s_a and r_D > 0 rewards survival); False: the paper's Sec. 4.2"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.truncation_terminal:  # its episode ends are the absorbing state's business
            raise ValueError("truncation_terminal does not apply to dac: a termination leads into the absorbing "
                             "state and a time-limit truncation bootstraps (DAC's Sec. 4.2)")


class DAC(AdversarialImitation, TD3):
    Config = DACConfig
    cfg: DACConfig

    def __init__(self, obs_dim: int, act_dim: int, act_limit: float, cfg: DACConfig, seed: int,
                 device: str | torch.device = "cpu"):
        super().__init__(obs_dim + 1, act_dim, act_limit, cfg, seed, device)  # + the absorbing flag
        self.absorbing = np.zeros(obs_dim + 1, np.float32)
        self.absorbing[-1] = 1.0
        self.no_action = np.zeros(act_dim, np.float32)

    @staticmethod
    def with_flag(obs: np.ndarray) -> np.ndarray:
        """Real states: the absorbing flag 0 appended on the last axis."""
        return np.concatenate([obs, np.zeros((*obs.shape[:-1], 1), np.float32)], axis=-1).astype(np.float32)

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        return self.with_flag(obs)

    def observe(self, transition: Transition) -> None:
        t = transition
        next_obs = self.absorbing if t.terminated else self.with_flag(t.next_obs)
        absorbing_terminal = t.terminated and self.cfg.absorbing_terminal
        super().observe(Transition(self.with_flag(t.obs), t.action, t.reward, next_obs, absorbing_terminal))
        if t.terminated:  # the absorbing self-loop; not an environment step
            self.replay.add(Transition(self.absorbing, self.no_action, 0.0, self.absorbing, absorbing_terminal))

    def demo_arrays(self, demos: Demonstrations) -> dict[str, np.ndarray]:
        terminated = demos.terminals.astype(bool)
        n_abs = int(terminated.sum())
        next_obs = self.with_flag(demos.next_obs)
        next_obs[terminated] = self.absorbing
        loops = np.tile(self.absorbing, (n_abs, 1))
        return {
            "obs": np.concatenate([self.with_flag(demos.obs), loops]),
            "actions": np.concatenate([demos.actions, np.zeros((n_abs, self.act_dim), np.float32)]),
            "rewards": np.concatenate([demos.rewards, np.zeros(n_abs, np.float32)]),
            "next_obs": np.concatenate([next_obs, loops]),
            "terminals": np.r_[terminated, np.ones(n_abs, bool)].astype(np.float32) * self.cfg.absorbing_terminal,
            "is_demo": np.ones(len(demos) + n_abs, np.bool_),
        }

    def obs_stats(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean, std = super().obs_stats(obs[obs[:, -1] == 0])  # real states only
        mean[-1], std[-1] = 0.0, 1.0  # the flag stays 0 or 1
        return mean, std

    def actor_state_dict(self) -> dict[str, torch.Tensor]:
        state = dict(self.actor.state_dict())
        state["net.0.weight"] = state["net.0.weight"][:, :-1].clone()  # the flag's column
        return state
