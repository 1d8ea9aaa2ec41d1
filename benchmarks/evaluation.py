"""One evaluation, its episodes played one at a time against all together.

    python benchmarks/evaluation.py [--task HalfCheetah-v5] [--config paper_text|default]
                                    [--episodes 10] [--repeats 3] [--threads 1]

Times ``--episodes`` deterministic episodes of a fresh A-SILfD policy (HalfCheetah-v5 never
terminates, so every episode lasts its full 1000 steps: the upper end of an evaluation's cost),
played one at a time with one policy call per observation (``run_episode`` and
``Algorithm.act``, as the trainer evaluated before it played them together) and together with one
batched call per step (``run_episodes`` and ``Algorithm.evaluation_actions``, as the trainer
does now). The two alternate in one process; prints a Markdown table of each repeat (time per
episode step: the evaluation's time over its episodes' steps) and the median ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from trial_time import CONFIGS  # benchmarks/ is on the path when this runs as a script

from harness.core.provenance import cpu_name
from harness.core.tasks import get_task
from harness.trial.envs import make_env, run_episode, run_episodes
from harness.trial.registry import get_algo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="HalfCheetah-v5")
    parser.add_argument("--config", choices=list(CONFIGS), default="paper_text")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    task, entry = get_task(args.task), get_algo("asilfd")
    algo = entry.cls(task.obs_dim, task.act_dim, 1.0, entry.make_config(task, CONFIGS[args.config]), seed=0)
    envs = [make_env(task) for _ in range(args.episodes)]
    seeds = list(range(args.episodes))

    def policy(obs):
        return algo.act(obs, explore=False)

    def one_at_a_time() -> int:
        return sum(run_episode(envs[0], policy, seed)[1] for seed in seeds)

    def together() -> None:
        run_episodes(envs, algo.evaluation_actions, seeds)

    rows = []  # (repeat, seconds one at a time, seconds together, episode steps)
    for repeat in range(1, args.repeats + 1):
        start = time.perf_counter()
        steps = one_at_a_time()  # the same episodes either way: their steps are counted here
        alone = time.perf_counter() - start
        start = time.perf_counter()
        together()
        rows.append((repeat, alone, time.perf_counter() - start, steps))
    print(f"CPU: {cpu_name()}; torch {torch.__version__}, {args.threads} thread(s); {args.task}, {args.config}, "
          f"{args.episodes} episodes per evaluation\n")
    print("| repeat | one at a time s | ms per episode step | together s | ms per episode step | ratio |")
    print("|---|---|---|---|---|---|")
    for repeat, alone, joint, steps in rows:
        print(f"| {repeat} | {alone:.2f} | {1000 * alone / steps:.3f} | {joint:.2f} | "
              f"{1000 * joint / steps:.3f} | {alone / joint:.2f} |")
    ratio = statistics.median(alone / joint for _, alone, joint, _ in rows)
    print(f"\nmedian: together is {ratio:.2f}x as fast as one at a time")


if __name__ == "__main__":
    main()
