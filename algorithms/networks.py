"""Policy and critic networks.

The critic ensemble is one module whose layers hold the weights of all N critics in a single
tensor shaped (N, in, out), evaluated with one batched matmul per layer (as in CORL's EDAC /
SAC-N), so that ten critics cost one kernel launch per layer instead of ten. A subset of the
members can be evaluated on its own, which is what the REDQ target needs: computing all N
target critics and keeping M of them wastes (N - M) / N of the target's work.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn


class OutputLinear(nn.Linear):
    """A network's output layer: computed in float32 also under bf16 autocast.

    bfloat16 keeps 8 significant bits: a Q-value near 300 lies on a grid of spacing 2, so its
    rounding (up to ±1) is comparable to one step's reward and far larger than what one TD update
    changes, and the critic's output would be mostly rounding. An output layer of k units costs
    k/256 of a 256-wide hidden layer, so it stays in float32 while the hidden layers (the cost)
    run in bf16. Outside autocast this is ``nn.Linear`` exactly (same init, parameter names and
    arithmetic).
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not torch.is_autocast_enabled(x.device.type):
            return super().forward(x)
        with torch.autocast(x.device.type, enabled=False):
            return super().forward(x.float())


class MLP(nn.Sequential):
    """Linear layers with an activation between them; ``rowwise`` evaluates it row by row."""

    def rowwise(self, x: torch.Tensor) -> torch.Tensor:
        """``self(x)`` for a batch x (K, in) in which every row is its own matrix product, so that
        a row's arithmetic is the same whatever K and the other rows are. A plain batched
        product is not: its kernel (and so its rounding) depends on the batch's shape, and a
        policy's actions differ by a few float32 ulps between a batch of ten and a batch of one,
        enough for a MuJoCo episode to diverge. Evaluation episodes run together use this, and
        return exactly what each returns alone (tests/test_evaluation_batch.py)."""
        for layer in self:
            if isinstance(layer, nn.Linear):  # the activations are elementwise, row-independent
                rows = len(x)
                x = torch.baddbmm(layer.bias.expand(rows, 1, -1), x.unsqueeze(1),
                                  layer.weight.T.expand(rows, -1, -1)).squeeze(1)
            else:
                x = layer(x)
        return x


def mlp(sizes: Sequence[int], activation: type[nn.Module] = nn.ReLU) -> MLP:
    """Linear layers with ``activation`` between them (none after the last, an ``OutputLinear``)."""
    layers: list[nn.Module] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        last = i == len(sizes) - 2
        layers.append((OutputLinear if last else nn.Linear)(fan_in, fan_out))
        if not last:
            layers.append(activation())
    return MLP(*layers)


class Actor(nn.Module):
    """Deterministic policy π(s) = limit · tanh(f(s))."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], act_limit: float):
        super().__init__()
        self.net = mlp([obs_dim, *hidden, act_dim])
        self.act_limit = act_limit

    def forward(self, obs: torch.Tensor, rowwise: bool = False) -> torch.Tensor:
        """π(s); with ``rowwise``, each row of a batch computed as alone (``MLP.rowwise``)."""
        out = self.net.rowwise(obs) if rowwise else self.net(obs)
        return self.act_limit * torch.tanh(out)  # float32: the output layer's


CRITIC_INITS = ("authors", "linear")


def ensemble_affine(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x (E, B, in) @ weight (E, in, out) + bias (E, 1, out). With one output unit, as a critic's
    last layer, an elementwise product and sum: the batched product with one column runs a
    general matrix kernel for what is a matrix-vector product, 5x slower on an AMD EPYC Zen 5
    (2026-12-24), forward and backward (BENCHMARKS.md)."""
    if weight.shape[-1] == 1:
        return torch.linalg.vecdot(x, weight.mT).unsqueeze(-1) + bias
    return torch.baddbmm(bias, x, weight)


