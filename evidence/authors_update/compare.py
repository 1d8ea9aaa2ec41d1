"""Our A-SILfD update against the authors' on the same weights, batches and random draws.

Both update rules start from one set of weights (a seeded numpy generator, so anyone can
rebuild them), take the same four mini-batches (B = 256 random transitions, about 5% of them
terminal), and draw the same target-policy noise and the same random target critics
(ours draws them from ``torch.randn`` / ``torch.randperm``, theirs from ``torch.randn_like`` /
``np.random.permutation``; both are replaced here by the same fixed arrays). Four updates make
four critic steps and two actor + target steps (policy delay 2), at λ = 0.9 (ours: 5000 env
steps into the schedule). What comes out is a handful of numbers: the critic loss of each
update, and the outputs of the actor, the target actor, the critics and the target critics on
eight probe inputs.

    python evidence/authors_update/compare.py                       # ours only: print the numbers
    python evidence/authors_update/compare.py --authors PATH        # also theirs, and the difference
    python evidence/authors_update/compare.py --authors PATH --write  # store theirs as the fixture

PATH is a checkout of github.com/ccclll777/A-SILfD (read at e731187: ``algo/redq_td3``). Only
their update code is imported (not their environments or data). ``fixture.json`` beside this
file holds their numbers; ``tests/test_authors_update.py`` checks ours against it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from unittest import mock

import numpy as np
import torch

OBS_DIM, ACT_DIM, HIDDEN, N_CRITICS, BATCH = 11, 3, 256, 10, 256  # Hopper's shapes, their config
UPDATES, LAMBDA, PROBES = 4, 0.9, 8
FIXTURE = Path(__file__).with_name("fixture.json")


def build_inputs() -> dict:
    """Weights, batches, noise and permutations, from seeded numpy generators only."""
    rng = np.random.RandomState(2023)

    def uniform(shape: tuple[int, ...], fan_in: int) -> np.ndarray:  # nn.Linear's range
        bound = 1.0 / np.sqrt(fan_in)
        return rng.uniform(-bound, bound, shape).astype(np.float32)

    actor = {}  # our layout: net.{0,2,4}.weight (out, in), .bias (out,)
    sizes = [OBS_DIM, HIDDEN, HIDDEN, ACT_DIM]
    for k, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        actor[f"net.{2 * k}.weight"] = uniform((fan_out, fan_in), fan_in)
        actor[f"net.{2 * k}.bias"] = uniform((fan_out,), fan_in)
    critics = {}  # layers.k.weight (N, in, out), .bias (N, 1, out): the same layout as theirs
    sizes = [OBS_DIM + ACT_DIM, HIDDEN, HIDDEN, 1]
    for k, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        std = 1.0 / (2.0 * np.sqrt(fan_in))
        critics[f"layers.{k}.weight"] = (std * rng.standard_normal((N_CRITICS, fan_in, fan_out))).astype(np.float32)
        critics[f"layers.{k}.bias"] = (0.1 * rng.standard_normal((N_CRITICS, 1, fan_out))).astype(np.float32)
    batches = []
    for _ in range(UPDATES):
        batches.append({
            "obs": rng.standard_normal((BATCH, OBS_DIM)).astype(np.float32),
            "actions": rng.uniform(-1, 1, (BATCH, ACT_DIM)).astype(np.float32),
            "rewards": rng.uniform(-1, 4, BATCH).astype(np.float32),
            "next_obs": rng.standard_normal((BATCH, OBS_DIM)).astype(np.float32),
            "terminals": (rng.uniform(size=BATCH) < 0.05).astype(np.float32),
        })
    noise = [rng.standard_normal((BATCH, ACT_DIM)).astype(np.float32) for _ in range(UPDATES)]
    perms = [rng.permutation(N_CRITICS) for _ in range(UPDATES)]
    probe_obs = rng.standard_normal((PROBES, OBS_DIM)).astype(np.float32)
    probe_actions = rng.uniform(-1, 1, (PROBES, ACT_DIM)).astype(np.float32)
    return {"actor": actor, "critics": critics, "batches": batches, "noise": noise, "perms": perms,
            "probe_obs": probe_obs, "probe_actions": probe_actions}


def _fixed_draws(inputs: dict):
    """Iterators that hand out each update's noise and permutation in turn."""
    return iter(inputs["noise"]), iter(inputs["perms"])


def _outputs(critic_losses: list[float], actor, actor_target, critic_fn, critic_target_fn, inputs) -> dict:
    obs = torch.as_tensor(inputs["probe_obs"])
    act = torch.as_tensor(inputs["probe_actions"])
    with torch.no_grad():
        return {
            "critic_losses": critic_losses,
            "actor": actor(obs).tolist(),
            "actor_target": actor_target(obs).tolist(),
            "critics": critic_fn(obs, act).tolist(),  # (N, PROBES)
            "critics_target": critic_target_fn(obs, act).tolist(),
        }


