"""The critic ensemble's fast paths compute what the plain layers compute: the one-hidden-layer
ensemble's closed-form backward (``OneHiddenLayer``) and the one-unit output layer as a product and
sum (``ensemble_affine``)."""

from __future__ import annotations

import pytest
import torch

from algorithms.networks import CriticEnsemble, ensemble_affine

EPS = torch.finfo(torch.float32).eps
E, B, OBS, ACT, H = 10, 64, 11, 3, 32


def plain_q(critics: CriticEnsemble, obs, act, members=None, detach=False) -> torch.Tensor:
    """The layers one after another, each through autograd (no closed-form backward)."""
    return critics.layer_by_layer(obs, act, members, detach)


def setup(seed: int = 0):
    torch.manual_seed(seed)
    critics = CriticEnsemble(OBS, ACT, [H], E, init="linear")
    obs, act = torch.randn(B, OBS), torch.randn(B, ACT).clamp(-1, 1)
    upstream = torch.randn(E, B)  # ∂L/∂Q, the same for both paths
    return critics, obs, act, upstream


def rounding_bound(critics: CriticEnsemble, obs, act, upstream) -> dict[str, torch.Tensor]:
    """Per element, the sum of the absolute terms each gradient adds up (in float64), times the
    number of roundings on the longest path through it and float32's ε: the most two correct float32
    evaluations of it, in whatever order, can differ by."""
    x = torch.cat([obs, act], dim=-1).double()
    w1, b1 = (p.detach().double() for p in (critics.layers[0].weight, critics.layers[0].bias))
    w2 = critics.layers[1].weight.detach().double()
    h = torch.relu(torch.baddbmm(b1, x.expand(E, *x.shape), w1))  # (E, B, H), ≥ 0
    mask = (h > 0).double()
    g, ax, aw1, aw2 = upstream.double().abs(), x.abs(), w1.abs(), w2.abs()
    terms = {
        "w1": torch.einsum("bi,eb,ebj,ej->eij", ax, g, mask, aw2[..., 0]),
        "b1": torch.einsum("eb,ebj,ej->ej", g, mask, aw2[..., 0]).unsqueeze(1),
        "w2": torch.einsum("ebj,eb->ej", h, g).unsqueeze(-1),
        "b2": g.sum(dim=1).view(E, 1, 1),
        "x": torch.einsum("eb,ebj,eij,ej->bi", g, mask, aw1, aw2[..., 0]),
    }
    roundings = B + H + E + OBS + ACT + 4
    return {name: 2 * roundings * EPS * t for name, t in terms.items()}


def gradients(q_fn, critics, obs, act, upstream, wants_params: bool, wants: str) -> dict[str, torch.Tensor]:
    obs, act = obs.clone().requires_grad_("obs" in wants), act.clone().requires_grad_("act" in wants)
    q = q_fn(critics, obs, act, detach=not wants_params)
    inputs = [t for t in (obs, act) if t.requires_grad]
    params = list(critics.parameters()) if wants_params else []
    grads = torch.autograd.grad((q * upstream).sum(), [*params, *inputs])
    names = (["w1", "b1", "w2", "b2"] if wants_params else []) + [n for n in ("obs", "act") if n in wants]
    return dict(zip(names, grads))


def fused_q(critics, obs, act, members=None, detach=False):
    return critics(obs, act, members, detach_params=detach)


@pytest.mark.parametrize("wants_params, wants", [(True, ""), (False, "act"), (False, "obs"), (False, "obs+act"),
                                                 (True, "act")])
def test_the_closed_form_backward_gives_autograds_gradients_to_float32_rounding(wants_params, wants):
    # The critic update (parameters), the actor update (the action only), and any mix.
    critics, obs, act, upstream = setup()
    got = gradients(fused_q, critics, obs, act, upstream, wants_params, wants)
    expected = gradients(plain_q, critics, obs, act, upstream, wants_params, wants)
    bound = rounding_bound(critics, obs, act, upstream)
    assert got.keys() == expected.keys() and got
    for name in got:
        tol = bound["x"][:, :OBS] if name == "obs" else bound["x"][:, OBS:] if name == "act" else bound[name]
        assert got[name].shape == expected[name].shape, name
        assert ((got[name] - expected[name]).abs() <= tol).all(), (name, (got[name] - expected[name]).abs().max())
        assert got[name].abs().max() > 100 * tol.max(), name  # the bound is far below the values it checks


def test_the_fast_forward_is_the_plain_forward_bit_for_bit_also_on_a_subset_of_members():
    critics, obs, act, _ = setup(1)
    members = torch.tensor([7, 2])
    q = critics(obs, act)
    assert type(q.grad_fn).__name__ == "OneHiddenLayerBackward"  # the closed form is what runs
    assert torch.equal(q, plain_q(critics, obs, act))
    assert torch.equal(critics(obs, act, members), plain_q(critics, obs, act, members))


def test_bf16_autocast_and_deeper_critics_take_the_plain_layers():
    critics, obs, act, _ = setup(2)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        q = critics(obs, act)
    assert type(q.grad_fn).__name__ != "OneHiddenLayerBackward" and q.dtype == torch.float32
    deep = CriticEnsemble(OBS, ACT, [H, H], E)
    assert type(deep(obs, act).grad_fn).__name__ != "OneHiddenLayerBackward"


def test_a_one_unit_output_layer_as_product_and_sum_matches_the_batched_product():
    torch.manual_seed(3)
    x, weight, bias = torch.randn(E, B, H), torch.randn(E, H, 1), torch.randn(E, 1, 1)
    terms = (x.double().abs() * weight.double().abs().mT).sum(-1, keepdim=True) + bias.double().abs()
    diff = (ensemble_affine(x, weight, bias) - torch.baddbmm(bias, x, weight)).abs()
    assert ensemble_affine(x, weight, bias).shape == (E, B, 1)
    assert (diff <= 2 * (H + 1) * EPS * terms).all()


def test_a_subset_of_members_gets_autograds_gradients_too():
    # TD3's actor reads the first critic only (members [0], parameters detached); the REDQ target
    # draws M of N, repeats allowed by the index.
    critics, obs, act, _ = setup(4)
    for members, detach in ((torch.tensor([0]), True), (torch.tensor([7, 2, 2]), False)):
        upstream = torch.randn(len(members), B)
        grads = []
        for q_fn in (fused_q, plain_q):
            a = act.clone().requires_grad_()
            q = q_fn(critics, obs, a, members, detach)
            params = [] if detach else list(critics.parameters())
            grads.append(torch.autograd.grad((q * upstream).sum(), [*params, a]))
        for got, expected in zip(*grads):
            scale = expected.abs().max()
            assert (got - expected).abs().max() <= 2 * (B + H + E) * EPS * scale * len(members)


def test_second_derivatives_through_the_closed_form_are_refused_not_wrong():
    critics, obs, act, _ = setup(5)
    a = act.clone().requires_grad_()
    (g,) = torch.autograd.grad(critics(obs, a).sum(), a, create_graph=True)
    with pytest.raises(RuntimeError, match="does not require grad|differentiate twice"):
        torch.autograd.grad(g.sum(), a)
