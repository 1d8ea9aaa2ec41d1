"""Stochastic-policy pieces for the SAC family: a tanh-squashed Gaussian actor, a state-value
network, and the weighted log-likelihood that advantage-weighted actors minimise.

Tanh-squashed Gaussian (Haarnoja et al. 2018, SAC, appendix C): u ~ N(μ_θ(s), σ_θ(s)²),
a = limit · tanh(u), and by the change of variables

    log π(a|s) = Σ_j [ log N(u_j; μ_j, σ_j²) − log(limit · (1 − tanh(u_j)²)) ]

The log-probability of a *given* action (a demonstrated one, for AWAC's and IQL's actor losses)
inverts the squashing, u = atanh(a / limit). Demonstrated actions sit on the bounds (11.6% of
the Hopper expert demos' entries are ±1), where atanh is infinite, so they are first pulled
inside by ``action_eps`` (a fraction of the limit); see ``TanhGaussianActor.log_prob``.

σ is either one learned vector per action dimension (``state_dependent_std=False``: AWAC's and
IQL's reference implementations) or a second head of the network (SAC's). log σ is clamped to
[log_std_min, log_std_max].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from algorithms.networks import mlp

LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


class TanhGaussianActor(nn.Module):
    """π_θ(a|s): a = limit · tanh(u), u ~ N(μ_θ(s), σ_θ(s)²); deterministic action limit · tanh(μ)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: Sequence[int],
        act_limit: float,
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
        state_dependent_std: bool = False,
        action_eps: float = 1e-4,
    ):
        super().__init__()
        if not log_std_min < log_std_max:
            raise ValueError(f"need log_std_min < log_std_max, got {log_std_min} and {log_std_max}")
        if not 0.0 < action_eps < 1.0:
            raise ValueError(f"action_eps must be in (0, 1), got {action_eps}")
        out = 2 * act_dim if state_dependent_std else act_dim
        self.net = mlp([obs_dim, *hidden, out])
        self.log_std = None if state_dependent_std else nn.Parameter(torch.zeros(act_dim))
        self.act_dim, self.act_limit = act_dim, act_limit
        self.log_std_min, self.log_std_max = log_std_min, log_std_max
        self.action_eps = action_eps

    def distribution(self, obs: torch.Tensor, rowwise: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """μ and log σ of u, each (B, act_dim); ``rowwise`` as in ``MLP.rowwise``."""
        out = self.net.rowwise(obs) if rowwise else self.net(obs)
        if self.log_std is None:
            mean, log_std = out.split(self.act_dim, dim=-1)
        else:
            mean, log_std = out, self.log_std.expand_as(out)
        return mean, log_std.clamp(self.log_std_min, self.log_std_max)

    def forward(self, obs: torch.Tensor, rowwise: bool = False) -> torch.Tensor:
        """The deterministic action limit · tanh(μ(s)) (evaluation, and the deployed policy)."""
        return self.act_limit * torch.tanh(self.distribution(obs, rowwise)[0])

    def _log_prob_u(self, u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
        gaussian = -0.5 * ((u - mean) / log_std.exp()) ** 2 - log_std - LOG_SQRT_2PI
        # log(1 − tanh(u)²) = 2·(log 2 − u − softplus(−2u)), stable for large |u| (SAC's form).
        log_det = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))
        return (gaussian - log_det - math.log(self.act_limit)).sum(dim=-1)  # (B,)

    def sample(
        self, obs: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised sample a ~ π(·|s) and its log π(a|s): (B, act_dim), (B,)."""
        mean, log_std = self.distribution(obs)
        eps = torch.randn(mean.shape, generator=generator, device=mean.device)
        u = mean + log_std.exp() * eps
        return self.act_limit * torch.tanh(u), self._log_prob_u(u, mean, log_std)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log π(a|s) of given actions, (B,). Actions on or past the bounds are first clipped
        to ±limit·(1 − action_eps), where atanh is finite."""
        assert actions.shape[-1] == self.act_dim, actions.shape
        bound = 1.0 - self.action_eps
        u = torch.atanh((actions / self.act_limit).clamp(-bound, bound))
        mean, log_std = self.distribution(obs)
        return self._log_prob_u(u, mean, log_std)


class ValueNetwork(nn.Module):
    """V_ψ(s), (B,)."""

    def __init__(self, obs_dim: int, hidden: Sequence[int]):
        super().__init__()
        self.net = mlp([obs_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)


def weighted_log_likelihood_loss(log_prob: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """−mean_batch w · log π(a|s) with the weights held fixed: the actor loss of AWAC and IQL
    (weighted maximum likelihood of the buffer's actions; Peters & Schaal 2007, Peng et al. 2019)."""
    assert log_prob.shape == weights.shape and log_prob.dim() == 1, (log_prob.shape, weights.shape)
    return -(weights.detach() * log_prob).mean()
