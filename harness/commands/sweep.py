"""``harness sweep NAME``: run a named grid of trials on Ray Tune (``driver.py``)."""

from __future__ import annotations

import argparse
import sys

from algorithms.precision import PRECISION_CHOICES
from harness.sweep.errors import SweepError
from harness.sweep.grid import configurations, parse_only
from harness.sweep.schema import available_sweeps, read_sweep_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help=f"a sweep in sweeps/ ({', '.join(available_sweeps())}) or a sweep file path")
    parser.add_argument("--budget", help="smoke | short | paper, or one the sweep file defines "
                        "(default: the file's `budget`, else paper)")
    parser.add_argument("--steps", type=int, help="online steps per trial, instead of the budget's")
    parser.add_argument("--precision", choices=PRECISION_CHOICES,
                        help="precision of the trials' updates instead of the sweep file's (e.g. fp32 on a CPU "
                             "without native bf16); a trial started earlier keeps its own")
    parser.add_argument("--only", action="append", default=[], metavar="KEY=VALUE,...",
                        help="run a subset: algo=, task=, demos=, seed=, variant=, trial= (a+b for either, "
                             "e.g. --only task=Hopper-v5,algo=asilfd+redq)")
    parser.add_argument("--address", help="an existing Ray cluster (default: start Ray in this process)")
    parser.add_argument("--max-concurrent", type=int, metavar="K", help="at most K trials at a time")
    parser.add_argument("--storage", default="results",
                        help="results root (a path every Ray node can reach, or file:// URI); the sweep "
                             "writes <storage>/<name>/ (default: results)")
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted sweep: unfinished trials from their checkpoints")
    parser.add_argument("--demos-dir", help="directory of demo sets (default $HARNESS_DEMOS_DIR, else the user cache)")
    parser.add_argument("--no-fetch", action="store_true", help="never download a missing demo set")
    parser.add_argument("--max-failures", type=int, default=2,
                        help="retries of a crashing trial, each from its last checkpoint (default 2)")
    parser.add_argument("--no-tracking", action="store_true", help="no MLflow runs")
    parser.add_argument("--refresh", type=float, default=10.0, metavar="SECONDS",
                        help="seconds between progress tables (default 10)")
    parser.add_argument("--estimate", action="store_true",
                        help="print the grid's estimated wall time on the machine it runs on (and on --machines like "
                             "it) from a short measured probe of each configuration, then exit; launches nothing")
    parser.add_argument("--machines", default="1,4,16", metavar="N,N,...",
                        help="machine counts for --estimate (default 1,4,16)")


def main(args: argparse.Namespace) -> int:
    if args.steps is not None and args.steps < 1:  # 0 would fall back to the budget's steps
        raise SweepError(f"--steps must be at least 1, got {args.steps}")
    if args.estimate:
        return main_estimate(args)
    for name in ("max_concurrent", "max_failures"):
        value = getattr(args, name)
        if value is not None and value < (1 if name == "max_concurrent" else 0):
            raise SweepError(f"--{name.replace('_', '-')} cannot be {value}")
    if not args.refresh > 0 or args.refresh == float("inf"):
        raise SweepError(f"--refresh must be a positive number of seconds, got {args.refresh}")
    from harness.sweep.driver import SweepOptions, run_sweep  # Ray and torch: only when a sweep runs

    options = SweepOptions(
        budget=args.budget, steps=args.steps, precision=args.precision, only=parse_only(args.only),
        address=args.address, max_concurrent=args.max_concurrent, storage=args.storage, resume=args.resume,
        demos_dir=args.demos_dir, fetch=not args.no_fetch, max_failures=args.max_failures,
        tracking=not args.no_tracking, refresh=args.refresh,
    )
    try:
        return run_sweep(args.name, options).exit_code
    except KeyboardInterrupt:
        print(f"\ninterrupted; continue with: harness sweep {args.name} --resume --storage {args.storage}",
              file=sys.stderr)
        return 130


def main_estimate(args: argparse.Namespace) -> int:
    from harness.sweep.estimate import MAX_CONFIGURATIONS, estimate  # torch: only when probing

    try:
        machines = [int(n) for n in args.machines.split(",")]
    except ValueError:
        machines = []
    if not machines or min(machines) < 1:
        raise SweepError(f"--machines {args.machines!r} must be positive whole numbers, e.g. 1,4,16")
    sweep = read_sweep_file(args.name)  # checked configuration by configuration, not trial by trial
    groups = configurations(sweep, args.budget or sweep.budget, args.steps, args.demos_dir, args.precision,
                            parse_only(args.only), limit=MAX_CONFIGURATIONS)
    if not groups:
        raise SweepError(f"--only selects no trial of sweep {sweep.name}")
    estimate(groups, sweep.resources.cpu, machines)
    return 0
