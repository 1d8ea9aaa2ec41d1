"""Does ``torch.compile`` (inductor, CPU) of the critic loss pay for its compile time?

    python benchmarks/compile.py [--threads 1] [--steps 200]

Times the default A-SILfD online step (Hopper-v5, float32) eagerly, then with
``ActorCritic.critic_loss`` (target + ensemble forward + loss; backward through AOTAutograd)
compiled, alternating compiled and eager segments in one process so that the ratio is from one
run. Prints the compile time and env steps/s of each segment.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import torch

from harness.envs import make_env
from harness.probe import OnlineLoop, random_demos, timed_rate
from harness.registry import get_algo
from harness.tasks import get_task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=200, help="env steps per timed segment")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    task, entry = get_task("Hopper-v5"), get_algo("asilfd")
    cfg = replace(entry.make_config(task, {}), start_steps=300)
    algo = entry.cls(task.obs_dim, task.act_dim, 1.0, cfg, seed=0)
    algo.pretrain(random_demos("Hopper-v5"))
    loop = OnlineLoop(algo, make_env(task), 0, "fp32", torch.device("cpu"))
    for _ in range(350):  # past the random start steps
        loop.step()
    eager_loss = algo.critic_loss
    compiled_loss = torch.compile(eager_loss, dynamic=False)
    eager_first = timed_rate(loop.step, args.steps)
    algo.critic_loss = compiled_loss
    start = time.perf_counter()
    for _ in range(3):
        loop.step()
    compile_s = time.perf_counter() - start
    rows = []
    for _ in range(2):
        algo.critic_loss = compiled_loss
        rows.append(("compiled", timed_rate(loop.step, args.steps)))
        algo.critic_loss = eager_loss
        rows.append(("eager", timed_rate(loop.step, args.steps)))
    print(f"torch {torch.__version__}, {args.threads} threads; compile + 3 steps: {compile_s:.1f} s; "
          f"eager before: {eager_first:.1f} env steps/s\n")
    print("| segment | critic loss | env steps/s |\n|---|---|---|")
    for i, (kind, rate) in enumerate(rows, 1):
        print(f"| {i} | {kind} | {rate:.1f} |")


if __name__ == "__main__":
    main()
