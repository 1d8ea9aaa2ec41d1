"""Where one trial's wall time goes: start-up, acting, updates, evaluation, checkpoints.

    python benchmarks/trial_time.py [--config paper_text|default] [--task Hopper-v5] [--steps 6000]
                                    [--precision fp32] [--threads 1] [--concurrent 2]
                                    [--eval-every 2000] [--eval-episodes 10] [--checkpoint-every 2000]

Runs a real ``harness`` trial (the ``Trainer`` a sweep's worker runs, expert demonstrations, a
fresh run directory) and times each part of it by wrapping the trainer's own methods, so the
split adds up to the trial's wall time. ``--concurrent N`` starts N such trials at once in
separate processes, each at ``--threads`` threads, as a sweep with ``resources: {cpu: 1}`` runs
them, and adds their env steps/s (evaluation, start-up and checkpoints included) into the total
that decides how long a grid takes. Prints a Markdown table: one row per trial, then the total.

Evaluation is ``--eval-episodes`` episodes every ``--eval-every`` steps: its share grows as the
policy learns to stay alive (an episode runs to 1000 steps), so a short benchmark from a fresh
policy shows its lower end. The last two columns give the upper: the measured cost of one
evaluation step, and evaluation's share of the trial if every evaluation episode lasted 1000 steps.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

PAPER_TEXT = {"hidden": [256], "policy_loss": "raw", "be_policy": "best_k", "start_steps": 0,
              "policy_delay": 1, "lambda_schedule": "linear"}
CONFIGS = {"default": {}, "paper_text": PAPER_TEXT}
PARTS = ("start-up", "act + env", "store", "update", "evaluation", "checkpoint")


def timed(owner: object, name: str, part: str, seconds: dict[str, float]) -> None:
    """Wrap ``owner.name`` so that its calls add their wall time to ``seconds[part]``."""
    method = getattr(owner, name)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            seconds[part] += time.perf_counter() - start

    setattr(owner, name, wrapper)


def count_steps(env) -> list[int]:
    """A one-element list that counts ``env.step`` calls."""
    counter = [0]
    step = env.step

    def counted(action):
        counter[0] += 1
        return step(action)

    env.step = counted
    return counter


def one_trial(args: argparse.Namespace, seed: int) -> dict[str, float]:
    from harness.trial.config import RunConfig
    from harness.trial.trainer import Trainer

    seconds: dict[str, float] = defaultdict(float)
    start = time.perf_counter()
    run = RunConfig(algo="asilfd", task=args.task, demos="expert", seed=seed, steps=args.steps,
                    eval_every=args.eval_every, eval_episodes=args.eval_episodes,
                    checkpoint_every=args.checkpoint_every, threads=args.threads, precision=args.precision)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer.create(run, CONFIGS[args.config], Path(tmp) / "run", progress=False)
        seconds["start-up"] = time.perf_counter() - start
        for name, part in (("act", "act + env"), ("store", "store"),
                           ("update", "update"), ("evaluate", "evaluation"), ("save_checkpoint", "checkpoint")):
            timed(trainer, name, part, seconds)
        eval_steps = [count_steps(env) for env in trainer.eval_envs]
        trainer.train()
    seconds["total"] = time.perf_counter() - start
    seconds["steps"] = trainer.step
    seconds["eval steps"] = sum(counter[0] for counter in eval_steps)
    return dict(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", choices=list(CONFIGS), default="paper_text")
    parser.add_argument("--task", default="Hopper-v5")
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--precision", default="fp32")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--concurrent", type=int, default=1, help="trials at once, one process each")
    parser.add_argument("--eval-every", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--checkpoint-every", type=int, default=10000)
    args = parser.parse_args()

    seeds = [10 * (k + 1) for k in range(args.concurrent)]
    start = time.perf_counter()
    # One process per trial, so that N trials run as a sweep's N workers do. A worker that raises
    # sends its exception back; one killed by a signal breaks the pool, and every trial not yet
    # answered then fails with BrokenProcessPool instead of being waited for.
    # Python 3.10 has no max_tasks_per_child: there N workers share the N trials, one each unless a
    # trial ends before another worker has started.
    fresh = {"max_tasks_per_child": 1} if sys.version_info >= (3, 11) else {}
    with ProcessPoolExecutor(max_workers=args.concurrent, mp_context=multiprocessing.get_context("spawn"),
                             **fresh) as pool:
        futures = {seed: pool.submit(one_trial, args, seed) for seed in seeds}
        results, failed = {}, {}
        for seed, future in futures.items():
            try:
                results[seed] = future.result()
            except BrokenProcessPool:
                # one dead worker ends every trial not yet answered, its own or another's
                failed[seed] = "a worker process died (killed by a signal or out of memory), ending this trial"
            except Exception as e:
                failed[seed] = f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - start
    if failed:
        sys.exit("\n".join(f"trial_time.py: the trial with seed {seed} failed: {error}"
                           for seed, error in sorted(failed.items())))

    import torch

    from harness.core.provenance import cpu_name
    print(f"CPU: {cpu_name()}; torch {torch.__version__}; {args.config}, {args.task}, {args.precision}, "
          f"{args.threads} thread(s) per trial, {args.concurrent} trial(s) at once, {args.steps} steps, "
          f"{args.eval_episodes} evaluation episodes every {args.eval_every}")
    print("| seed | " + " | ".join(f"{p} s (%)" for p in PARTS)
          + " | other s | total s | env steps/s | evaluation ms per step | evaluation % at 1000-step episodes |")
    print("|---|" + "---|" * (len(PARTS) + 5))
    for seed, s in sorted(results.items()):
        other = s["total"] - sum(s.get(p, 0.0) for p in PARTS)
        cells = [f"{s.get(p, 0.0):.1f} ({100 * s.get(p, 0.0) / s['total']:.0f})" for p in PARTS]
        per_step = s["evaluation"] / max(s["eval steps"], 1)
        # Every episode alive for 1000 steps: eval_episodes * 1000 evaluation steps per eval_every training steps.
        full = per_step * args.eval_episodes * 1000 * s["steps"] / args.eval_every
        training = s["total"] - s["evaluation"]
        print(f"| {seed} | " + " | ".join(cells) + f" | {other:.1f} | {s['total']:.1f} | {s['steps'] / s['total']:.1f} "
              f"| {1000 * per_step:.3f} | {100 * full / (training + full):.0f} |")
    total_steps = sum(s["steps"] for s in results.values())
    print(f"\nall trials together: {total_steps / wall:.1f} env steps/s ({total_steps} steps in {wall:.1f} s, "
          "start-up and evaluation included)")


if __name__ == "__main__":
    main()
