"""Does ``torch.compile`` (inductor, CPU) of the update's losses pay for its compile time?

    python benchmarks/compile.py [--threads 1] [--steps 200] [--precision fp32|bf16] [--losses critic|both]
                                 [--config default|paper_text]

Times the A-SILfD online step (Hopper-v5; the authors' defaults, or with ``--config paper_text``
the configuration of ``sweeps/table1_paper_text.yaml``) eagerly, then with ``ActorCritic.critic_loss``
(target + ensemble forward + loss; backward through AOTAutograd) compiled, and with
``--losses both`` A-SILfD's actor loss (policy Q and the λ-weighted BC term) too, alternating
compiled and eager segments in one process so that the ratio is from one run. Prints the compile
time, env steps/s of each segment, and the steps a run needs before the compile has paid for
itself.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import torch
from trial_time import CONFIGS  # benchmarks/ is on the path when this runs as a script

from harness.core.tasks import get_task
from harness.trial.envs import make_env
from harness.trial.probe import OnlineLoop, random_demos, timed_rate
from harness.trial.registry import get_algo

WARM_UP = 20  # compiled steps counted as compile time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=200, help="env steps per timed segment")
    parser.add_argument("--precision", choices=("fp32", "bf16"), default="fp32")
    parser.add_argument("--losses", choices=("critic", "both"), default="critic", help="which losses to compile")
    parser.add_argument("--config", choices=tuple(CONFIGS), default="default")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    task, entry = get_task("Hopper-v5"), get_algo("asilfd")
    cfg = replace(entry.make_config(task, CONFIGS[args.config]), start_steps=300)
    algo = entry.cls(task.obs_dim, task.act_dim, 1.0, cfg, seed=0)
    algo.pretrain(random_demos("Hopper-v5"))
    loop = OnlineLoop(algo, make_env(task), 0, args.precision, torch.device("cpu"))
    for _ in range(350):  # past the random start steps
        loop.step()
    names = ("critic_loss",) if args.losses == "critic" else ("critic_loss", "actor_loss")
    eager = {name: getattr(algo, name) for name in names}

    def use(losses: dict) -> None:
        for name, fn in losses.items():
            setattr(algo, name, fn)

    algo.compile_update()  # the critic loss exactly as `harness run --compile` compiles it
    compiled = {"critic_loss": algo.critic_loss}
    if "actor_loss" in names:  # dynamic=None: λ reads env_steps, which dynamo then makes a symbol (one recompile)
        compiled["actor_loss"] = torch.compile(eager["actor_loss"], dynamic=None)
    use(eager)
    eager_first = timed_rate(loop.step, args.steps)
    use(compiled)
    start = time.perf_counter()
    for _ in range(WARM_UP):  # the first compile, and the recompile that makes env_steps a symbol
        loop.step()
    compile_s = time.perf_counter() - start - WARM_UP / eager_first  # beyond what eager steps would take
    rows = []
    for _ in range(3):
        use(compiled)
        rows.append(("compiled", timed_rate(loop.step, args.steps)))
        use(eager)
        rows.append(("eager", timed_rate(loop.step, args.steps)))
    fast = statistics.median(r for kind, r in rows if kind == "compiled")
    slow = statistics.median(r for kind, r in rows if kind == "eager")
    saved_per_step = 1 / slow - 1 / fast
    break_even = f"{compile_s / saved_per_step:,.0f} env steps" if saved_per_step > 0 else "never (not faster)"
    print(f"torch {torch.__version__}, {args.config}, {args.threads} threads, {args.precision}, "
          f"compiled: {', '.join(names)}; "
          f"compile time (first {WARM_UP} compiled steps less their eager time): {compile_s:.1f} s; "
          f"eager before: {eager_first:.1f} env steps/s\n")
    print("| segment | losses | env steps/s |\n|---|---|---|")
    for i, (kind, rate) in enumerate(rows, 1):
        print(f"| {i} | {kind} | {rate:.1f} |")
    print(f"\nmedian compiled {fast:.1f} / eager {slow:.1f} = {fast / slow:.3f}x; "
          f"the compile pays for itself after {break_even}")


if __name__ == "__main__":
    main()
