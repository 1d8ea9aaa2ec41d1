"""``harness tune SPACE``: the command; the study itself is ``harness.tune.study``."""

from __future__ import annotations

import argparse

from harness.core.errors import HarnessError
from harness.tune.study import TuneOptions, tune
from harness.tune.tuned import SPACES, TUNED_DIR_ENV


def _seeds(text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", choices=list(SPACES), metavar="SPACE",
                        help=f"what to tune: {' | '.join(SPACES)} (A-SILfD's λ schedule, B_e's share α, both)")
    parser.add_argument("--task", "--tasks", dest="task", required=True,
                        help="task, e.g. Hopper-v5, or several, comma-separated: a trial scores the mean over them")
    parser.add_argument("--trials", type=int, default=20, help="trials to finish (completed or pruned; default 20)")
    parser.add_argument("--budget", default="short", help="budget of each trial: smoke | short | paper (default short)")
    parser.add_argument("--steps", type=int, help="steps of each trial instead of the budget's")
    parser.add_argument("--eval-every", type=int, help="steps between evaluations instead of the budget's")
    parser.add_argument("--eval-episodes", type=int, help="episodes per evaluation instead of the budget's")
    parser.add_argument("--demos", default="expert", help="demo set (default expert)")
    parser.add_argument("--demos-dir", help="directory of demo sets")
    parser.add_argument("--seed", type=int, default=10, help="seed of the sampler, and of every run without "
                        "--seeds (default 10)")
    parser.add_argument("--seeds", type=_seeds, default=[], metavar="S1,S2,...",
                        help="a trial trains each task with each seed and scores the mean")
    parser.add_argument("--threads", type=int, help="torch threads of a run (default: all cores; 1 with --parallel)")
    parser.add_argument("--parallel", type=int, default=1, metavar="K",
                        help="trials at a time, their runs as Ray tasks (default 1: here, one after another)")
    parser.add_argument("--address", help="Ray cluster address for --parallel (default: a private local Ray)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a fixed A-SILfD parameter for every trial, repeatable")
    parser.add_argument("--storage", default="results", help="results root (default: results)")
    parser.add_argument("--out", help=f"where the best parameters go (default ${TUNED_DIR_ENV} or tuned/, "
                        "<space>_<task>.yaml)")
    parser.add_argument("--resume", action="store_true", help="continue the study in --storage")


def main(args: argparse.Namespace) -> int:
    for name in ("trials", "parallel"):
        if getattr(args, name) < 1:
            raise HarnessError(f"--{name} must be at least 1, got {getattr(args, name)}")
    options = TuneOptions(
        task=args.task, space=args.what, trials=args.trials, budget=args.budget, steps=args.steps,
        eval_every=args.eval_every, eval_episodes=args.eval_episodes, demos=args.demos, demos_dir=args.demos_dir,
        seed=args.seed, seeds=args.seeds, threads=args.threads, parallel=args.parallel, address=args.address,
        fixed=args.set, storage=args.storage, out=args.out, resume=args.resume,
    )
    return tune(options)
