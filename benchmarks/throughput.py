"""Throughput of the training step, against the machine's compute floor.

    python benchmarks/throughput.py [--threads 2] [--steps 600] [--repeats 3] [--algos all]
                                    [--precisions fp32,bf16] [--matmul-size 2048]

Prints, from one run:

1. the float32 (and bfloat16) matmul rate (GFLOP/s), the compute floor;
2. updates/s of one 10-critic ensemble update (batch 256: forward, backward, Adam) with our
   vectorized ``CriticEnsemble`` and with a straightforward Python loop over ten ``nn.Sequential``
   critics, for two hidden layers of 256 (the default) and one (the paper's text);
3. environment steps/s of the online training step (act, env step, store, update) on Hopper-v5
   for A-SILfD at the default and paper-text networks and for every other registered algorithm
   at its defaults, measured after the random start steps so that every step trains;
   A-SILfD's is set against the floor its FLOPs imply (the FLOP model covers the TD3-style
   update; AWAC's and IQL's rows leave those columns blank); each precision of ``--precisions``
   is one row (bf16: the trainer's ``--precision bf16``, against the bfloat16 matmul floor).

Each figure is the median of ``--repeats`` timings.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

import numpy as np
import torch
from torch import nn

from algorithms import off_policy
from algorithms.networks import CriticEnsemble, mlp
from algorithms.precision import PRECISIONS
from harness.core.tasks import get_task
from harness.demos import load_demos
from harness.demos.errors import MissingDemos
from harness.trial.probe import random_demos, warm_online_loop
from harness.trial.registry import ALGORITHMS

OBS, ACT, BATCH, N = 11, 3, 256, 10  # Hopper-v5


def median_rate(fn, count: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(count):
            fn()
        rates.append(count / (time.perf_counter() - start))
    return statistics.median(rates)


def matmul_gflops(repeats: int, device: torch.device, dtype: torch.dtype = torch.float32, size: int = 2048) -> float:
    a = torch.randn(size, size, dtype=dtype, device=device)
    a @ a

    def product() -> None:
        a @ a
        if device.type == "cuda":
            torch.cuda.synchronize()

    rate = median_rate(product, 10, repeats)
    return rate * 2 * size**3 / 1e9


class LoopEnsemble(nn.Module):
    """The straightforward alternative: N separate critics, evaluated one after another."""

    def __init__(self, hidden):
        super().__init__()
        self.critics = nn.ModuleList(mlp([OBS + ACT, *hidden, 1]) for _ in range(N))

    def forward(self, obs, act):
        x = torch.cat([obs, act], -1)
        return torch.stack([q(x).squeeze(-1) for q in self.critics])


def ensemble_update_rate(module: nn.Module, repeats: int) -> float:
    opt = torch.optim.Adam(module.parameters(), lr=1e-3)
    obs, act, y = torch.randn(BATCH, OBS), torch.randn(BATCH, ACT), torch.randn(BATCH)

    def step():
        loss = ((module(obs, act) - y) ** 2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for _ in range(5):
        step()
    return median_rate(step, 50, repeats)


def flops_per_step(hidden, n_critics: int, m: int, policy_delay: int, batch: int = BATCH) -> float:
    """Dense-layer FLOPs of one training step on a mini-batch of ``batch``."""
    def mlp_macs(sizes):
        return sum(i * o for i, o in zip(sizes[:-1], sizes[1:]))
    critic = mlp_macs([OBS + ACT, *hidden, 1])
    actor = mlp_macs([OBS, *hidden, ACT])
    macs = 3 * n_critics * critic  # critic forward + backward (input and weight grads)
    macs += m * critic + actor  # target: M target critics and the target actor
    # Actor update: N critics forward and backward (input grads only), actor fwd + bwd.
    macs += (2 * n_critics * critic + 3 * actor) / policy_delay
    return 2 * batch * macs


def env_steps_rate(algo_name: str, overrides: dict, steps: int, repeats: int, threads: int,
                   precision: str, device: torch.device) -> float:
    torch.set_num_threads(threads)
    torch.set_flush_denormal(True)  # as the trainer does
    task = get_task("Hopper-v5")
    params = ALGORITHMS[algo_name].make_config(task, overrides)
    try:
        demos = load_demos("expert", task)
    except MissingDemos:  # the step's speed does not depend on what the demos hold
        demos = random_demos(task.env_id)
    rates = []
    for repeat in range(repeats):
        loop = warm_online_loop(algo_name, task.env_id, params, demos, repeat, precision, device, start_steps=300)
        rates.append(median_rate(loop.step, steps, 1))
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    parser.add_argument("--networks", default="default,paper",
                        help="A-SILfD's networks to time: default (2×256) and/or paper (1×256)")
    parser.add_argument("--no-ensemble", action="store_true", help="skip the ensemble-vs-loop table")
    parser.add_argument("--steps", type=int, default=600, help="timed env steps per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--matmul-size", type=int, default=2048,
                        help="side of the square product that measures the floor (smaller where bf16 is emulated)")
    parser.add_argument("--algos", default="all", help="comma-separated, or 'all'")
    parser.add_argument("--precisions", default="fp32", help=f"comma-separated, of {', '.join(PRECISIONS)}")
    parser.add_argument("--host-replay", action="store_true",
                        help="on a GPU, gather batches on the host and copy them over (the path before the "
                        "device mirror) instead of drawing them on the GPU")
    args = parser.parse_args()
    if args.host_replay:
        off_policy.DEVICE_REPLAY = ()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    np.random.seed(0)

    precisions = args.precisions.split(",")
    device = torch.device(args.device)
    floors = {"fp32": matmul_gflops(args.repeats, device, size=args.matmul_size)}
    if "bf16" in precisions:
        floors["bf16"] = matmul_gflops(args.repeats, device, torch.bfloat16, args.matmul_size)
    print(f"torch {torch.__version__}, {device}, {args.threads} threads, median of {args.repeats}")
    for precision, rate in floors.items():
        print(f"{precision} {args.matmul_size}² matmul: {rate:.1f} GFLOP/s")
    print()

    if not args.no_ensemble:
        print("| critic ensemble update (N=10, batch 256) | vectorized upd/s | loop upd/s | ratio |")
        print("|---|---|---|---|")
        for hidden in ((256, 256), (256,)):
            vec = ensemble_update_rate(CriticEnsemble(OBS, ACT, hidden, N), args.repeats)
            loop = ensemble_update_rate(LoopEnsemble(hidden), args.repeats)
            print(f"| hidden {hidden} | {vec:.0f} | {loop:.0f} | {vec / loop:.2f}× |")

    print("\n| algorithm (Hopper-v5) | network | precision | env steps/s | GFLOP/step | floor steps/s | of floor |")
    print("|---|---|---|---|---|---|---|")
    networks = {"default": ("asilfd", {}, "2×256 (default)"),
                "paper": ("asilfd", {"hidden": (256,)}, "1×256 (paper text)")}
    runs = [networks[n] for n in args.networks.split(",") if n]
    names = list(ALGORITHMS) if args.algos == "all" else args.algos.split(",")
    runs += [(name, {}, "default") for name in names if name != "asilfd"]
    for (name, overrides, label), precision in itertools.product(runs, precisions):
        rate = env_steps_rate(name, overrides, args.steps, args.repeats, args.threads, precision, device)
        cfg = ALGORITHMS[name].make_config(get_task("Hopper-v5"), overrides)
        if not hasattr(cfg, "policy_delay"):  # the FLOP model is the TD3-style update's only
            print(f"| {name} | {label} | {precision} | {rate:.1f} | — | — | — |", flush=True)
            continue
        flops = flops_per_step(cfg.hidden, cfg.num_critics, cfg.num_target_critics, cfg.policy_delay, cfg.batch_size)
        gflop = flops * cfg.utd / 1e9
        ideal = floors[precision] / gflop
        print(f"| {name} | {label} | {precision} | {rate:.1f} | {gflop:.2f} | {ideal:.0f} | {rate / ideal:.0%} |",
              flush=True)


if __name__ == "__main__":
    main()