class EnsembleLinear(nn.Module):
    """N independent linear layers: weight (N, in, out), bias (N, 1, out).

    ``init="authors"`` (the A-SILfD authors' ensemble, ``algo/redq_td3/model.py``): weights
    ``nn.init.trunc_normal_(w, std=σ)`` with σ = 1 / (2√in) and torch's default cut-offs at ±2
    (absolute, not ±2σ: with σ ≤ 0.14 they never bite, so this is a plain normal), zero biases. ``init="linear"``:
    each member initialised like ``nn.Linear`` (Kaiming-uniform weights, biases uniform in
    ±1/√in), so that N = 2 reproduces TD3's two ordinary critics.
    """

    def __init__(self, in_features: int, out_features: int, ensemble_size: int, init: str = "authors",
                 output: bool = False):
        super().__init__()
        self.output = output  # float32 under bf16 autocast, as ``OutputLinear``
        if init not in CRITIC_INITS:
            raise ValueError(f"critic init {init!r} is not one of {CRITIC_INITS}")
        self.weight = nn.Parameter(torch.empty(ensemble_size, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(ensemble_size, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)
        if init == "authors":
            nn.init.trunc_normal_(self.weight, std=0.5 * bound)  # cut-offs ±2, as theirs
            nn.init.zeros_(self.bias)
            return
        for member in range(ensemble_size):
            # nn.Linear's init on the (out, in) layout, transposed into ours.
            w = torch.empty(out_features, in_features)
            nn.init.kaiming_uniform_(w, a=math.sqrt(5))
            with torch.no_grad():
                self.weight[member].copy_(w.T)
        nn.init.uniform_(self.bias, -bound, bound)

    def members(self, members: torch.Tensor | None = None,
                detach: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """The weight and bias of ``members`` (all if None), detached from autograd if asked."""
        weight, bias = self.weight, self.bias
        if members is not None:
            weight, bias = weight[members], bias[members]
        if detach:
            weight, bias = weight.detach(), bias.detach()
        return weight, bias

    def forward(
        self, x: torch.Tensor, members: torch.Tensor | None = None, detach: bool = False
    ) -> torch.Tensor:
        # x: (E, B, in) → (E, B, out), E = N or len(members)
        weight, bias = self.members(members, detach)
        if self.output and torch.is_autocast_enabled(x.device.type):
            with torch.autocast(x.device.type, enabled=False):
                return ensemble_affine(x.float(), weight, bias)
        return ensemble_affine(x, weight, bias)


class OneHiddenLayer(torch.autograd.Function):
    """E critics of one hidden layer, Q = relu(x W1 + b1) w2 + b2 with x = [s, a], and the
    backward in closed form.

    obs (B, s), act (B, a) are every critic's input; W1 (E, s + a, H), b1 (E, 1, H),
    w2 (E, H, 1), b2 (E, 1, 1); the output is (E, B). The output layer has one unit, so with
    g = ∂L/∂Q (E, B) and the ReLU mask M = 1[h > 0] (E, B, H) the gradient at the hidden layer,
    g ⊗ w2 ⊙ M, factors and is never written out:

        ∂L/∂W1 = w2ᵀ ⊙ ((x ⊙ g)ᵀ M)     ∂L/∂b1 = w2ᵀ ⊙ (gᵀ M)     (one batched product: x with a 1 column)
        ∂L/∂w2 = hᵀ g                   ∂L/∂b2 = Σ_B g
        ∂L/∂x  = Σ_E g ⊙ ((W1 ⊙ w2ᵀ) Mᵀ)ᵀ,  only the rows of x that need it (the actor's: a)

    Autograd writes g ⊗ w2 out, masks it (ReLU's backward) and multiplies it: two more passes
    over the (E, B, H) activations, 2.6 MB each for ten critics at H = 256, which is where the
    update's time goes. ∂L/∂x is taken transposed, with the small dimension as the product's
    rows, which ran 1.6x faster than the plain orientation on an AMD EPYC Zen 5 (2026-12-24).
    The gradients agree with autograd's to float32 rounding (tests/test_networks.py). Float32
    only: under bf16 autocast the layers run at different precisions and the plain path runs.
    """

    @staticmethod
    def forward(ctx, obs: torch.Tensor, act: torch.Tensor, w1: torch.Tensor, b1: torch.Tensor,
                w2: torch.Tensor, b2: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], dim=-1)
        h = torch.baddbmm(b1, x.expand(len(w1), *x.shape), w1).relu_()
        ctx.save_for_backward(x, w1, w2, h)
        ctx.obs_dim = obs.shape[-1]
        return ensemble_affine(h, w2, b2).squeeze(-1)

    @staticmethod
    @torch.autograd.function.once_differentiable  # no second derivatives: an error, not silently wrong
    def backward(ctx, g: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, w1, w2, h = ctx.saved_tensors
        mask = torch.sign(h)  # h = relu(·) ≥ 0: 1 where the ReLU passed, 0 where it cut
        wants_obs, wants_act, wants_w1, wants_b1, wants_w2, wants_b2 = ctx.needs_input_grad
        g_obs = g_act = g_w1 = g_b1 = g_w2 = g_b2 = None
        if wants_w1 or wants_b1:
            x1 = torch.cat([x, x.new_ones(len(x), 1)], dim=1)  # (B, in + 1): the bias's row too
            both = torch.bmm((x1 * g.unsqueeze(-1)).mT, mask) * w2.mT
            g_w1, g_b1 = both[:, :-1], both[:, -1:]
        if wants_w2:
            g_w2 = (h * g.unsqueeze(-1)).sum(dim=1).unsqueeze(-1)  # hᵀ g, not a one-column product
        if wants_b2:
            g_b2 = g.sum(dim=1).view(-1, 1, 1)
        if wants_obs or wants_act:
            first = 0 if wants_obs else ctx.obs_dim
            last = x.shape[-1] if wants_act else ctx.obs_dim
            g_x = (torch.bmm(w1[:, first:last] * w2.mT, mask.mT) * g.unsqueeze(1)).sum(dim=0).T
            g_obs = g_x[:, :ctx.obs_dim] if wants_obs else None
            g_act = g_x[:, ctx.obs_dim - first:] if wants_act else None
        return g_obs, g_act, g_w1, g_b1, g_w2, g_b2


class CriticEnsemble(nn.Module):
    """N critics Q_i(s, a), i = 1..N, evaluated together.

    ``forward(obs, act)`` returns (N, B). With ``members`` (a 1-D index tensor) only those
    critics are evaluated, returning (len(members), B). With ``detach_params`` the critics'
    parameters receive no gradient while the input still does: the actor update needs
    ∂Q/∂a but must not spend time on ∂Q/∂φ.
    """

    def __init__(
        self, obs_dim: int, act_dim: int, hidden: Sequence[int], ensemble_size: int, init: str = "authors"
    ):
        super().__init__()
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.layers = nn.ModuleList(
            EnsembleLinear(i, o, ensemble_size, init, output=k == len(sizes) - 2)
            for k, (i, o) in enumerate(zip(sizes[:-1], sizes[1:]))
        )
        self.ensemble_size = ensemble_size

    def forward(
        self,
        obs: torch.Tensor,
        act: torch.Tensor,
        members: torch.Tensor | None = None,
        detach_params: bool = False,
    ) -> torch.Tensor:
        if len(self.layers) == 2 and not torch.is_autocast_enabled(obs.device.type):
            hidden, output = (layer.members(members, detach_params) for layer in self.layers)
            return OneHiddenLayer.apply(obs, act, *hidden, *output)  # the backward in closed form
        return self.layer_by_layer(obs, act, members, detach_params)

    def layer_by_layer(self, obs: torch.Tensor, act: torch.Tensor, members: torch.Tensor | None = None,
                       detach_params: bool = False) -> torch.Tensor:
        """``forward`` through each layer in turn, differentiated by autograd (any depth, bf16)."""
        count = self.ensemble_size if members is None else len(members)
        x = torch.cat([obs, act], dim=-1)  # (B, obs_dim + act_dim)
        x = x.unsqueeze(0).expand(count, *x.shape)  # (E, B, in)
        for i, layer in enumerate(self.layers):
            x = layer(x, members, detach_params)
            if i < len(self.layers) - 1:
                x = torch.relu(x)
        return x.squeeze(-1)  # (E, B), float32 also under bf16 autocast (the output layer's)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging: θ' ← τ θ + (1 − τ) θ'."""
    for t, s in zip(target.parameters(), source.parameters()):
        t.lerp_(s, tau)