def run_ours(inputs: dict) -> dict:
    """Our ``ASILfD.train_step`` four times, from the shared weights."""
    from algorithms.asilfd import ASILfD, ASILfDConfig
    from algorithms.base import Batch

    torch.set_num_threads(1)
    agent = ASILfD(OBS_DIM, ACT_DIM, 1.0, ASILfDConfig(), seed=0)
    agent.env_steps = 5000  # λ = 1 − 0.02 · 5 = 0.9
    assert abs(agent.lam - LAMBDA) < 1e-12, agent.lam

    def state(weights: dict) -> dict:
        return {k: torch.as_tensor(v) for k, v in weights.items()}

    for module in (agent.actor, agent.actor_target):
        module.load_state_dict(state(inputs["actor"]))
    for module in (agent.critics, agent.critics_target):
        module.load_state_dict(state(inputs["critics"]))
    noise, perms = _fixed_draws(inputs)
    real_randn = torch.randn

    def randn(*args, **kwargs):  # the target-policy noise: the shared draw, N(0, 1)
        if kwargs.get("generator") is agent.torch_rng:
            return torch.as_tensor(next(noise))
        return real_randn(*args, **kwargs)

    def randperm(n, **kwargs):
        return torch.as_tensor(next(perms))

    losses = []
    with mock.patch.object(torch, "randn", randn), mock.patch.object(torch, "randperm", randperm):
        for b in inputs["batches"]:
            metrics = agent.train_step(Batch(**{k: torch.as_tensor(v) for k, v in b.items()}))
            losses.append(float(metrics["losses/critic"]))
    assert agent.critic_updates == UPDATES
    return _outputs(losses, agent.actor, agent.actor_target, agent.critics, agent.critics_target, inputs)


def run_theirs(inputs: dict, authors: Path) -> dict:
    """Their ``REDQTD3.learn`` (``loss_mode='bc_loss'``, as ``trainer/asilfd.py`` calls it)."""
    import copy

    sys.path.insert(0, str(authors))
    from algo.redq_td3.model import Critic
    from algo.redq_td3.redq_td3 import REDQTD3

    torch.set_num_threads(1)

    class Box:  # the only thing they read from the action space
        high = np.ones(ACT_DIM, np.float32)

    agent = REDQTD3(OBS_DIM, ACT_DIM, HIDDEN, Box(), lamba=LAMBDA, actor_lr=1e-3, critic_lr=1e-3,
                    num_nets=N_CRITICS)  # their trainer/base.py: td3 lr 1e-3, pretrain left True
    names = {"net.0": "linear1", "net.2": "linear2", "net.4": "output"}
    actor_state = {}
    for key, value in inputs["actor"].items():
        layer, field = key.rsplit(".", 1)
        actor_state[f"{names[layer]}.{field}"] = torch.as_tensor(value)
    agent.actor.load_state_dict(actor_state)
    agent.actor_target.load_state_dict(actor_state)
    critic = Critic(OBS_DIM, ACT_DIM, HIDDEN, num_nets=N_CRITICS)
    critic.load_state_dict({
        f"critic.{2 * int(key.split('.')[1])}.{key.rsplit('.', 1)[1]}": torch.as_tensor(value)
        for key, value in inputs["critics"].items()
    })
    critic_target = copy.deepcopy(critic)
    critic_optimizer = torch.optim.Adam(critic.parameters(), lr=1e-3)
    noise, perms = _fixed_draws(inputs)
    losses = []
    with mock.patch.object(torch, "randn_like", lambda x: torch.as_tensor(next(noise))), \
            mock.patch.object(np.random, "permutation", lambda n: next(perms)):
        for b in inputs["batches"]:
            batch_list = {"state_list": b["obs"], "next_state_list": b["next_obs"], "action_list": b["actions"],
                          "reward_list": b["rewards"], "done_list": b["terminals"]}
            losses.append(float(agent.learn(batch_list, critic, critic_target, critic_optimizer,
                                            loss_mode="bc_loss")["critic_loss"]))

    def q(module):
        return lambda obs, act: module(obs, act).squeeze(-1)

    return _outputs(losses, agent.actor, agent.actor_target, q(critic), q(critic_target), inputs)


def largest_differences(ours: dict, theirs: dict) -> dict[str, tuple[float, float]]:
    """Per output: the largest absolute difference and the largest |value| (for scale)."""
    table = {}
    for key in ours:
        a, b = np.asarray(ours[key], np.float64), np.asarray(theirs[key], np.float64)
        table[key] = (float(np.abs(a - b).max()), float(np.abs(b).max()))
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--authors", type=Path, help="a checkout of ccclll777/A-SILfD")
    parser.add_argument("--write", action="store_true", help=f"store their numbers in {FIXTURE.name}")
    args = parser.parse_args()
    inputs = build_inputs()
    ours = run_ours(inputs)
    print("ours: critic losses", [f"{x:.6f}" for x in ours["critic_losses"]])
    if args.authors is None:
        return
    theirs = run_theirs(inputs, args.authors)
    print("theirs: critic losses", [f"{x:.6f}" for x in theirs["critic_losses"]])
    print(f"{'output':<16}{'max |ours - theirs|':>22}{'max |theirs|':>16}")
    for key, (diff, scale) in largest_differences(ours, theirs).items():
        print(f"{key:<16}{diff:>22.3e}{scale:>16.4f}")
    if args.write:
        provenance = ("ccclll777/A-SILfD e731187, algo/redq_td3 REDQTD3.learn(loss_mode='bc_loss'), "
                      f"torch {torch.__version__}, CPU, 1 thread; inputs: compare.build_inputs()")
        FIXTURE.write_text(json.dumps({"provenance": provenance, **theirs}, indent=1) + "\n")
        print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
