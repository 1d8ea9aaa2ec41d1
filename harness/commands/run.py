"""``harness run``: train one algorithm on one task, or resume a stopped run."""

from __future__ import annotations

import argparse
import sys
import traceback
from dataclasses import replace
from datetime import datetime
from pathlib import Path

from algorithms.precision import PRECISION_CHOICES, emulated_bf16_warning
from harness.core.errors import HarnessError
from harness.core.files import check_creatable
from harness.core.rundir import METRICS_FILE, run_id
from harness.core.tasks import get_task
from harness.trial.config import RunConfig, build, config_text, parse_overrides, read_config_file
from harness.trial.registry import get_algo
from harness.trial.rundir_config import read_run_config
from harness.tune.tuned import resolve_tuned


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``harness run``'s options."""
    d = RunConfig()
    parser.add_argument("--algo", help=f"algorithm (see `harness algos`; default {d.algo})")
    parser.add_argument("--task", help=f"task: Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5 (default {d.task})")
    parser.add_argument("--demos", help="demo set expert|mixed|imperfect (or a name from `harness demos list`), "
                        f"minari:<dataset_id>, an .npz path, or none (default {d.demos})")
    parser.add_argument("--demos-dir", help="directory of demo sets (default $HARNESS_DEMOS_DIR, else the user cache)")
    parser.add_argument("--no-fetch", action="store_true",
                        help="never download a missing demo set of the paper's (default: fetch it)")
    parser.add_argument("--seed", type=int, help=f"random seed (default {d.seed})")
    parser.add_argument("--steps", type=int, help=f"online environment steps (default {d.steps})")
    parser.add_argument("--eval-every", type=int, help=f"steps between evaluations (default {d.eval_every})")
    parser.add_argument("--eval-episodes", type=int, help=f"episodes per evaluation (default {d.eval_episodes})")
    parser.add_argument("--checkpoint-every", type=int,
                        help=f"steps between checkpoints (default {d.checkpoint_every})")
    parser.add_argument("--threads", type=int, help=f"torch CPU threads (default {d.threads})")
    parser.add_argument("--device", help=f"torch device: auto (cuda when available), cpu, cuda, cuda:N "
                        f"(default {d.device})")
    parser.add_argument("--precision", choices=PRECISION_CHOICES,
                        help=f"precision of the updates; bf16 runs the matmuls in bfloat16 with float32 "
                        f"weights and losses; auto: bf16 on CPUs with AVX512-BF16/AMX, else fp32 (default "
                        f"{d.precision}; config.yaml records what it resolved to)")
    parser.add_argument("--compile", action="store_true", default=None,
                        help="torch.compile the critic loss (TD3 family; ~10%% faster on A-SILfD after a 5–30 s "
                        "compile, equal to eager within float32 rounding, not bit-for-bit)")
    parser.add_argument("--config", type=Path, help="YAML file with run keys and a 'params' mapping, or a run's "
                        "config.yaml (reproduces that run; options given beside it win)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="algorithm parameter override, repeatable (e.g. --set ratio=0.5)")
    parser.add_argument("--out", type=Path, help="run directory (default runs/ALGO_TASK_DEMOS_sSEED_TIME)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR",
                        help="continue a stopped run (with --steps: a new budget)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--track", action="store_true",
                        help="log the run to MLflow as a sweep logs a trial (default store: mlflow.db in the run "
                        "directory's parent; $MLFLOW_TRACKING_URI for a server)")
    parser.add_argument("--dry-run", action="store_true",
                        help="print the resolved config (as the run's config.yaml) and exit, writing nothing")


def main(args: argparse.Namespace) -> int:
    from harness.trial.trainer import Interrupted, Trainer

    if args.resume is not None:
        run_options = ("algo", "task", "demos", "demos_dir", "seed", "eval_every", "eval_episodes",
                       "checkpoint_every", "threads", "device", "precision", "compile", "config", "out")
        given = [f"--{k.replace('_', '-')}" for k in run_options if getattr(args, k) is not None]
        given += ["--set"] * bool(args.set) + ["--no-fetch"] * args.no_fetch
        if given:
            raise HarnessError(f"--resume takes its settings from the run directory (only --steps may change); "
                               f"drop {' '.join(given)}")
        if args.dry_run:
            run, params = read_run_config(args.resume)
            run = run if args.steps is None else replace(run, steps=args.steps)
            print(f"# harness run --resume {args.resume}\n{config_text(run, params)}", end="")
            return 0
        trainer = Trainer.resume(args.resume, steps=args.steps, progress=not args.no_progress)
    else:
        file_values, overrides = read_config_file(args.config) if args.config else ({}, {})
        cli_values = {
            k: getattr(args, k)
            for k in ("algo", "task", "demos", "demos_dir", "seed", "steps", "eval_every",
                      "eval_episodes", "checkpoint_every", "threads", "device", "precision", "compile")
            if getattr(args, k) is not None
        }
        if args.no_fetch:
            cli_values["fetch_demos"] = False
        run = build(RunConfig, {**file_values, **cli_values}, where=str(args.config or "options"))
        overrides = {**overrides, **parse_overrides(args.set)}
        overrides = resolve_tuned(overrides, run.task, run.steps)  # `--set tuned=ratio`, `lambda=tuned`
        out = args.out or Path("runs") / run_id(run.algo, run.task, run.demos, run.seed, datetime.now())
        check_creatable(out, "--out", file=False)
        if args.dry_run:
            from harness.trial.device import with_resolved_precision  # imports torch: not for `harness --help`

            run = with_resolved_precision(run)
            params = get_algo(run.algo).make_config(get_task(run.task), overrides)
            print(f"# run directory: {out}\n{config_text(run, params)}", end="")
            return 0
        trainer = Trainer.create(run, overrides, out, progress=not args.no_progress)
    print(f"run directory: {trainer.run_dir} (updates in {trainer.run.precision})", file=sys.stderr)
    slow = emulated_bf16_warning(trainer.run.precision, trainer.device.type)
    if slow:
        print(f"warning: {slow}", file=sys.stderr)
    tracker = None
    if args.track:
        from harness.trial.tracking import start_tracking

        tracker, ui = start_tracking(trainer)  # None, with a warning, where MLflow fails: train untracked
        if tracker is not None:
            print(f"tracking: {ui}", file=sys.stderr)
    try:
        final = trainer.train()
    except Interrupted as e:  # SIGINT or SIGTERM: saved at the step it came (Trainer.stop_point)
        if tracker is not None:
            tracker.interrupted(e.saved())
        print(f"\n{e.saved()}\ncontinue with: harness run --resume {trainer.run_dir}" + " --track" * args.track,
              file=sys.stderr)
        return e.exit_code
    except BaseException as e:
        if tracker is not None:
            tracker.fail("".join(traceback.format_exception_only(type(e), e)).strip())
        if not isinstance(e, KeyboardInterrupt):
            raise
        print(f"\ninterrupted at step {trainer.step}; continue with: "
              f"harness run --resume {trainer.run_dir}" + " --track" * args.track, file=sys.stderr)
        return 130
    if tracker is not None:
        tracker.finish()
    print(f"finished {trainer.step} steps: eval return {float(final['eval/return_mean']):.1f} "
          f"(metrics in {trainer.run_dir / METRICS_FILE})")
    return 0
